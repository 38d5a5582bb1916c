//! `taxel relabel`: seed 000's reward computed anew over a dataset on disk equals its closed form,
//! the goal ends the episode there (keeping the frame after it as the final observation when
//! the dataset keeps final observations), and every other column is copied as it was.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, BooleanArray, Float32Array};
use indexmap::IndexMap;
use taxel_datasets::columns::{append_f64, frames};
use taxel_datasets::{Dataset, DatasetSpec, DatasetWriter, Dtype, Feature, FrameTasks};
use taxel_features::reward::relabel::relabel;
use taxel_features::reward::RewardSpec;

/// Object positions (m) of two episodes: 6 mm a frame (the 20 mm goal is passed on the step
/// into frame 4, at 24 mm), and 2 mm a frame (never reached).
const EPISODES: [&[f32]; 2] =
    [&[0.0, 0.006, 0.012, 0.018, 0.024, 0.030], &[0.0, 0.002, 0.004, 0.006, 0.008]];
/// Every frame's normal forces: the largest, 0.5 N, lies between f_n^l = 0.2 and f_n^h = 1.5 N.
const FORCE: [f32; 3] = [0.1, 0.5, 0.2];

fn dataset(dir: &Path, name: &str, final_observation: bool) -> PathBuf {
    let out = dir.join(name);
    let mut features = IndexMap::new();
    features.insert("observation.x".to_owned(), Feature::new(Dtype::Float32, vec![1]));
    features.insert("observation.force".to_owned(), Feature::new(Dtype::Float32, vec![3]));
    features.insert("action".to_owned(), Feature::new(Dtype::Float32, vec![3]));
    for flag in ["next.done", "next.truncated"]
        .into_iter()
        .chain(final_observation.then_some("final_observation"))
    {
        features.insert(flag.to_owned(), Feature::new(Dtype::Bool, vec![1]));
    }
    let mut w = DatasetWriter::create(
        &out,
        DatasetSpec {
            fps: 10,
            robot_type: None,
            features: features.clone(),
            record_sources: false,
        },
    )
    .unwrap();
    for xs in EPISODES {
        let n = xs.len();
        let last = |t: usize| Some(t + 1 == n);
        let mut cols: Vec<(String, ArrayRef)> = vec![
            ("observation.x".into(), Arc::new(Float32Array::from(xs.to_vec()))),
            ("observation.force".into(), Arc::new(Float32Array::from(FORCE.repeat(n)))),
            (
                "action".into(),
                Arc::new(Float32Array::from((0..3 * n).map(|i| i as f32).collect::<Vec<_>>())),
            ),
            ("next.done".into(), Arc::new((0..n).map(|_| Some(false)).collect::<BooleanArray>())),
            // The episode was cut by a time limit: its last step (the last frame, or the one before
            // the final observation) is truncated.
            (
                "next.truncated".into(),
                Arc::new(
                    (0..n)
                        .map(|t| Some(t + 1 + final_observation as usize == n))
                        .collect::<BooleanArray>(),
                ),
            ),
        ];
        if final_observation {
            cols.push((
                "final_observation".into(),
                Arc::new((0..n).map(last).collect::<BooleanArray>()),
            ));
        }
        w.write_episode(&frames(&features, cols).unwrap(), FrameTasks::Same("push"), None).unwrap();
    }
    w.finish().unwrap();
    out
}

fn column(ds: &Dataset, ep: u64, name: &str) -> Vec<f64> {
    let w = ds.info.feature(name).unwrap().width();
    let b = ds.read_episode(ep, Some(&[name])).unwrap();
    let mut v = Vec::new();
    append_f64(b.column(0).as_ref(), w, &mut v).unwrap();
    v
}

fn seed000() -> RewardSpec {
    toml::from_str("preset = \"seed000\"\nobject_position = \"observation.x\"\nnormal_force = \"observation.force\"\n").unwrap()
}

/// r = r_t + k_o · d_o + r_f (+ k_g · d_g at the goal): −0.1 + 5 · (mm moved) + (0.5 − 0.2)².
fn closed_form(mm: f64, goal: bool) -> f64 {
    -0.1 + 5.0 * mm + 0.3f64.powi(2) + if goal { 2.0 * 20.0 } else { 0.0 }
}

fn close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-4, "{what}: {got:?} vs {want:?}");
    }
}

