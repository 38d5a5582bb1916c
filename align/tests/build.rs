//! `taxel build`: the push recording built from each of its nine containers gives one dataset;
//! values at every tick equal what the truth JSON gives under hold / linear / next-action rules;
//! reward presets and done rules on a recording written here by the mcap crate (JSON messages
//! with known displacements and forces) equal their closed forms; bad specs and data are refused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;
use taxel_align::spec::{BuildSpec, FirstTick, Resample, Stale};
use taxel_align::{build, Built};
use taxel_datasets::columns::append_f64;
use taxel_datasets::Dataset;
use taxel_ingest::ingest::IngestOptions;
use taxel_test_support::{fixtures, root};

fn load_json(path: &Path) -> Value {
    serde_json::from_str(
        &std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap()
}

fn options() -> IngestOptions {
    IngestOptions { topics: None, recover: false, jobs: 1, msg_path: None }
}

fn push_spec() -> BuildSpec {
    BuildSpec::read(&root().join("examples/push_build.toml")).unwrap()
}

fn spec_from(text: &str) -> BuildSpec {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("spec.toml");
    std::fs::write(&p, text).unwrap();
    BuildSpec::read(&p).unwrap()
}

fn column(ds: &Dataset, ep: u64, name: &str) -> Vec<f64> {
    let w = ds.info.feature(name).unwrap_or_else(|| panic!("no {name}")).width();
    let b = ds.read_episode(ep, Some(&[name])).unwrap();
    let mut v = Vec::new();
    append_f64(b.column(0).as_ref(), w, &mut v).unwrap();
    v
}

fn run(spec: &BuildSpec, input: &Path, dir: &Path, name: &str) -> (Built, Dataset) {
    let out = dir.join(name);
    let built = build(spec, &[input.to_owned()], &out, &options()).unwrap();
    let ds = Dataset::open(&out).unwrap();
    (built, ds)
}

const COLUMNS: [&str; 6] = [
    "observation.tactile",
    "observation.wrench",
    "observation.ee_position",
    "action",
    "next.done",
    "next.truncated",
];

#[test]
fn nine_containers_build_the_same_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let f = fixtures();
    let inputs: Vec<PathBuf> = [
        "ros1/push_uncompressed.bag",
        "ros1/push_bz2.bag",
        "ros1/push_lz4.bag",
        "ros2/push_sqlite",
        "ros2/push_mcap",
        "mcap/ros1_zstd.mcap",
        "mcap/ros2_lz4.mcap",
        "mcap/ros2_unindexed.mcap",
        "mcap/json_uncompressed.mcap",
    ]
    .iter()
    .map(|p| f.join(p))
    .collect();
    let spec = push_spec();
    let mut first: Option<Vec<Vec<f64>>> = None;
    for (i, input) in inputs.iter().enumerate() {
        let (built, ds) = run(&spec, input, dir.path(), &format!("ds{i}"));
        assert_eq!(built.written.episodes, 2, "{}", input.display());
        let values: Vec<Vec<f64>> = (0..ds.episodes.len() as u64)
            .flat_map(|e| COLUMNS.iter().map(move |c| (e, c)))
            .map(|(e, c)| column(&ds, e, c))
            .collect();
        match &first {
            None => first = Some(values),
            Some(f) => {
                assert!(f == &values, "{} differs from {}", input.display(), inputs[0].display())
            }
        }
    }
}

fn hold<'a>(m: &[(i64, &'a Value)], t: i64) -> (i64, &'a Value) {
    m.iter().rev().find(|(s, _)| *s <= t).copied().unwrap()
}

