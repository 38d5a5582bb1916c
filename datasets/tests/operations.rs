//! Merge, mix, filter, split, query and the transition view on datasets whose values are known
//! in closed form.

mod common;

use common::*;
use taxel_datasets::merge::{merge, MergeOptions, Source};
use taxel_datasets::split::{kfold, SplitOptions};
use taxel_datasets::transitions::{Batch, Sampler, Transitions};
use taxel_datasets::{Dataset, Error};

fn episodes(n: usize, task: &'static str, seed: usize) -> Vec<SynthEpisode> {
    (0..n)
        .map(|i| SynthEpisode {
            length: 20 + (i * 37 + seed * 11) % 61,
            task,
            terminated: i % 3 != 0,
            label: (i % 2) as i64,
        })
        .collect()
}

fn total(eps: &[SynthEpisode]) -> u64 {
    eps.iter().map(|e| e.length as u64).sum()
}

#[test]
fn merge_concatenates_reindexes_and_records_sources() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (episodes(6, "push cuboid", 1), episodes(4, "push cylinder", 2));
    write_synth(&dir.path().join("cuboid"), &a);
    write_synth(&dir.path().join("cylinder"), &b);
    let sources = vec![
        Source { tag: "cuboid".into(), path: dir.path().join("cuboid") },
        Source { tag: "cylinder".into(), path: dir.path().join("cylinder") },
    ];
    let out = dir.path().join("merged");
    let report = merge(&sources, &out, &MergeOptions::default(), &mut |_, _| {}).unwrap();
    assert_eq!(report.written.episodes, 10);
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.info.total_frames, total(&a) + total(&b));
    assert_eq!(ds.tasks, vec!["push cuboid", "push cylinder"]);
    let src: Vec<&str> = ds.episodes.iter().map(|e| e.source.as_deref().unwrap()).collect();
    assert_eq!(src, [vec!["cuboid"; 6], vec!["cylinder"; 4]].concat());
    let index = ds.load_f32(&["index"]).unwrap().data;
    assert!(index.iter().enumerate().all(|(i, &v)| v == i as f32));
    let ep = ds.load_f32(&["episode_index"]).unwrap().data;
    let task = ds.load_f32(&["task_index"]).unwrap().data;
    let obs = ds.load_f32(&["observation.state"]).unwrap();
    for r in 0..obs.rows {
        // The first observation value is the episode's index in its source.
        let e = ep[r] as usize;
        let local = if e < 6 { e } else { e - 6 };
        assert_eq!(obs.row(r)[0], local as f32);
        assert_eq!(task[r], if e < 6 { 0.0 } else { 1.0 });
    }
    let taxel = ds.provenance().unwrap();
    assert_eq!(taxel["merge"]["sources"][1]["tag"], "cylinder");
    // Per-dataset stats were recomputed over the union: reward mean = mean of t/10 over frames.
    let stats = ds.stats().unwrap();
    let reward = &stats.iter().find(|(n, _)| n == "next.reward").unwrap().1;
    let expected: f64 =
        a.iter().chain(&b).flat_map(|e| (0..e.length).map(|t| t as f64 / 10.0)).sum::<f64>()
            / ds.info.total_frames as f64;
    assert!((reward.mean[0] - expected).abs() < 1e-5);
}

#[test]
fn mix_samples_episodes_to_the_requested_shares() {
    let dir = tempfile::tempdir().unwrap();
    let (old, new) = (episodes(80, "old", 3), episodes(80, "new", 4));
    write_synth(&dir.path().join("old"), &old);
    write_synth(&dir.path().join("new"), &new);
    let sources = vec![
        Source { tag: "old".into(), path: dir.path().join("old") },
        Source { tag: "new".into(), path: dir.path().join("new") },
    ];
    let options = MergeOptions {
        mix: Some(vec![("old".into(), 0.4), ("new".into(), 0.6)]),
        frames: Some(3000),
        seed: 9,
    };
    let report = merge(&sources, &dir.path().join("mix"), &options, &mut |_, _| {}).unwrap();
    let old_frames = report.sources[0].frames as f64;
    let new_frames = report.sources[1].frames as f64;
    // Episodes hold 20..80 frames, so each share can miss by at most half an episode.
    assert!((old_frames - 1200.0).abs() <= 40.0, "old {old_frames}");
    assert!((new_frames - 1800.0).abs() <= 40.0, "new {new_frames}");
    let again = merge(&sources, &dir.path().join("mix2"), &options, &mut |_, _| {}).unwrap();
    assert_eq!(again.sources[0].frames, report.sources[0].frames, "same seed, same sample");
    let too_many = MergeOptions { frames: Some(10 * total(&old)), ..options };
    let err = merge(&sources, &dir.path().join("mix3"), &too_many, &mut |_, _| {}).unwrap_err();
    assert!(err.to_string().contains("old holds"), "{err}");
    assert!(!dir.path().join("mix3").exists());
}