#[test]
fn seed000_rewards_of_a_dataset_equal_their_closed_form() {
    let dir = tempfile::tempdir().unwrap();
    let src = Dataset::open(&dataset(dir.path(), "built", false)).unwrap();
    let r = relabel(&src, &seed000(), &dir.path().join("relabelled")).unwrap();
    assert_eq!(
        (r.goals, r.frames_dropped),
        (1, 2),
        "episode 0 ends at its goal, its two later frames dropped"
    );
    let ds = Dataset::open(&r.written.path).unwrap();
    // Episode 0: steps 0..3 move 6 mm each; the step into frame 4 passes 20 mm and is terminal.
    let want: Vec<f64> = (0..4).map(|t| closed_form(6.0, t == 3)).collect();
    close(&column(&ds, 0, "next.reward"), &want, "episode 0 rewards");
    assert_eq!(column(&ds, 0, "next.done"), vec![0.0, 0.0, 0.0, 1.0]);
    assert_eq!(column(&ds, 0, "next.truncated"), vec![0.0; 4]);
    close(&column(&ds, 0, "observation.x"), &[0.0, 0.006, 0.012, 0.018], "copied positions");
    // Episode 1 never reaches the goal: its last frame reads itself (no displacement) and keeps
    // its truncation.
    let want: Vec<f64> =
        (0..5).map(|t| closed_form(if t < 4 { 2.0 } else { 0.0 }, false)).collect();
    close(&column(&ds, 1, "next.reward"), &want, "episode 1 rewards");
    assert_eq!(column(&ds, 1, "next.truncated"), vec![0.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(
        column(&ds, 1, "action"),
        (0..15).map(|i| i as f64).collect::<Vec<_>>(),
        "every other column is copied as it was"
    );
    let taxel = ds.provenance().unwrap();
    assert_eq!(
        taxel["reward"]["spec"]["preset"], "retrieval",
        "written by its name; the spec said seed000, its first name"
    );
    assert_eq!(taxel["reward"]["goals"], 1);
}

#[test]
fn a_goal_keeps_the_next_frame_as_the_final_observation() {
    let dir = tempfile::tempdir().unwrap();
    let src = Dataset::open(&dataset(dir.path(), "logged", true)).unwrap();
    let r = relabel(&src, &seed000(), &dir.path().join("relabelled")).unwrap();
    assert_eq!((r.goals, r.frames_dropped), (1, 1));
    let ds = Dataset::open(&r.written.path).unwrap();
    let want: Vec<f64> = (0..4).map(|t| closed_form(6.0, t == 3)).chain([0.0]).collect();
    close(&column(&ds, 0, "next.reward"), &want, "episode 0 rewards");
    assert_eq!(
        column(&ds, 0, "final_observation"),
        vec![0.0, 0.0, 0.0, 0.0, 1.0],
        "the state the goal step reached"
    );
    assert_eq!(column(&ds, 0, "next.done"), vec![0.0, 0.0, 0.0, 1.0, 0.0]);
    // Episode 1: four steps, the fifth frame its final observation (no reward of its own).
    let want: Vec<f64> = (0..4).map(|_| closed_form(2.0, false)).chain([0.0]).collect();
    close(&column(&ds, 1, "next.reward"), &want, "episode 1 rewards");
    let t =
        taxel_datasets::transitions::Transitions::load(&ds, &["observation.x"], "action").unwrap();
    assert_eq!(t.len(), 8, "4 transitions an episode; none starts on a final observation");
}

#[test]
fn an_expression_over_a_dataset_and_a_missing_column() {
    let dir = tempfile::tempdir().unwrap();
    let src = Dataset::open(&dataset(dir.path(), "built", false)).unwrap();
    let spec: RewardSpec = toml::from_str("preset = \"expression\"\nexpr = \"1000 * (observation.x - prev(observation.x)) - max(observation.force)\"\n").unwrap();
    let r = relabel(&src, &spec, &dir.path().join("expr")).unwrap();
    let ds = Dataset::open(&r.written.path).unwrap();
    close(&column(&ds, 0, "next.reward"), &[5.5, 5.5, 5.5, 5.5, 5.5, -0.5], "episode 0");
    let bad: RewardSpec = toml::from_str("preset = \"seed004\"\nangular_velocity = \"observation.omega\"\nheight = \"observation.x\"\n").unwrap();
    let out = dir.path().join("bad");
    let err = relabel(&src, &bad, &out).unwrap_err().to_string();
    assert!(err.contains("observation.omega") && err.contains("observation.force"), "{err}");
    assert!(!out.exists(), "nothing is left behind");
}
