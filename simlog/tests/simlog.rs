//! Simulator logs become datasets whose arrays match what the writing library decodes them to:
//! the MuJoCo hand log (numpy.savez) and Minari dataset fixtures, Minari Dict/Tuple datasets in
//! both backends and NumPy layouts written by the Python libraries in the test, a D4RL file
//! written here through libhdf5 from known arrays, and the bad inputs of each.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use taxel_datasets::columns::append_f64;
use taxel_datasets::transitions::Transitions;
use taxel_datasets::Dataset;
use taxel_simlog::{import, SimOptions};
use taxel_test_support::{fixtures, load_json, python, root};

fn flatten(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Array(a) => a.iter().for_each(|x| flatten(x, out)),
        Value::Bool(b) => out.push(*b as u8 as f64),
        x => out.push(x.as_f64().unwrap()),
    }
}

fn flat(v: &Value) -> Vec<f64> {
    let mut out = Vec::new();
    flatten(v, &mut out);
    out
}

/// Episode `ep`'s values of `column`, row-major as f64.
fn column(ds: &Dataset, ep: u64, column: &str) -> Vec<f64> {
    let width = ds.info.feature(column).unwrap_or_else(|| panic!("no column {column}")).width();
    let batch = ds.read_episode(ep, Some(&[column])).unwrap();
    let mut values = Vec::new();
    append_f64(batch.column(0).as_ref(), width, &mut values).unwrap();
    values
}

fn run_python(args: &[&str]) {
    let status = Command::new(python()).args(args).status().unwrap();
    assert!(status.success(), "python {args:?}");
}

fn opts() -> SimOptions {
    SimOptions::default()
}

#[test]
fn npz_episodes_match_numpy() {
    check_hand_log(&fixtures().join("sim/hand_episodes.npz"));
}

/// The same log saved the way most simulation scripts save theirs: numpy.savez_compressed
/// (deflate), written by numpy in the test.
#[test]
fn compressed_npz_episodes_match_numpy() {
    let dir = tempfile::tempdir().unwrap();
    let compressed = dir.path().join("hand_compressed.npz");
    let script = "import sys, numpy as np\nwith np.load(sys.argv[1]) as z:\n    np.savez_compressed(sys.argv[2], **dict(z))\n\
        import zipfile\nassert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zipfile.ZipFile(sys.argv[2]).infolist())\n";
    run_python(&[
        "-c",
        script,
        fixtures().join("sim/hand_episodes.npz").to_str().unwrap(),
        compressed.to_str().unwrap(),
    ]);
    check_hand_log(&compressed);
}

/// Imports a MuJoCo hand log and checks every array against numpy's truth file.
fn check_hand_log(src: &Path) {
    let truth = load_json(&fixtures().join("sim/hand_episodes.npz.truth.json"));
    let dir = tempfile::tempdir().unwrap();
    let imported = import(
        src,
        &dir.path().join("ds"),
        &SimOptions { task: Some("push ball".into()), ..opts() },
    )
    .unwrap();
    assert_eq!(imported.fps, 100, "MuJoCo env dt 0.01 s");
    assert!(!imported.final_observation, "the log holds the state after each step, no extra row");
    let ds = Dataset::open(&dir.path().join("ds")).unwrap();
    let episodes = truth["episodes"].as_array().unwrap();
    assert_eq!(imported.written.episodes as usize, episodes.len());
    for (e, ep) in episodes.iter().enumerate() {
        assert_eq!(ds.episodes[e].length, ep["steps"].as_u64().unwrap());
        let (done, trunc) =
            (column(&ds, e as u64, "next.done"), column(&ds, e as u64, "next.truncated"));
        assert_eq!(*done.last().unwrap() == 1.0, ep["terminated"].as_bool().unwrap());
        assert_eq!(*trunc.last().unwrap() == 1.0, ep["truncated"].as_bool().unwrap());
        assert_eq!(trunc.iter().sum::<f64>(), 1.0, "only the last frame is truncated");
    }
    for (key, want) in truth["arrays"].as_object().unwrap() {
        let (ep, name) = key.strip_prefix("ep").unwrap().split_once('_').unwrap();
        let ep: u64 = ep.parse().unwrap();
        let origin = imported.columns.iter().find(|c| c.source == format!("ep0_{name}")).unwrap();
        let shape: Vec<usize> = serde_json::from_value(want["shape"].clone()).unwrap();
        assert_eq!(origin.shape, shape[1..].to_vec(), "{key}");
        assert_eq!(want["dtype"], "float64");
        let values = column(&ds, ep, &origin.column);
        assert_eq!(values.len(), shape.iter().product::<usize>(), "{key}");
        let sum: f64 = values.iter().sum();
        let want_sum = want["sum"].as_f64().unwrap();
        assert!(
            (sum - want_sum).abs() <= 1e-9 * want_sum.abs().max(1.0),
            "{key}: sum {sum} vs {want_sum}"
        );
        let (first, last) = (flat(&want["first"]), flat(&want["last"]));
        let w = first.len();
        assert_eq!(&values[..w], first.as_slice(), "{key} first row");
        assert_eq!(&values[values.len() - w..], last.as_slice(), "{key} last row");
        assert_eq!(
            values.iter().copied().fold(f64::INFINITY, f64::min),
            want["min"].as_f64().unwrap(),
            "{key} min"
        );
        assert_eq!(
            values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            want["max"].as_f64().unwrap(),
            "{key} max"
        );
    }
}