#[test]
fn merge_refuses_incompatible_inputs_naming_the_first_difference() {
    let dir = tempfile::tempdir().unwrap();
    write_synth(&dir.path().join("a"), &episodes(2, "a", 0));
    let mut spec = synth_spec();
    spec.fps = 20;
    let mut w = taxel_datasets::DatasetWriter::create(&dir.path().join("b"), spec).unwrap();
    w.write_episode(
        &synth_batch(0, &episodes(1, "b", 0)[0]),
        taxel_datasets::FrameTasks::Same("b"),
        None,
    )
    .unwrap();
    w.finish().unwrap();
    let sources = vec![
        Source { tag: "a".into(), path: dir.path().join("a") },
        Source { tag: "b".into(), path: dir.path().join("b") },
    ];
    let err = merge(&sources, &dir.path().join("m"), &MergeOptions::default(), &mut |_, _| {})
        .unwrap_err();
    assert_eq!(err.to_string(), "cannot merge a and b: fps 10 vs 20");
    assert!(!dir.path().join("m").exists());
}

#[test]
fn stratified_folds_balance_classes_and_groups_never_split() {
    let dir = tempfile::tempdir().unwrap();
    let eps: Vec<SynthEpisode> = (0..53)
        .map(|i| SynthEpisode {
            length: 3,
            task: ["obj-1", "obj-2", "obj-3", "obj-4", "obj-5", "obj-6", "obj-7"][i % 7],
            terminated: true,
            label: (i % 3 == 0) as i64,
        })
        .collect();
    write_synth(&dir.path().join("d"), &eps);
    let ds = Dataset::open(&dir.path().join("d")).unwrap();
    let split = kfold(
        &ds,
        &SplitOptions { folds: 5, stratify: Some("label".into()), group: None, seed: 1 },
    )
    .unwrap();
    for label in [0, 1] {
        let per_fold: Vec<usize> = (0..5)
            .map(|k| (0..53).filter(|&e| split.assignment[e] == k && eps[e].label == label).count())
            .collect();
        let (lo, hi) = (per_fold.iter().min().unwrap(), per_fold.iter().max().unwrap());
        assert!(hi - lo <= 1, "label {label}: {per_fold:?}");
    }
    let grouped = kfold(
        &ds,
        &SplitOptions {
            folds: 5,
            stratify: Some("label".into()),
            group: Some("task".into()),
            seed: 1,
        },
    )
    .unwrap();
    for obj in 0..7 {
        let folds: std::collections::BTreeSet<usize> =
            (0..53).filter(|e| e % 7 == obj).map(|e| grouped.assignment[e]).collect();
        assert_eq!(folds.len(), 1, "object {obj} spans folds {folds:?}");
    }
    assert!((0..5).all(|k| grouped.assignment.contains(&k)), "every fold is used");
    taxel_datasets::split::save_kfold(&ds, &grouped).unwrap();
    assert_eq!(taxel_datasets::split::load_kfold(&ds).unwrap(), grouped);
    let err =
        kfold(&ds, &SplitOptions { folds: 8, group: Some("task".into()), ..Default::default() })
            .unwrap_err();
    assert!(err.to_string().contains("8 folds need at least 8 groups"), "{err}");
}