/// The truth's messages of `topic`: (log_time, message).
fn messages<'a>(truth: &'a Value, topic: &str) -> Vec<(i64, &'a Value)> {
    let t = truth["topics"].as_array().unwrap().iter().find(|t| t["topic"] == topic).unwrap();
    t["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["log_time"].as_i64().unwrap(), &m["message"]))
        .collect()
}

fn f32s(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    v.into_iter().map(|x| x as f32 as f64).collect()
}

#[test]
fn values_at_each_tick_follow_hold_linear_and_next_action_from_the_truth() {
    let truth = load_json(&fixtures().join("mcap/ros2_lz4.mcap.truth.json"));
    let dir = tempfile::tempdir().unwrap();
    let mut spec = push_spec();
    spec.observation[1].resample = Resample::Linear;
    let (built, ds) = run(&spec, &fixtures().join("mcap/ros2_lz4.mcap"), dir.path(), "ds");
    let taxel: Value = load_json(&dir.path().join("ds/meta/taxel.json"));
    assert_eq!(taxel["build"]["non_causal_features"], serde_json::json!(["observation.wrench"]));
    assert_eq!(taxel["build"]["spec"]["fps"], 10);

    let markers = messages(&truth, "/episode");
    let (xela, wrench, pose, action) = (
        messages(&truth, "/xServTopic"),
        messages(&truth, "/ft_sensor/wrench"),
        messages(&truth, "/ee_pose"),
        messages(&truth, "/policy/action"),
    );
    let first_at = |m: &[(i64, &Value)], t: i64| m.iter().find(|(s, _)| *s >= t).unwrap().0;
    for (e, pair) in markers.chunks(2).enumerate() {
        let (start, end) = (pair[0].0, pair[1].0);
        let t0 = [first_at(&xela, start), first_at(&wrench, start), first_at(&pose, start)]
            .into_iter()
            .max()
            .unwrap();
        let mut ticks: Vec<i64> =
            (0..).map(|k| t0 + k * 100_000_000).take_while(|&t| t <= end).collect();
        ticks.retain(|&t| action.iter().any(|(s, _)| *s >= t && *s <= end));
        assert_eq!(ds.episodes[e].length as usize, ticks.len(), "episode {e}");
        assert_eq!(built.episodes[e].frames, ticks.len());
        let (tac, wr, pos, act) = (
            column(&ds, e as u64, "observation.tactile"),
            column(&ds, e as u64, "observation.wrench"),
            column(&ds, e as u64, "observation.ee_position"),
            column(&ds, e as u64, "action"),
        );
        for (k, &t) in ticks.iter().enumerate() {
            let x = hold(&xela, t).1;
            let forces = x["sensors"][0]["forces"].as_array().unwrap();
            let want: Vec<f64> =
                f32s(forces.iter().flat_map(|f| ["x", "y", "z"].map(|a| f[a].as_f64().unwrap())));
            assert_eq!(&tac[k * 48..(k + 1) * 48], &want[..], "tactile, episode {e} frame {k}");
            let p = hold(&pose, t).1["pose"]["position"].clone();
            assert_eq!(
                &pos[k * 3..(k + 1) * 3],
                &f32s(["x", "y", "z"].map(|a| p[a].as_f64().unwrap()))[..]
            );
            // Linear: between the samples around the tick.
            let i = wrench.iter().rposition(|(s, _)| *s <= t).unwrap();
            let (ta, a) = wrench[i];
            let want: Vec<f64> = if ta == t {
                f32s(["x", "y", "z"].map(|c| a["wrench"]["force"][c].as_f64().unwrap()))
            } else {
                let (tb, b) = wrench[i + 1];
                let w = (t - ta) as f64 / (tb - ta) as f64;
                f32s(["x", "y", "z"].map(|c| {
                    let (va, vb) = (
                        a["wrench"]["force"][c].as_f64().unwrap(),
                        b["wrench"]["force"][c].as_f64().unwrap(),
                    );
                    va + (vb - va) * w
                }))
            };
            for (g, w) in wr[k * 3..(k + 1) * 3].iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-6 * w.abs().max(1.0),
                    "wrench, episode {e} frame {k}: {g} vs {w}"
                );
            }
            // The action the policy sent after seeing the frame.
            let next = action.iter().find(|(s, _)| *s >= t).unwrap().1;
            let want = f32s(next["data"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()));
            assert_eq!(&act[k * 3..(k + 1) * 3], &want[..], "action, episode {e} frame {k}");
        }
        let trunc = column(&ds, e as u64, "next.truncated");
        assert_eq!(trunc.iter().sum::<f64>(), 1.0);
        assert_eq!(*trunc.last().unwrap(), 1.0, "an episode cut by its end marker is truncated");
    }
}