#[test]
fn minari_hdf5_fixture_matches_minari() {
    let truth = load_json(&fixtures().join("sim/minari.truth.json"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ds");
    let imported =
        import(&fixtures().join("sim/minari/handsim/three-finger-push-v0"), &out, &opts()).unwrap();
    assert_eq!(imported.format, "minari-hdf5");
    assert!(imported.final_observation);
    assert_eq!(imported.fps, 100, "from infos/sim_time");
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.episodes.len() as u64, truth["total_episodes"].as_u64().unwrap());
    assert_eq!(imported.steps.iter().sum::<usize>() as u64, truth["total_steps"].as_u64().unwrap());
    assert_eq!(ds.info.feature("observation.state").unwrap().dtype, taxel_datasets::Dtype::Float64);
    assert_eq!(ds.info.feature("action").unwrap().dtype, taxel_datasets::Dtype::Float32);
    for (e, ep) in truth["episodes"].as_array().unwrap().iter().enumerate() {
        let e = e as u64;
        let steps = ep["actions"]["shape"][0].as_u64().unwrap() as usize;
        assert_eq!(
            ds.episodes[e as usize].length as usize,
            steps + 1,
            "N steps and the final observation"
        );
        for (key, col, rows) in [
            ("observations", "observation.state", steps + 1),
            ("actions", "action", steps),
            ("rewards", "next.reward", steps),
            ("terminations", "next.done", steps),
            ("truncations", "next.truncated", steps),
        ] {
            let want = &ep[key];
            let values = column(&ds, e, col);
            let w = values.len() / (steps + 1);
            let v = &values[..rows * w];
            let shape: Vec<usize> = serde_json::from_value(want["shape"].clone()).unwrap();
            assert_eq!(v.len(), shape.iter().product::<usize>(), "{key}");
            let sum: f64 = v.iter().sum();
            let want_sum = want["sum"].as_f64().unwrap();
            assert!(
                (sum - want_sum).abs() <= 1e-9 * want_sum.abs().max(1.0),
                "episode {e} {key}: {sum} vs {want_sum}"
            );
            let abs: f64 = v.iter().map(|x| x.abs()).sum();
            assert!((abs - want["abs_sum"].as_f64().unwrap()).abs() <= 1e-9 * abs.max(1.0));
            assert_eq!(&v[..w], flat(&want["first"]).as_slice(), "episode {e} {key} first");
            assert_eq!(&v[v.len() - w..], flat(&want["last"]).as_slice(), "episode {e} {key} last");
            assert_eq!(
                v.iter().copied().fold(f64::INFINITY, f64::min),
                want["min"].as_f64().unwrap()
            );
            assert_eq!(
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                want["max"].as_f64().unwrap()
            );
            if rows == steps {
                assert!(
                    values[rows * w..].iter().all(|&x| x == 0.0),
                    "the final frame's {key} is zero padding"
                );
            }
        }
        let t = column(&ds, e, "info.sim_time");
        assert_eq!(t.len(), steps + 1);
        assert!(
            (t.iter().sum::<f64>() - ep["infos"]["sim_time"]["sum"].as_f64().unwrap()).abs() < 1e-9
        );
        assert_eq!(t[steps], ep["infos"]["sim_time"]["last"].as_f64().unwrap());
        let fin = column(&ds, e, "final_observation");
        assert_eq!(fin.iter().sum::<f64>(), 1.0);
        assert_eq!(fin[steps], 1.0);
    }
    let taxel = load_json(&out.join("meta/taxel.json"));
    let minari = &taxel["source"]["minari"];
    assert_eq!(minari["dataset_id"], "handsim/three-finger-push-v0");
    assert_eq!(minari["observation_space"]["shape"][0], 39);
    assert_eq!(minari["env_spec"]["max_episode_steps"], 500);
    assert_eq!(ds.tasks[0], "handsim/three-finger-push-v0");
    // Every step is a transition, the last one of each episode ending in its final observation;
    // the final observations start none.
    let tr = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    assert_eq!(tr.len(), 1500);
    let last = ds.episodes[0].to as u32 - 2;
    let k = tr.starts.iter().position(|&s| s == last).unwrap();
    assert_eq!(tr.next[k], last + 1);
    assert!(!tr.starts.contains(&(last + 1)));
}

/// Minari datasets with Dict and Tuple observation spaces, Discrete actions and nested infos,
/// written by Minari in both backends, against Minari's own decoding; and the NumPy layouts.
#[test]
fn minari_backends_and_numpy_layouts_match_their_writers() {
    let dir = tempfile::tempdir().unwrap();
    run_python(&[
        root().join("tests/python/write_sim_variants.py").to_str().unwrap(),
        dir.path().to_str().unwrap(),
    ]);
    let truth = load_json(&dir.path().join("truth.json"));
    for backend in ["hdf5", "arrow"] {
        let out = dir.path().join(format!("ds-{backend}"));
        let imported =
            import(&dir.path().join(format!("minari/test/dict-{backend}-v0")), &out, &opts())
                .unwrap();
        assert_eq!(imported.format, format!("minari-{backend}"));
        let ds = Dataset::open(&out).unwrap();
        let episodes = truth[format!("dict-{backend}")].as_array().unwrap();
        assert_eq!(ds.episodes.len(), episodes.len());
        assert_eq!(imported.terminated, 1);
        assert_eq!(imported.truncated, 2);
        for (e, want) in episodes.iter().enumerate() {
            let steps = want["action"].as_array().unwrap().len();
            assert_eq!(ds.episodes[e].length as usize, steps + 1);
            for (col, values) in want.as_object().unwrap() {
                let expected = flat(values);
                let got = column(&ds, e as u64, col);
                assert_eq!(
                    &got[..expected.len()],
                    expected.as_slice(),
                    "{backend} episode {e} {col}"
                );
            }
        }
        assert_eq!(
            ds.info.feature("observation.touch.1").unwrap().dtype,
            taxel_datasets::Dtype::Int64
        );
        assert_eq!(ds.info.feature("info.contact.force").unwrap().shape, vec![4]);
        let space =
            &load_json(&out.join("meta/taxel.json"))["source"]["minari"]["observation_space"];
        assert_eq!(space["subspaces"]["touch"]["type"], "Tuple");
    }

    // A leading episode axis padded to 5 steps, with per-episode lengths, through a map.
    let map = dir.path().join("axis.toml");
    std::fs::write(&map, "layout = \"episode-axis\"\nlengths = \"lengths\"\nfps = 20\n[columns]\nobs = \"observation.state\"\nact = \"action\"\nrew = \"next.reward\"\n").unwrap();
    let out = dir.path().join("ds-axis");
    let imported =
        import(&dir.path().join("axis.npz"), &out, &SimOptions { map: Some(map), ..opts() })
            .unwrap();
    assert_eq!((imported.fps, imported.final_observation), (20, true));
    let ds = Dataset::open(&out).unwrap();
    for (e, want) in truth["axis"].as_array().unwrap().iter().enumerate() {
        for (col, values) in want.as_object().unwrap() {
            let expected = flat(values);
            assert_eq!(
                &column(&ds, e as u64, col)[..expected.len()],
                expected.as_slice(),
                "axis episode {e} {col}"
            );
        }
        assert_eq!(ds.episodes[e].length as usize, want["action"].as_array().unwrap().len() + 1);
    }

    // One flat run cut after the terminal step 2 and the timeout step 6; the last two rows are a
    // truncated episode of their own.
    let out = dir.path().join("ds-flat");
    let imported = import(&dir.path().join("flat.npz"), &out, &opts()).unwrap();
    assert_eq!(imported.steps, vec![3, 4, 2]);
    assert_eq!((imported.terminated, imported.truncated), (1, 2));
    let ds = Dataset::open(&out).unwrap();
    let f = &truth["flat"];
    let (obs, rew) = (flat(&f["observations"]), flat(&f["rewards"]));
    let (mut row, mut all_obs, mut all_rew, mut done) = (0, Vec::new(), Vec::new(), Vec::new());
    for e in 0..3 {
        all_obs.extend(column(&ds, e, "observation.state"));
        all_rew.extend(column(&ds, e, "next.reward"));
        done.extend(column(&ds, e, "next.done"));
        row += ds.episodes[e as usize].length;
    }
    assert_eq!(row, 9);
    assert_eq!((all_obs, all_rew), (obs, rew));
    assert_eq!(done, vec![0., 0., 1., 0., 0., 0., 0., 0., 0.]);
    assert_eq!(column(&ds, 1, "next.truncated"), vec![0., 0., 0., 1.]);
    assert_eq!(column(&ds, 2, "next.truncated"), vec![0., 1.], "the run's tail ends truncated");

    // A directory of episode_K/name.npy files.
    let out = dir.path().join("ds-npy");
    import(&dir.path().join("npy"), &out, &opts()).unwrap();
    let ds = Dataset::open(&out).unwrap();
    for (e, want) in truth["npy"].as_array().unwrap().iter().enumerate() {
        for (name, col) in
            [("qpos", "observation.qpos"), ("ctrl", "action"), ("reward", "next.reward")]
        {
            assert_eq!(column(&ds, e as u64, col), flat(&want[name]), "npy episode {e} {name}");
        }
    }
}

/// A D4RL-style file written here through libhdf5 from known arrays.
fn write_d4rl(path: &Path, rows: usize, skip: &[&str], short: Option<&str>) {
    let f = hdf5::File::create(path).unwrap();
    let n = |name: &str| if short == Some(name) { rows - 1 } else { rows };
    let obs: Vec<f32> = (0..n("observations") * 3).map(|i| i as f32 * 0.5).collect();
    if !skip.contains(&"observations") {
        f.new_dataset_builder()
            .with_data(
                &ndarray::Array2::from_shape_vec((n("observations"), 3), obs.clone()).unwrap(),
            )
            .create("observations")
            .unwrap();
    }
    if !skip.contains(&"next_observations") {
        let next: Vec<f32> = (0..rows * 3).map(|i| (i + 3) as f32 * 0.5).collect();
        f.new_dataset_builder()
            .with_data(&ndarray::Array2::from_shape_vec((rows, 3), next).unwrap())
            .create("next_observations")
            .unwrap();
    }
    if !skip.contains(&"actions") {
        let a: Vec<f32> = (0..n("actions") * 2).map(|i| -(i as f32)).collect();
        f.new_dataset_builder()
            .with_data(&ndarray::Array2::from_shape_vec((n("actions"), 2), a).unwrap())
            .create("actions")
            .unwrap();
    }
    let rewards: Vec<f64> = (0..n("rewards")).map(|i| i as f64 * 10.0).collect();
    f.new_dataset_builder().with_data(&rewards).create("rewards").unwrap();
    let mut terminals = vec![false; rows];
    terminals[3] = true;
    let mut timeouts = vec![false; rows];
    timeouts[7] = true;
    f.new_dataset_builder().with_data(&terminals).create("terminals").unwrap();
    f.new_dataset_builder().with_data(&timeouts).create("timeouts").unwrap();
    let infos = f.create_group("infos").unwrap();
    let qpos: Vec<f64> = (0..rows).map(|i| i as f64 + 0.25).collect();
    infos.new_dataset_builder().with_data(&qpos).create("qpos").unwrap();
    drop(infos);
    // Closed for good before the reader opens it (HDF5 locks files it has open).
    f.close().unwrap();
}

#[test]
fn d4rl_file_is_cut_at_terminals_and_timeouts() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("hopper-medium.hdf5");
    write_d4rl(&file, 10, &[], None);
    let out = dir.path().join("ds");
    let imported = import(&file, &out, &opts()).unwrap();
    assert_eq!(imported.format, "d4rl-hdf5");
    assert_eq!(
        imported.steps,
        vec![4, 4, 2],
        "ends after row 3 (terminal), row 7 (timeout), and the file's end"
    );
    assert_eq!((imported.terminated, imported.truncated), (1, 2));
    assert!(imported.final_observation, "next_observations gives the final observation");
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.tasks[0], "hopper-medium");
    let mut from = 0;
    for (e, steps) in [4usize, 4, 2].into_iter().enumerate() {
        let e = e as u64;
        let obs = column(&ds, e, "observation.state");
        let want: Vec<f64> = (from * 3..(from + steps) * 3)
            .map(|i| i as f64 * 0.5)
            .chain((0..3).map(|j| ((from + steps - 1) * 3 + j + 3) as f64 * 0.5))
            .collect();
        assert_eq!(obs, want, "episode {e}: its rows, then next_observations of its last row");
        let act = column(&ds, e, "action");
        let want: Vec<f64> =
            (from * 2..(from + steps) * 2).map(|i| -(i as f64)).chain([0.0, 0.0]).collect();
        assert_eq!(act, want);
        let rew = column(&ds, e, "next.reward");
        assert_eq!(
            rew[..steps],
            (from..from + steps).map(|i| i as f64 * 10.0).collect::<Vec<_>>()[..]
        );
        let q = column(&ds, e, "info.qpos");
        assert_eq!(
            q[..steps],
            (from..from + steps).map(|i| i as f64 + 0.25).collect::<Vec<_>>()[..]
        );
        from += steps;
    }
    assert_eq!(column(&ds, 0, "next.done"), vec![0., 0., 0., 1., 0.]);
    assert_eq!(column(&ds, 0, "next.truncated"), vec![0.; 5]);
    assert_eq!(column(&ds, 1, "next.truncated"), vec![0., 0., 0., 1., 0.]);
    assert_eq!(column(&ds, 2, "next.truncated"), vec![0., 1., 0.]);
    let tr = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    assert_eq!(tr.len(), 10);
    let k = tr.starts.iter().position(|&s| s == 3).unwrap();
    assert_eq!(
        (tr.next[k], tr.done[3]),
        (4, true),
        "the terminal step's successor is its final observation"
    );
}