#[test]
fn query_and_filter_select_by_predicate() {
    let dir = tempfile::tempdir().unwrap();
    let eps = episodes(5, "t", 5);
    write_synth(&dir.path().join("d"), &eps);
    let ds = Dataset::open(&dir.path().join("d")).unwrap();
    let df = taxel_datasets::query::query(
        &ds,
        "SELECT COUNT(*) AS n, SUM(\"next.reward\") AS r FROM frames",
    )
    .unwrap();
    let n = df
        .column("n")
        .unwrap()
        .cast(&polars_core::prelude::DataType::Int64)
        .unwrap()
        .i64()
        .unwrap()
        .get(0)
        .unwrap();
    assert_eq!(n as u64, total(&eps));
    let r = df
        .column("r")
        .unwrap()
        .cast(&polars_core::prelude::DataType::Float64)
        .unwrap()
        .f64()
        .unwrap()
        .get(0)
        .unwrap();
    let expected: f64 = eps.iter().flat_map(|e| (0..e.length).map(|t| t as f64 / 10.0)).sum();
    assert!((r - expected).abs() < 1e-3);

    // Whole episodes that contain a frame with t >= 50: those longer than 50.
    let report = taxel_datasets::filter::filter(
        &ds,
        "\"frame_index\" >= 50",
        false,
        &dir.path().join("long"),
        &mut |_, _| {},
    )
    .unwrap();
    let long: Vec<&SynthEpisode> = eps.iter().filter(|e| e.length > 50).collect();
    assert_eq!(report.written.episodes, long.len() as u64);
    assert_eq!(report.written.frames, long.iter().map(|e| e.length as u64).sum::<u64>());
    // Frames only: the first ten of each episode, re-numbered.
    let report = taxel_datasets::filter::filter(
        &ds,
        "frame_index < 10",
        true,
        &dir.path().join("head"),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(report.written.frames, 50);
    let head = Dataset::open(&dir.path().join("head")).unwrap();
    assert!(head.episodes.iter().all(|e| e.length == 10));
}

#[test]
fn transitions_pair_frames_within_episodes_and_keep_terminals() {
    let dir = tempfile::tempdir().unwrap();
    let eps = vec![
        SynthEpisode { length: 4, task: "t", terminated: true, label: 0 },
        SynthEpisode { length: 3, task: "t", terminated: false, label: 0 },
    ];
    write_synth(&dir.path().join("d"), &eps);
    let ds = Dataset::open(&dir.path().join("d")).unwrap();
    let t = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    // Episode 0: frames 0..3 with frame 3 terminal (4 transitions); episode 1 truncated:
    // frames 4, 5 (its last frame, 6, has no successor).
    assert_eq!(t.starts, vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(t.next, vec![1, 2, 3, 3, 5, 6]);
    let mut batch = Batch::new(64, t.obs.width, t.action.width);
    let mut sampler = Sampler::new(3);
    sampler.sample(&t, &mut batch).unwrap();
    for i in 0..64 {
        let obs = &batch.obs[i * 4..i * 4 + 4];
        let next = &batch.next_obs[i * 4..i * 4 + 4];
        let (ep, step) = (obs[0], obs[1]);
        assert_eq!(batch.action[i * 2], step);
        assert_eq!(batch.reward[i], step / 10.0);
        let terminal = ep == 0.0 && step == 3.0;
        assert_eq!(batch.done[i], if terminal { 1.0 } else { 0.0 });
        assert_eq!(next[0], ep, "next observation from the same episode");
        assert_eq!(next[1], if terminal { step } else { step + 1.0 });
    }
    let mut again = Batch::new(64, 4, 2);
    Sampler::new(3).sample(&t, &mut again).unwrap();
    assert_eq!(again.obs, batch.obs, "seeded sampling repeats");
}

/// A dataset of one-frame truncated episodes has no transition: sampling from it is an error,
/// not a panic.
#[test]
fn sampling_without_transitions_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let eps = vec![SynthEpisode { length: 1, task: "t", terminated: false, label: 0 }; 3];
    write_synth(&dir.path().join("d"), &eps);
    let ds = Dataset::open(&dir.path().join("d")).unwrap();
    let t = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    assert!(t.is_empty());
    let mut batch = Batch::new(8, t.obs.width, t.action.width);
    assert!(matches!(Sampler::new(0).sample(&t, &mut batch), Err(Error::NoTransitions)));
}

#[test]
fn writer_refuses_non_finite_rewards_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d");
    let mut w = taxel_datasets::DatasetWriter::create(&out, synth_spec()).unwrap();
    let good = synth_batch(0, &episodes(1, "t", 0)[0]);
    let schema = good.schema();
    let mut cols: Vec<(&str, arrow::array::ArrayRef)> = schema
        .fields()
        .iter()
        .map(|f| f.name().as_str())
        .zip(good.columns().iter().cloned())
        .collect();
    let n = good.num_rows();
    cols[2].1 =
        std::sync::Arc::new(arrow::array::Float32Array::from_iter_values((0..n).map(|t| {
            if t == 3 {
                f32::NAN
            } else {
                0.0
            }
        })));
    let bad = batch(cols);
    let err = w.write_episode(&bad, taxel_datasets::FrameTasks::Same("t"), None).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Episode { episode: 0, problem: taxel_datasets::EpisodeError::Column { .. }, .. }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("column next.reward: NaN at frame 3"), "{err}");
    drop(w);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no partial dataset is left");
}

