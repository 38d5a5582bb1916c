//! Feature pipelines on the LeRobot-written fixture: the online `step` path and the batch path
//! agree exactly, and the applied dataset holds values recomputable from the fixture's own columns.

use std::collections::HashMap;
use std::path::Path;

use taxel_datasets::Dataset;
use taxel_features::pipeline::{apply, numeric_columns, FeaturePipeline, PipelineSpec};
use taxel_test_support::{fixtures, root};

fn fixture() -> Dataset {
    Dataset::open(&fixtures().join("lerobot/tactile_push")).unwrap()
}

fn example() -> PipelineSpec {
    let path = root().join("examples/tactile_encodings.toml");
    PipelineSpec::from_toml(&std::fs::read_to_string(&path).unwrap(), &path).unwrap()
}

#[test]
fn online_steps_agree_with_the_batch_path() {
    let ds = fixture();
    let mut p = FeaturePipeline::new(example(), &numeric_columns(&ds), ds.info.fps as f64).unwrap();
    p.fit(&ds).unwrap();
    for ep in &ds.episodes {
        let batch =
            ds.read_episode(ep.index, Some(&["observation.tactile", "observation.ft"])).unwrap();
        let rows = batch.num_rows();
        let mut columns = HashMap::new();
        for (i, (name, w)) in
            [("observation.tactile", 48), ("observation.ft", 6)].into_iter().enumerate()
        {
            let mut v = Vec::new();
            taxel_datasets::columns::append_f32(batch.column(i).as_ref(), w, &mut v).unwrap();
            columns.insert(name.to_owned(), v);
        }
        let all = p.apply_episode(&columns, rows);
        p.reset();
        for r in 0..rows {
            let mut frame: HashMap<String, Vec<f32>> = columns
                .iter()
                .map(|(n, v)| (n.clone(), v[r * v.len() / rows..(r + 1) * v.len() / rows].to_vec()))
                .collect();
            p.step(&mut frame);
            for (name, w, _) in p.outputs() {
                assert_eq!(
                    frame[&name],
                    all[&name][r * w..(r + 1) * w],
                    "episode {} frame {r} {name}",
                    ep.index
                );
            }
        }
    }
}

#[test]
fn applied_columns_have_the_values_they_promise() {
    let ds = fixture();
    let dir = tempfile::tempdir().unwrap();
    let (written, fitted) = apply(example(), &ds, &dir.path().join("out")).unwrap();
    assert_eq!(written.frames, ds.info.total_frames);
    let out = Dataset::open(&dir.path().join("out")).unwrap();
    let s9 = out.load_f32(&["observation.s9"]).unwrap();
    let valid = out.load_f32(&["observation.s9.valid"]).unwrap();
    let state = ds.load_f32(&["observation.state"]).unwrap();
    let tactile = ds.load_f32(&["observation.tactile"]).unwrap();
    let ft = ds.load_f32(&["observation.ft"]).unwrap();
    let diff = out.load_f32(&["observation.ft_diff"]).unwrap();
    let contact = out.load_f32(&["observation.contact"]).unwrap();
    for ep in &out.episodes {
        for r in ep.from as usize..ep.to as usize {
            let t = r - ep.from as usize;
            assert_eq!(
                &s9.row(r)[..8],
                &state.row(r)[..8],
                "f_n and f_x as the fixture kit computed them"
            );
            assert_eq!(
                valid.row(r)[0],
                if t >= 31 { 1.0 } else { 0.0 },
                "a full 32-sample window from frame 31 of each episode"
            );
            if t < 31 {
                assert_eq!(s9.row(r)[8], 0.0);
            }
            if t >= 2 {
                for d in 0..6 {
                    assert_eq!(diff.row(r)[d], ft.row(r)[d] - ft.row(r - 1)[d]);
                    assert_eq!(diff.row(r)[6 + d], ft.row(r - 1)[d] - ft.row(r - 2)[d]);
                }
            }
            // Table 2.2's binary layout, [b, 0, 0] per taxel with contact f_n > 0.
            for k in 0..16 {
                let b = if tactile.row(r)[3 * k + 2] > 0.0 { 1.0 } else { 0.0 };
                assert_eq!(&contact.row(r)[3 * k..3 * k + 3], &[b, 0.0, 0.0]);
            }
        }
    }
    // z-scored with statistics fitted on this dataset: mean 0 and std 1 in every varying dimension.
    let z = out.load_f32(&["observation.s9_z"]).unwrap();
    for d in 0..9 {
        let col: Vec<f64> = (0..z.rows).map(|r| z.row(r)[d] as f64).collect();
        let mean = col.iter().sum::<f64>() / col.len() as f64;
        let std = (col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64).sqrt();
        assert!(mean.abs() < 1e-5 && (std - 1.0).abs() < 1e-4, "dim {d}: mean {mean} std {std}");
    }
    let saved = out.provenance().unwrap();
    let fitted_json = serde_json::to_value(&fitted).unwrap();
    assert_eq!(saved["feature_pipeline"], fitted_json);
    assert!(
        fitted_json["steps"][1]["params"]["offset"].as_array().unwrap().len() == 9,
        "the fitted statistics are kept"
    );
}

#[test]
fn an_unknown_input_names_the_columns_there_are() {
    let ds = fixture();
    let spec = PipelineSpec::from_toml(
        "[[steps]]\nencoding = \"xela_columns\"\ninput = \"observation.skin\"\noutput = \"x\"\n",
        Path::new("p.toml"),
    )
    .unwrap();
    let err = FeaturePipeline::new(spec, &numeric_columns(&ds), 100.0).err().unwrap().to_string();
    assert!(
        err.contains("observation.skin is not a column") && err.contains("observation.tactile"),
        "{err}"
    );
}

#[test]
fn mu_fft_at_a_frame_rate_without_a_bin_above_the_cutoff_is_refused() {
    let ds = fixture();
    let spec = |slip: &str| {
        PipelineSpec::from_toml(&format!("[[steps]]\nencoding = \"seed000\"\ninput = \"observation.tactile\"\noutput = \"s\"\n{slip}"), Path::new("p.toml")).unwrap()
    };
    // The bundled dataset's 100 Hz frames hold bins 10…16 above 30 Hz; 10 Hz frames hold none.
    assert!(FeaturePipeline::new(spec(""), &numeric_columns(&ds), 100.0).is_ok());
    let err =
        FeaturePipeline::new(spec(""), &numeric_columns(&ds), 10.0).err().unwrap().to_string();
    assert!(
        err.contains("at 10 Hz a 32-sample DFT has no bin above the 30 Hz cut-off")
            && err.contains("encode"),
        "{err}"
    );
    // A stated rate that is not the frames' would name the bins wrongly.
    let stated = spec("slip = { window = 32, rate_hz = 100.0, cutoff_hz = 30.0 }");
    let err = FeaturePipeline::new(stated, &numeric_columns(&ds), 10.0).err().unwrap().to_string();
    assert!(err.contains("rate_hz is 100 but the dataset's frames are at 10 Hz"), "{err}");
}