fn refused(src: &Path, out: &Path, map: Option<PathBuf>, want: &[&str]) {
    let err = import(src, out, &SimOptions { map, ..opts() }).unwrap_err().to_string();
    for w in want {
        assert!(err.contains(w), "{err:?} should name {w:?}");
    }
    assert!(!out.exists(), "nothing written for {}", src.display());
    let partial: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(partial.is_empty(), "no partial output left");
}

#[test]
fn bad_simulator_logs_are_refused_naming_file_and_array() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let d = dir.path();

    let missing = d.join("missing.hdf5");
    write_d4rl(&missing, 10, &["actions"], None);
    refused(&missing, &out, None, &["missing.hdf5", "actions", "missing"]);

    let short = d.join("short.hdf5");
    write_d4rl(&short, 10, &[], Some("actions"));
    refused(&short, &out, None, &["short.hdf5", "actions", "9 rows", "10"]);

    // next_observations in another dtype than the observations: refused, not silently dropped.
    let mixed = d.join("mixed.hdf5");
    write_d4rl(&mixed, 10, &["next_observations"], None);
    {
        let f = hdf5::File::append(&mixed).unwrap();
        let next: Vec<f64> = (0..30).map(|i| i as f64).collect();
        f.new_dataset_builder()
            .with_data(&ndarray::Array2::from_shape_vec((10, 3), next).unwrap())
            .create("next_observations")
            .unwrap();
        f.close().unwrap();
    }
    refused(&mixed, &out, None, &["mixed.hdf5", "next_observations", "Float64"]);

    let not_hdf5 = d.join("random.hdf5");
    std::fs::write(
        &not_hdf5,
        (0..4096u32).map(|i| (i.wrapping_mul(2654435761) >> 13) as u8).collect::<Vec<_>>(),
    )
    .unwrap();
    refused(&not_hdf5, &out, None, &["random.hdf5", "an HDF5 file"]);

    // Minari: an unknown space type, and one episode whose observations lack the N+1-th row.
    let copy = |name: &str| {
        let to = d.join(name);
        std::fs::create_dir_all(to.join("data")).unwrap();
        let from = fixtures().join("sim/minari/handsim/three-finger-push-v0/data");
        for f in ["metadata.json", "main_data.hdf5"] {
            std::fs::copy(from.join(f), to.join("data").join(f)).unwrap();
        }
        to
    };
    let text = copy("text-space");
    let meta = text.join("data/metadata.json");
    let mut m: Value = serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    m["observation_space"] = Value::String(
        r#"{"type": "Dict", "subspaces": {"note": {"type": "Text", "max_length": 8}}}"#.into(),
    );
    std::fs::write(&meta, m.to_string()).unwrap();
    refused(
        &text,
        &out,
        None,
        &["metadata.json", "observation_space.note", "unknown space type \"Text\""],
    );

    let lengths = copy("lengths");
    let h5 = lengths.join("data/main_data.hdf5");
    run_python(&["-c", &format!("import h5py\nf = h5py.File({:?}, 'r+')\no = f['episode_1/observations'][:-1]\ndel f['episode_1/observations']\nf['episode_1/observations'] = o", h5.display().to_string())]);
    refused(
        &lengths,
        &out,
        None,
        &["main_data.hdf5", "episode_1/observations", "500 observations for 500 actions"],
    );

    let no_rewards = copy("no-rewards");
    let h5 = no_rewards.join("data/main_data.hdf5");
    run_python(&[
        "-c",
        &format!(
            "import h5py\nf = h5py.File({:?}, 'r+')\ndel f['episode_2/rewards']",
            h5.display().to_string()
        ),
    ]);
    refused(&no_rewards, &out, None, &["main_data.hdf5", "episode_2/rewards", "missing"]);

    // NumPy: mismatched lengths within an episode, and a map that names an absent cut array.
    let bad = d.join("bad.npz");
    run_python(&["-c", &format!("import numpy as np; np.savez({:?}, ep0_qpos=np.zeros((6, 2)), ep0_ctrl=np.zeros((4, 1)))", bad.display().to_string())]);
    refused(&bad, &out, None, &["bad.npz", "ep0_qpos", "6 rows"]);
    // Two done flags per step (a fuzzed archive once made the importer panic).
    let flags = d.join("flags.npz");
    run_python(&["-c", &format!("import numpy as np; np.savez({:?}, ep0_obs=np.zeros((5, 2)), ep0_act=np.zeros((4, 1)), ep0_done=np.zeros((4, 2), bool))", flags.display().to_string())]);
    refused(&flags, &out, None, &["flags.npz", "ep0_done", "one flag per step"]);
    let map = d.join("map.toml");
    std::fs::write(&map, "layout = \"flat\"\ncut = [\"dones\"]\n").unwrap();
    refused(&bad, &out, Some(map.clone()), &["bad.npz", "dones", "cut"]);
    std::fs::write(&map, "layout = \"flat\"\nunknown_key = 1\n").unwrap();
    refused(&bad, &out, Some(map), &["map.toml", "unknown_key"]);
}