#[test]
fn datasets_spread_over_several_files_read_as_one() {
    let dir = tempfile::tempdir().unwrap();
    let eps = episodes(7, "t", 6);
    let out = dir.path().join("d");
    let mut w = taxel_datasets::DatasetWriter::create(&out, synth_spec()).unwrap();
    w.set_file_size_limit(1);
    for (i, e) in eps.iter().enumerate() {
        w.write_episode(&synth_batch(i, e), taxel_datasets::FrameTasks::Same(e.task), None)
            .unwrap();
    }
    w.finish().unwrap();
    let ds = Dataset::open(&out).unwrap();
    assert_eq!(ds.files.len(), 7, "one episode per file past the limit");
    assert_eq!(ds.episodes.iter().map(|e| e.file).collect::<Vec<_>>(), (0..7).collect::<Vec<_>>());
    let obs = ds.load_f32(&["observation.state"]).unwrap();
    assert_eq!(obs.rows as u64, total(&eps));
    assert_eq!(obs.row(obs.rows - 1)[0], 6.0);
    let df =
        taxel_datasets::query::query(&ds, "SELECT COUNT(DISTINCT episode_index) AS n FROM frames")
            .unwrap();
    assert_eq!(
        df.column("n")
            .unwrap()
            .cast(&polars_core::prelude::DataType::Int64)
            .unwrap()
            .i64()
            .unwrap()
            .get(0),
        Some(7)
    );
    let t = Transitions::load(&ds, &["observation.state"], "action").unwrap();
    assert!(
        t.next
            .iter()
            .zip(&t.starts)
            .all(|(n, s)| obs.row(*n as usize)[0] == obs.row(*s as usize)[0]),
        "successors stay in their episode"
    );
}

#[test]
fn statistics_recomputed_from_the_data_have_their_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let eps = episodes(9, "t", 7);
    write_synth(&dir.path().join("d"), &eps);
    let ds = Dataset::open(&dir.path().join("d")).unwrap();
    let fresh = ds.recompute_stats().unwrap().finish();
    let get = |name: &str| fresh.iter().find(|(n, _)| n == name).unwrap().1.clone();
    // observation.state = (episode, t, t², 1): over all frames, mean t and max t² follow from the lengths.
    let steps: Vec<f64> = eps.iter().flat_map(|e| (0..e.length).map(|t| t as f64)).collect();
    let mean_t = steps.iter().sum::<f64>() / steps.len() as f64;
    let var_t = steps.iter().map(|t| (t - mean_t).powi(2)).sum::<f64>() / steps.len() as f64;
    let longest = eps.iter().map(|e| e.length).max().unwrap() as f64 - 1.0;
    let state = get("observation.state");
    assert_eq!(state.count, steps.len() as u64);
    assert!((state.mean[1] - mean_t).abs() < 1e-9 && (state.std[1] - var_t.sqrt()).abs() < 1e-9);
    assert_eq!(
        (state.max[2], state.min[3], state.max[3], state.std[3]),
        (longest * longest, 1.0, 1.0, 0.0)
    );
    let reward = get("next.reward");
    assert!((reward.mean[0] - mean_t / 10.0).abs() < 1e-6);
}