/// μ_FFT by the definition (seed 000, III-B-1): the mean over the bins k ≤ N/2 above 30 Hz of
/// |Σ_t x_t e^{−2πikt/N}| / N, summed term by term (the independent reference).
fn direct_mu_fft(window: &[f64], fs: f64) -> f64 {
    let n = window.len();
    let bins: Vec<usize> = (0..=n / 2).filter(|&k| k as f64 * fs / n as f64 > 30.0).collect();
    let magnitude = |k: usize| {
        let (re, im) = window.iter().enumerate().fold((0.0, 0.0), |(re, im), (t, x)| {
            let a = -2.0 * std::f64::consts::PI * (k * t) as f64 / n as f64;
            (re + x * a.cos(), im + x * a.sin())
        });
        (re * re + im * im).sqrt() / n as f64
    };
    bins.iter().map(|&k| magnitude(k)).sum::<f64>() / bins.len() as f64
}

#[test]
fn mu_fft_is_computed_on_the_pads_100_hz_samples_not_the_10_hz_frames() {
    let truth = load_json(&fixtures().join("mcap/ros2_lz4.mcap.truth.json"));
    let dir = tempfile::tempdir().unwrap();
    let (built, ds) = run(&push_spec(), &fixtures().join("mcap/ros2_lz4.mcap"), dir.path(), "ds");
    assert_eq!(ds.info.fps, 10);
    // The pad's samples: (log_time, Σ shear x over the 16 taxels).
    let xela: Vec<(i64, f64)> = messages(&truth, "/xServTopic")
        .into_iter()
        .map(|(t, m)| {
            (
                t,
                m["sensors"][0]["forces"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|f| f["x"].as_f64().unwrap())
                    .sum(),
            )
        })
        .collect();
    let (mut defined, mut bursts) = (0, 0);
    for (e, report) in built.episodes.iter().enumerate() {
        let (mu, valid) = (
            column(&ds, e as u64, "observation.slip"),
            column(&ds, e as u64, "observation.slip.valid"),
        );
        assert_eq!(mu.len(), report.frames);
        for (k, (&got, &ok)) in mu.iter().zip(&valid).enumerate() {
            let tick = report.start_ns + k as i64 * 100_000_000;
            let last = xela.iter().rposition(|(t, _)| *t <= tick).unwrap();
            // The samples since the last gap (the 0.8 s between episodes), at most 32.
            let mut first = last;
            while first > 0
                && last - first + 1 < 32
                && xela[first].0 - xela[first - 1].0 <= 15_000_000
            {
                first -= 1;
            }
            if last - first + 1 < 32 {
                assert_eq!((got, ok), (0.0, 0.0), "episode {e} frame {k}: no full window yet");
                continue;
            }
            let window: Vec<f64> =
                xela[first..=last].iter().map(|(_, x)| *x as f32 as f64).collect();
            let want = direct_mu_fft(&window, 100.0);
            assert_eq!(ok, 1.0, "episode {e} frame {k}");
            assert!(
                (got - want).abs() <= 1e-5 * want.max(1e-3),
                "episode {e} frame {k}: {got} vs {want}"
            );
            defined += 1;
            bursts += (want > 0.01) as usize;
        }
    }
    // Most frames have a window; the recording's 35 Hz slip bursts show above 30 Hz.
    assert!(defined > 80 && bursts > 3, "{defined} frames defined, {bursts} with a burst");

    // The same feature computed on the 10 Hz frames, or at a stated rate the topic does not have,
    // is refused, never a constant 0 flagged valid.
    let mut spec = push_spec();
    spec.observation[3].encode = Some(taxel_align::spec::Encode::FftSlip {
        window: 32,
        cutoff_hz: 30.0,
        rate_hz: Some(50.0),
    });
    refused(
        &spec,
        &fixtures().join("mcap/ros2_lz4.mcap"),
        dir.path(),
        &["/xServTopic runs at 99.", "rate_hz 50"],
    );
    let mut spec = push_spec();
    spec.observation[3].encode =
        Some(taxel_align::spec::Encode::FftSlip { window: 32, cutoff_hz: 60.0, rate_hz: None });
    refused(
        &spec,
        &fixtures().join("mcap/ros2_lz4.mcap"),
        dir.path(),
        &["observation.slip", "no bin above the 60 Hz cut-off"],
    );
}

/// A recording of JSON messages written here by the mcap crate: /episode markers, /object with
/// the object's x position (m), /tactile with three normal forces (N), /biotac with a pressure and
/// a distance, /ball with an angular velocity and a height.
fn reward_recording(
    dir: &Path,
    positions: &[f64],
    forces: &[[f64; 3]],
    end_marker: bool,
) -> PathBuf {
    let file = dir.join("rewards.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
        .unwrap();
    let schema = |w: &mut mcap::Writer<_>, name: &str, props: &str| {
        w.add_schema(
            name,
            "jsonschema",
            format!(r#"{{"type":"object","properties":{props}}}"#).as_bytes(),
        )
        .unwrap()
    };
    let s_ep = schema(&mut w, "Marker", r#"{"data":{"type":"string"}}"#);
    let s_obj = schema(&mut w, "Object", r#"{"x":{"type":"number"}}"#);
    let s_tac =
        schema(&mut w, "Tactile", r#"{"normal":{"type":"array","items":{"type":"number"}}}"#);
    let s_bio = schema(
        &mut w,
        "Biotac",
        r#"{"pressure":{"type":"number"},"distance":{"type":"array","items":{"type":"number"}}}"#,
    );
    let s_ball = schema(&mut w, "Ball", r#"{"omega":{"type":"number"},"z":{"type":"number"}}"#);
    let meta = BTreeMap::new();
    let ep = w.add_channel(s_ep, "/episode", "json", &meta).unwrap();
    let obj = w.add_channel(s_obj, "/object", "json", &meta).unwrap();
    let tac = w.add_channel(s_tac, "/tactile", "json", &meta).unwrap();
    let bio = w.add_channel(s_bio, "/biotac", "json", &meta).unwrap();
    let ball = w.add_channel(s_ball, "/ball", "json", &meta).unwrap();
    let put = |w: &mut mcap::Writer<_>, ch: u16, t: u64, v: Value| {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: t,
                publish_time: t,
            },
            v.to_string().as_bytes(),
        )
        .unwrap()
    };
    let s = 1_000_000_000u64;
    put(&mut w, ep, s, serde_json::json!({"data": "episode_start push"}));
    for (k, (x, f)) in positions.iter().zip(forces).enumerate() {
        let t = s + k as u64 * 100_000_000;
        put(&mut w, obj, t, serde_json::json!({"x": x}));
        put(&mut w, tac, t, serde_json::json!({"normal": f}));
        put(&mut w, bio, t, serde_json::json!({"pressure": f[0], "distance": [x, 2.0 * x]}));
        put(&mut w, ball, t, serde_json::json!({"omega": f[1], "z": x}));
    }
    if end_marker {
        put(
            &mut w,
            ep,
            s + (positions.len() as u64 - 1) * 100_000_000,
            serde_json::json!({"data": "episode_end"}),
        );
    }
    w.finish().unwrap();
    drop(w);
    file
}

const REWARD_SPEC: &str = r#"
fps = 10
first_tick = "episode-start"
task = "marker"
[episodes]
by = "markers"
topic = "/episode"
start = "episode_start"
end = "episode_end"
[[observation]]
name = "observation.x"
topic = "/object"
field = "x"
[[observation]]
name = "observation.force"
topic = "/tactile"
field = "normal"
[[observation]]
name = "observation.pressure"
topic = "/biotac"
field = "pressure"
[[observation]]
name = "observation.distance"
topic = "/biotac"
field = "distance"
[[observation]]
name = "observation.omega"
topic = "/ball"
field = "omega"
[[observation]]
name = "observation.z"
topic = "/ball"
field = "z"
"#;

#[test]
fn reward_presets_and_done_rules_equal_their_closed_forms() {
    let dir = tempfile::tempdir().unwrap();
    // x advances 4 mm per step; forces cross f_n^l = 0.2 and f_n^h = 1.5 N.
    let positions: Vec<f64> = (0..8).map(|k| 0.004 * k as f64).collect();
    let forces: Vec<[f64; 3]> =
        [0.1, 0.5, 1.0, 2.0, 0.3, 0.7, 1.2, 0.1].iter().map(|&f| [f * 0.5, f, 0.0]).collect();
    let rec = reward_recording(dir.path(), &positions, &forces, true);

    // Seed 000 with d_g = 20 mm: the goal is reached when x − x0 ≥ 20 mm, at frame 5 → terminal.
    let spec = spec_from(&format!("{REWARD_SPEC}\n[reward]\npreset = \"seed000\"\nobject_position = \"observation.x\"\nnormal_force = \"observation.force\"\n"));
    let (built, ds) = run(&spec, &rec, dir.path(), "seed000");
    let r = column(&ds, 0, "next.reward");
    let mut want = Vec::new();
    for t in 0..5 {
        let f = forces[t + 1][1];
        let r_f = if f < 0.2 {
            0.0
        } else if f > 1.5 {
            -10.0
        } else {
            (f - 0.2) * (f - 0.2)
        };
        let mut r = -0.1 + 5.0 * 4.0 + r_f;
        if t == 4 {
            r += 2.0 * 20.0;
        }
        want.push(r);
    }
    assert_eq!(r.len(), 5, "the episode ends at the goal");
    for (g, w) in r.iter().zip(&want) {
        assert!((g - w).abs() < 1e-4, "seed000 reward {g} vs {w}");
    }
    assert_eq!(column(&ds, 0, "next.done"), vec![0., 0., 0., 0., 1.]);
    assert!(built.episodes[0].terminated);
    assert_eq!(ds.tasks[0], "push");

    // Seed 001: r = −(ρ1 p² + ρ2 ‖d‖²) of the next frame; the pressure limit fails the episode.
    let spec = spec_from(&format!("{REWARD_SPEC}\n[reward]\npreset = \"seed001\"\npressure = \"observation.pressure\"\ndistance = \"observation.distance\"\nrho1 = 2.0\nrho2 = 0.5\n[done]\n[[done.terminal]]\ncolumn = \"observation.pressure\"\nabove = 0.9\n"));
    let (_, ds) = run(&spec, &rec, dir.path(), "seed001");
    let r = column(&ds, 0, "next.reward");
    assert_eq!(r.len(), 3, "pressure 1.0 > 0.9 on frame 3: the step 2 → 3 ends the episode");
    for (t, g) in r.iter().enumerate() {
        let s = t + 1;
        let (p, x) = (forces[s][0], positions[s]);
        let w = -(2.0 * p * p + 0.5 * (x * x + 4.0 * x * x));
        assert!((g - w).abs() < 1e-5, "seed001 frame {t}: {g} vs {w}");
    }
    assert_eq!(*column(&ds, 0, "next.done").last().unwrap(), 1.0);

    // Seed 004: r = c_R θ̇ − c_L |z − z_d| with the thesis's constants, heights in mm; z here is
    // the lift above rest (0 to 28 mm), so z_d = 60 mm above the ground is 25 mm of it; a time
    // limit truncates.
    let spec = spec_from(&format!("{REWARD_SPEC}\n[reward]\npreset = \"seed004\"\nangular_velocity = \"observation.omega\"\nheight = \"observation.z\"\nheight_reference = \"rest\"\n[done]\ntime_limit = 0.45\n"));
    let (_, ds) = run(&spec, &rec, dir.path(), "seed004");
    let r = column(&ds, 0, "next.reward");
    assert_eq!(r.len(), 5, "ticks at 0 .. 0.4 s");
    for (t, g) in r.iter().enumerate() {
        let s = (t + 1).min(4);
        let w = 0.51 * forces[s][1] - 0.49 * (positions[s] * 1000.0 - 25.0).abs();
        assert!((g - w).abs() < 1e-5, "seed004 frame {t}: {g} vs {w}");
    }
    assert_eq!(column(&ds, 0, "next.truncated"), vec![0., 0., 0., 0., 1.]);
}

fn refused(spec: &BuildSpec, input: &Path, dir: &Path, want: &[&str]) {
    let out = dir.join("refused");
    let err = build(spec, &[input.to_owned()], &out, &options()).unwrap_err().to_string();
    for w in want {
        assert!(err.contains(w), "{err:?} should contain {w:?}");
    }
    assert!(!out.exists());
}

#[test]
fn bad_specs_and_data_are_refused_with_what_exists() {
    let dir = tempfile::tempdir().unwrap();
    let bag = fixtures().join("ros1/push_lz4.bag");
    let mut spec = push_spec();
    spec.observation[0].topic = "/xServTopik".into();
    refused(&spec, &bag, dir.path(), &["no topic \"/xServTopik\"", "nearest: /xServTopic"]);
    let mut spec = push_spec();
    spec.observation[1].field = "wrench.forse.{x,y,z}".into();
    refused(
        &spec,
        &bag,
        dir.path(),
        &["field \"wrench.forse.{x,y,z}\"", "no field \"forse\"", "nearest: force"],
    );
    let mut spec = push_spec();
    spec.observation[2].max_age = Some(0.001);
    refused(&spec, &bag, dir.path(), &["observation.ee_position", "past max_age"]);
    let mut spec = push_spec();
    spec.first_tick = FirstTick::EpisodeStart;
    refused(&spec, &bag, dir.path(), &["observation.tactile", "no sample at or before it"]);

    // A stale feature masked instead: flagged frames, counted.
    let mut spec = push_spec();
    spec.observation[2].max_age = Some(0.001);
    spec.observation[2].stale = Stale::Mask;
    let (built, ds) = run(&spec, &bag, dir.path(), "masked");
    let valid = column(&ds, 0, "observation.ee_position.valid");
    let masked = valid.iter().filter(|&&v| v == 0.0).count();
    assert!(masked > 0 && masked == built.episodes[0].masked_frames, "{masked} masked");

    // No end marker: an error by default, dropped or ended at the recording's end on request.
    let positions: Vec<f64> = (0..6).map(|k| 0.001 * k as f64).collect();
    let forces = vec![[0.1, 0.1, 0.1]; 6];
    let rec = reward_recording(dir.path(), &positions, &forces, false);
    let spec = spec_from(REWARD_SPEC);
    refused(&spec, &rec, dir.path(), &["no end marker", "unterminated"]);
    let spec = spec_from(
        &REWARD_SPEC
            .replace("end = \"episode_end\"", "end = \"episode_end\"\nunterminated = \"end\""),
    );
    let (built, _) = run(&spec, &rec, dir.path(), "ended");
    assert_eq!(built.episodes[0].frames, 6);
    assert!(built.notes.iter().any(|n| n.contains("no end marker")));

    // Messages stored out of time order: the topic table is in log-time order, so the build
    // holds each value from its own time (x = 3 at 200 ms, x = 2 at 300 ms).
    let file = dir.path().join("backwards.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
        .unwrap();
    let s = w
        .add_schema(
            "Object",
            "jsonschema",
            br#"{"type":"object","properties":{"x":{"type":"number"}}}"#,
        )
        .unwrap();
    let m = w
        .add_schema(
            "Marker",
            "jsonschema",
            br#"{"type":"object","properties":{"data":{"type":"string"}}}"#,
        )
        .unwrap();
    let ch = w.add_channel(s, "/object", "json", &BTreeMap::new()).unwrap();
    let ep = w.add_channel(m, "/episode", "json", &BTreeMap::new()).unwrap();
    for (c, t, v) in [
        (ep, 0u64, r#"{"data":"episode_start"}"#),
        (ch, 10, r#"{"x":1}"#),
        (ch, 300_000_000, r#"{"x":2}"#),
        (ch, 200_000_000, r#"{"x":3}"#),
        (ep, 400_000_000, r#"{"data":"episode_end"}"#),
    ] {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 0,
                log_time: t,
                publish_time: t,
            },
            v.as_bytes(),
        )
        .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let spec = spec_from("fps = 10\n[episodes]\nby = \"markers\"\ntopic = \"/episode\"\nstart = \"episode_start\"\nend = \"episode_end\"\n[[observation]]\nname = \"observation.x\"\ntopic = \"/object\"\nfield = \"x\"\n");
    let (_, ds) = run(&spec, &file, dir.path(), "sorted");
    assert_eq!(column(&ds, 0, "observation.x"), f32s([1.0, 1.0, 3.0, 2.0]));

    // Header stamps that go backwards (log times in order) are refused on the stamp clock.
    let file = dir.path().join("stamps_backwards.mcap");
    let mut w = mcap::WriteOptions::new()
        .profile("ros1")
        .create(std::io::BufWriter::new(std::fs::File::create(&file).unwrap()))
        .unwrap();
    let definition = format!("std_msgs/Header header\nfloat64 x\n{}\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n", "=".repeat(80));
    let s = w.add_schema("pkg/Stamped", "ros1msg", definition.as_bytes()).unwrap();
    let ch = w.add_channel(s, "/object", "ros1", &BTreeMap::new()).unwrap();
    let markers = w
        .add_schema(
            "Marker",
            "jsonschema",
            br#"{"type":"object","properties":{"data":{"type":"string"}}}"#,
        )
        .unwrap();
    let ep = w.add_channel(markers, "/episode", "json", &BTreeMap::new()).unwrap();
    let stamped = |stamp_ms: u32, x: f64| -> Vec<u8> {
        // ROS1 wire format: seq, stamp (secs, nsecs), frame_id (length 0), x.
        [
            0u32.to_le_bytes(),
            0u32.to_le_bytes(),
            (stamp_ms * 1_000_000).to_le_bytes(),
            0u32.to_le_bytes(),
        ]
        .concat()
        .into_iter()
        .chain(x.to_le_bytes())
        .collect()
    };
    let marker = |text: &str| format!(r#"{{"data":"{text}"}}"#).into_bytes();
    for (c, t, v) in [
        (ep, 0u64, marker("episode_start")),
        (ch, 10, stamped(10, 1.0)),
        (ch, 100_000_000, stamped(300, 2.0)),
        (ch, 200_000_000, stamped(200, 3.0)),
        (ep, 400_000_000, marker("episode_end")),
    ] {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: c,
                sequence: 0,
                log_time: t,
                publish_time: t,
            },
            &v,
        )
        .unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let mut spec = spec;
    spec.clock = "header.stamp".into();
    refused(&spec, &file, dir.path(), &["/object", "time goes backwards at row 2"]);
}

#[test]
fn episodes_by_file_and_by_gap() {
    let dir = tempfile::tempdir().unwrap();
    let positions: Vec<f64> = (0..8).map(|k| 0.001 * k as f64).collect();
    let rec = reward_recording(dir.path(), &positions, &[[0.0; 3]; 8], true);
    let body =
        REWARD_SPEC.split("[[observation]]").skip(1).collect::<Vec<_>>().join("[[observation]]");
    let spec = spec_from(&format!("fps = 10\ntask = {{ text = \"t\" }}\n[episodes]\nby = \"file\"\ntopic = \"/object\"\n[[observation]]{body}"));
    let (built, ds) = run(&spec, &rec, dir.path(), "file");
    assert_eq!((built.episodes.len(), built.episodes[0].frames), (1, 8));
    assert_eq!(column(&ds, 0, "observation.x"), f32s(positions.clone()));
    assert_eq!(built.episodes[0].task, "t");
    // Samples 100 ms apart: a 50 ms gap makes every sample an episode of its own.
    let spec = spec_from(&format!("fps = 10\n[episodes]\nby = \"gap\"\ntopic = \"/object\"\ngap = 0.05\n[[observation]]{body}"));
    let (built, ds) = run(&spec, &rec, dir.path(), "gap");
    assert_eq!(built.episodes.len(), 8);
    assert_eq!(ds.tasks, vec!["rewards".to_owned()], "the file's name is the default task");
    assert_eq!(column(&ds, 5, "observation.x"), f32s([positions[5]]));
}

#[test]
fn a_reward_expression_and_a_header_stamp_clock() {
    let dir = tempfile::tempdir().unwrap();
    let positions: Vec<f64> = (0..6).map(|k| 0.002 * (k * k) as f64).collect();
    let forces: Vec<[f64; 3]> = (0..6).map(|k| [0.1 * k as f64, 0.3, 0.2]).collect();
    let rec = reward_recording(dir.path(), &positions, &forces, true);
    let spec = spec_from(&format!("{REWARD_SPEC}\n[reward]\npreset = \"expression\"\nexpr = \"-0.1 + 5 * 1000 * (observation.x - prev(observation.x)) - 2 * max(observation.force)^2\"\n"));
    let (_, ds) = run(&spec, &rec, dir.path(), "expr");
    let r = column(&ds, 0, "next.reward");
    assert_eq!(r.len(), 6);
    for (t, g) in r.iter().enumerate() {
        let s = (t + 1).min(5);
        let f_max = forces[s].iter().copied().fold(f64::MIN, f64::max);
        let w = -0.1 + 5000.0 * (positions[s] - positions[t]) - 2.0 * f_max * f_max;
        assert!((g - w).abs() < 1e-4 * w.abs().max(1.0), "frame {t}: {g} vs {w}");
    }

    // The header stamps as the clock: the wrench is held on its stamps; topics without a header
    // (markers, XELA, actions) are read on log_time, and the build says so.
    let truth = load_json(&fixtures().join("mcap/ros2_lz4.mcap.truth.json"));
    let mut spec = push_spec();
    spec.clock = "header.stamp".into();
    spec.observation[1].max_age = None;
    let (built, ds) = run(&spec, &fixtures().join("mcap/ros2_lz4.mcap"), dir.path(), "stamped");
    assert!(
        built.notes.iter().any(|n| n.contains("/episode") && n.contains("read on log_time")),
        "{:?}",
        built.notes
    );
    let stamp = |m: &Value| {
        m["header"]["stamp"]["sec"].as_i64().unwrap() * 1_000_000_000
            + m["header"]["stamp"]["nanosec"].as_i64().unwrap()
    };
    let wrench: Vec<(i64, &Value)> =
        messages(&truth, "/ft_sensor/wrench").into_iter().map(|(_, m)| (stamp(m), m)).collect();
    let start = built.episodes[0].start_ns;
    let wr = column(&ds, 0, "observation.wrench");
    assert_eq!(wr.len(), 3 * built.episodes[0].frames);
    for k in 0..built.episodes[0].frames {
        let tick = start + k as i64 * 100_000_000;
        let m = hold(&wrench, tick).1;
        let want = f32s(["x", "y", "z"].map(|c| m["wrench"]["force"][c].as_f64().unwrap()));
        assert_eq!(&wr[k * 3..(k + 1) * 3], &want[..], "frame {k}");
    }
}
