//! End-to-end: seed 003's affordance commands through the CLI. `taxel auroc` against hand-computed
//! values and scikit-learn; `import` on the bundled example folder and on broken copies of it;
//! `synth`'s determinism; the folds `cv` writes under both protocols; a cross-validation that
//! learns a planted visual signal; the references that show touch telling the hidden mass; and a
//! small DQN-guided search.

use std::path::Path;
use std::process::{Command, Output};

use taxel_affordance::exploration::{self, ActionType, Exploration, ObjectEpisode, TACTILE};
use taxel_test_support::{python, root};

fn taxel(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_taxel")).args(args).output().expect("taxel runs")
}

fn json_of(out: &Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `taxel --json affordance cv` on `data` into `run` under `protocol`.
fn cv(data: &Path, run: &Path, args: &[&str], protocol: &str) -> serde_json::Value {
    let mut all = vec!["--json", "affordance", "cv", "--dataset", s(data), "--out", s(run)];
    all.extend(args);
    all.extend(["--protocol", protocol]);
    json_of(&taxel(&all))
}

fn auroc_of(dir: &Path, name: &str, csv: &str) -> Output {
    let f = dir.join(name);
    std::fs::write(&f, csv).unwrap();
    taxel(&["--json", "auroc", "--input", s(&f), "--score", "score", "--label", "label"])
}

#[test]
fn auroc_by_hand_with_ties_and_refusals() {
    let dir = tempfile::tempdir().unwrap();
    // scikit-learn's documented example: 3 of the 4 positive-negative pairs are ordered.
    let a = json_of(&auroc_of(dir.path(), "a.csv", "score,label\n0.1,0\n0.4,0\n0.35,1\n0.8,1\n"));
    assert_eq!(a["auroc"], 0.75);
    assert_eq!((a["positives"].as_u64(), a["negatives"].as_u64()), (Some(2), Some(2)));
    // Ties count ½ per pair: positives {0.5, 0.9} against negatives {0.5, 0.5, 0.2}:
    // 0.9 beats 3, 0.5 ties 2 and beats 1 → (3 + 1 + ½ · 2) / 6.
    let t = json_of(&auroc_of(
        dir.path(),
        "t.csv",
        "score,label\n0.5,true\n0.5,false\n0.9,true\n0.5,false\n0.2,false\n",
    ));
    assert!((t["auroc"].as_f64().unwrap() - 5.0 / 6.0).abs() < 1e-15, "{t}");
    // Every score tied: exactly one half.
    let h = json_of(&auroc_of(dir.path(), "h.csv", "score,label\n1,1\n1,0\n1,0\n"));
    assert_eq!(h["auroc"], 0.5);
    // ROC points: one per distinct score, from (0, 0) at +∞ (null in JSON).
    assert_eq!(a["roc"]["thresholds"][0], serde_json::Value::Null);
    assert_eq!(a["roc"]["fpr"][0], 0.0);
    let last = a["roc"]["tpr"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(last, 1.0);
    for (name, csv, says) in [
        ("one.csv", "score,label\n0.1,1\n0.7,1\n", "needs positives and negatives"),
        ("nan.csv", "score,label\n0.1,1\nNaN,0\n", "NaN"),
        ("label.csv", "score,label\n0.1,1\n0.2,2\n", "label"),
    ] {
        let out = auroc_of(dir.path(), name, csv);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(says), "{name}: {err}");
    }
}

#[test]
fn auroc_agrees_with_scikit_learn() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    // 20 000 scores on a grid of 50 values (many ties), positives shifted up.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut csv = String::from("score,label\n");
    for _ in 0..20_000 {
        let label = next() < 0.3;
        let score = ((next() + if label { 0.25 } else { 0.0 }) * 40.0).floor() / 40.0;
        csv += &format!("{score},{}\n", label as u8);
    }
    let file = dir.path().join("scores.csv");
    std::fs::write(&file, &csv).unwrap();
    let ours = json_of(&taxel(&[
        "--json",
        "auroc",
        "--input",
        s(&file),
        "--score",
        "score",
        "--label",
        "label",
    ]));
    let out = Command::new(python)
        .arg(root().join("tests/python/auroc_reference.py"))
        .arg(&file)
        .args(["score", "label"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let reference: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (a, b) = (ours["auroc"].as_f64().unwrap(), reference["auroc"].as_f64().unwrap());
    assert!((a - b).abs() < 1e-12, "taxel {a} scikit-learn {b}");
    for key in ["fpr", "tpr", "thresholds"] {
        let (x, y) = (ours["roc"][key].as_array().unwrap(), reference[key].as_array().unwrap());
        assert_eq!(x.len(), y.len(), "{key}: ROC points (scikit-learn drops the collinear ones)");
        for (p, q) in x.iter().zip(y) {
            assert!(
                p == q || (p.as_f64().unwrap() - q.as_f64().unwrap()).abs() < 1e-12,
                "{key}: {p} vs {q}"
            );
        }
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.path().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn import_reads_the_bundled_trials_and_names_the_broken_field() {
    let dir = tempfile::tempdir().unwrap();
    let example = root().join("examples/explorations");
    let out = dir.path().join("imported");
    let r = json_of(&taxel(&["--json", "affordance", "import", s(&example), "--out", s(&out)]));
    assert_eq!(
        (r["trials"].as_u64(), r["episodes"].as_u64(), r["with_regions"].as_bool()),
        (Some(24), Some(6), Some(true))
    );
    let episodes = exploration::load(&taxel_datasets::Dataset::open(&out).unwrap()).unwrap();
    assert_eq!(episodes.len(), 6);
    // One trial of each record format, read back field by field against its own file.
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(example.join("object1-config2-01/record.json")).unwrap(),
    )
    .unwrap();
    let ep = episodes.iter().find(|e| e.object_id == 1 && e.config == 2).unwrap();
    let x = &ep.explorations[1];
    assert_eq!(x.action.name(), json["action"]);
    assert_eq!(x.success, json["success"]);
    assert_eq!(
        x.point.map(f64::from).to_vec(),
        json["point"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>()
    );
    assert_eq!(x.tactile.len(), TACTILE);
    assert!((x.tactile[5] as f64 - json["tactile"][5].as_f64().unwrap()).abs() < 1e-6);
    assert_eq!(x.why, json["why"]);
    let csv = std::fs::read_to_string(example.join("object0-config1-02/record.csv")).unwrap();
    let values: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let x = &episodes.iter().find(|e| e.object_id == 0 && e.config == 1).unwrap().explorations[2];
    assert_eq!(x.action.name(), values[5]);
    assert_eq!(x.success.to_string(), values[6]);
    assert!(
        (x.ft[2] as f64 - values[8].split(' ').nth(2).unwrap().parse::<f64>().unwrap()).abs()
            < 1e-6
    );
    assert!(ep.regions.as_ref().unwrap().object.iter().any(|&on| on));

    // Broken copies: the error names the trial folder and the field.
    let trial = "object0-config0-01";
    type Breakage<'a> = (&'a str, &'a dyn Fn(&mut serde_json::Value), &'a str);
    let broken: [Breakage; 4] = [
        ("action", &|r| r["action"] = "poke".into(), "poke"),
        ("ft", &|r| r.as_object_mut().unwrap().remove("ft").map(|_| ()).unwrap(), "missing"),
        ("tactile", &|r| r["tactile"] = serde_json::json!([1.0, 2.0]), "2 values, expected 192"),
        ("point", &|r| r["point"] = "centre".into(), "a list of numbers"),
    ];
    for (k, (field, damage, says)) in broken.iter().enumerate() {
        let copy = dir.path().join(format!("broken{k}"));
        copy_dir(&example, &copy);
        let record = copy.join(trial).join("record.json");
        let mut r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&record).unwrap()).unwrap();
        damage(&mut r);
        std::fs::write(&record, r.to_string()).unwrap();
        let target = dir.path().join(format!("out{k}"));
        let o = taxel(&["affordance", "import", s(&copy), "--out", s(&target)]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(trial) && err.contains(field) && err.contains(says),
            "{field}: {err}"
        );
        assert!(!target.exists(), "a failed import leaves no dataset");
    }
    let copy = dir.path().join("noimage");
    copy_dir(&example, &copy);
    std::fs::remove_file(copy.join(trial).join("image.png")).unwrap();
    let o = taxel(&["affordance", "import", s(&copy), "--out", s(&dir.path().join("x"))]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(trial) && err.contains("image.png"), "{err}");
}

#[test]
fn synth_is_deterministic_and_says_its_seed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, seed: &str| {
        let out = dir.path().join(name);
        let r = json_of(&taxel(&[
            "--json",
            "affordance",
            "synth",
            "--out",
            s(&out),
            "--objects",
            "5",
            "--explorations",
            "6",
            "--seed",
            seed,
        ]));
        (out, r)
    };
    let ((a, ra), (b, _), (c, _)) = (run("a", "4"), run("b", "4"), run("c", "5"));
    assert_eq!(ra["written"]["episodes"], 15);
    let tried: u64 =
        ra["base_rates"].as_array().unwrap().iter().map(|r| r[1].as_u64().unwrap()).sum();
    assert_eq!(tried, 90);
    let load = |p: &Path| exploration::load(&taxel_datasets::Dataset::open(p).unwrap()).unwrap();
    let (ea, eb, ec) = (load(&a), load(&b), load(&c));
    assert_eq!(ea, eb);
    assert_ne!(ea, ec);
    let ds = taxel_datasets::Dataset::open(&a).unwrap();
    let tasks = &ds.tasks;
    assert_eq!(tasks.len(), 15);
    assert!(
        tasks
            .iter()
            .all(|t| t.contains("seed 4") && t.contains("object") && t.contains("configuration")),
        "{tasks:?}"
    );
    assert!(ea.iter().flat_map(|e| &e.explorations).all(|x| !x.why.is_empty()));
}

#[test]
fn folds_hold_out_shapes_or_configurations() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("synth");
    json_of(&taxel(&[
        "--json",
        "affordance",
        "synth",
        "--out",
        s(&data),
        "--objects",
        "10",
        "--explorations",
        "3",
    ]));
    let episodes = exploration::load(&taxel_datasets::Dataset::open(&data).unwrap()).unwrap();
    // Settings that build no network or train nothing are refused before anything is written.
    for (flag, message) in
        [("--epochs", "epochs = 0: expected at least 1"), ("--width", "width = 0")]
    {
        let run = dir.path().join("refused");
        let out = taxel(&["affordance", "cv", "--dataset", s(&data), "--out", s(&run), flag, "0"]);
        assert_eq!(out.status.code(), Some(1), "{flag} 0");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{stderr}");
        assert!(!run.exists(), "{flag} 0 wrote {}", run.display());
    }
    for protocol in ["seen", "unseen"] {
        let run = dir.path().join(protocol);
        let r = cv(
            &data,
            &run,
            &["--models", "dap", "--epochs", "1", "--width", "4", "--explorations", "1"],
            protocol,
        );
        let mut counts = Vec::new();
        let folds: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("folds.json")).unwrap())
                .unwrap();
        let assignment: Vec<usize> = folds["assignment"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(
            assignment,
            r["assignment"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as usize)
                .collect::<Vec<_>>()
        );
        assert_eq!(assignment.len(), episodes.len());
        for fold in 0..5 {
            let test: Vec<&ObjectEpisode> = episodes
                .iter()
                .zip(&assignment)
                .filter(|(_, f)| **f == fold)
                .map(|(e, _)| e)
                .collect();
            let train: Vec<&ObjectEpisode> = episodes
                .iter()
                .zip(&assignment)
                .filter(|(_, f)| **f != fold)
                .map(|(e, _)| e)
                .collect();
            assert!(!test.is_empty(), "{protocol}: fold {fold} is empty");
            // Each cell counts the fold's held-out queries (frames with one exploration before
            // them) of its affordance that succeeded and failed.
            for a in ActionType::ALL {
                let outcomes: Vec<bool> = test
                    .iter()
                    .flat_map(|e| e.explorations.iter().skip(1))
                    .filter(|x| x.action == a)
                    .map(|x| x.success)
                    .collect();
                let positives = outcomes.iter().filter(|&&s| s).count();
                let negatives = outcomes.len() - positives;
                let cell = r["cells"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["affordance"] == a.name() && c["explorations"] == 1)
                    .unwrap();
                assert_eq!(
                    cell["positives"][fold],
                    positives,
                    "{protocol} {} fold {fold}",
                    a.name()
                );
                assert_eq!(
                    cell["negatives"][fold],
                    negatives,
                    "{protocol} {} fold {fold}",
                    a.name()
                );
                counts.push((a.name(), fold, positives, negatives));
            }
            let shapes = |es: &[&ObjectEpisode]| {
                es.iter().map(|e| e.shape.clone()).collect::<std::collections::BTreeSet<_>>()
            };
            match protocol {
                "unseen" => assert!(
                    shapes(&test).is_disjoint(&shapes(&train)),
                    "fold {fold}: a shape in both"
                ),
                // Stratified by shape: each fold holds out some configurations of every shape
                // (six episodes a shape over five folds) and trains on the rest of it.
                _ => {
                    assert_eq!(shapes(&train).len(), 5, "seen: fold {fold} trains on every shape");
                    assert_eq!(shapes(&test).len(), 5, "seen: fold {fold} holds out every shape");
                }
            }
        }
        // Every (object, configuration) is held out exactly once: the folds' test sets partition
        // the episodes, and an episode is one configuration of one object.
        let mut held: Vec<(i64, i64)> = (0..5)
            .flat_map(|fold| {
                episodes
                    .iter()
                    .zip(&assignment)
                    .filter(move |(_, f)| **f == fold)
                    .map(|(e, _)| (e.object_id, e.config))
            })
            .collect();
        // Ten objects leave folds too thin to measure; the report names each of them (of the
        // affordances that some fold holds).
        let held_somewhere = |name: &str| counts.iter().any(|c| c.0 == name && c.2 + c.3 > 0);
        let mut thin: Vec<_> = counts
            .iter()
            .copied()
            .filter(|&(name, _, p, n)| held_somewhere(name) && p.min(n) < 5)
            .collect();
        thin.sort();
        assert!(!thin.is_empty());
        let mut reported: Vec<(&str, usize, usize, usize)> = r["thin_folds"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let n = |k: &str| f[k].as_u64().unwrap() as usize;
                (f["affordance"].as_str().unwrap(), n("fold"), n("positives"), n("negatives"))
            })
            .collect();
        reported.sort();
        assert_eq!(reported, thin);
        let markdown = r["markdown"].as_str().unwrap();
        let (name, fold, _, _) = thin[0];
        assert!(
            markdown.contains(&format!("{name} with 1 exploration, fold {fold}:")),
            "{markdown}"
        );
        held.sort();
        let before = held.len();
        held.dedup();
        assert_eq!((before, held.len()), (episodes.len(), episodes.len()));
    }
}

/// 60 episodes of grasps on a grey table with a bright 20 × 20 patch somewhere: a grasp succeeds
/// exactly when its point lies on the patch (half the grasps aim at it).
fn planted_dataset(out: &Path) {
    let mut state = 7u64;
    let mut next = |n: usize| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) % n as u64) as usize
    };
    const PATCH: usize = 20;
    let episodes: Vec<ObjectEpisode> = (0..60)
        .map(|e| {
            let (x0, y0) = (next(88 - PATCH), next(88 - PATCH));
            let on =
                |u: usize, v: usize| (x0..x0 + PATCH).contains(&u) && (y0..y0 + PATCH).contains(&v);
            let image: Vec<u8> = (0..88 * 88)
                .flat_map(|i| [if on(i % 88, i / 88) { 230u8 } else { 90 }; 3])
                .collect();
            let explorations = (0..8)
                .map(|_| {
                    let (u, v) = if next(2) == 0 {
                        (x0 + next(PATCH), y0 + next(PATCH))
                    } else {
                        (next(88), next(88))
                    };
                    let success = on(u, v);
                    Exploration {
                        image: image.clone(),
                        point: [u as f32, v as f32],
                        action: ActionType::Grasp,
                        tactile: vec![0.0; TACTILE],
                        ft: [0.0; 6],
                        success,
                        why: String::new(),
                    }
                })
                .collect();
            ObjectEpisode {
                object_id: e,
                shape: "patch".into(),
                config: 0,
                explorations,
                regions: None,
            }
        })
        .collect();
    exploration::write(out, &episodes, "planted signal", vec![]).unwrap();
}

#[test]
fn cross_validation_learns_a_planted_signal() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("planted");
    planted_dataset(&data);
    let run = dir.path().join("run");
    let r = json_of(&taxel(&[
        "--json",
        "affordance",
        "cv",
        "--dataset",
        s(&data),
        "--out",
        s(&run),
        "--models",
        "dap",
        "--folds",
        "2",
        "--epochs",
        "50",
        "--width",
        "8",
        "--explorations",
        "1",
        "--device",
        "cpu",
    ]));
    let grasp = r["cells"].as_array().unwrap().iter().find(|c| c["affordance"] == "grasp").unwrap();
    let folds: Vec<f64> =
        grasp["per_fold"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    println!("planted signal, AUROC per fold: {folds:?}");
    assert!(folds.iter().all(|&a| a > 0.62) && grasp["mean"].as_f64().unwrap() > 0.7, "{grasp}");
    for f in [
        "folds.json",
        "report.md",
        "report.json",
        "dap/fold-0/metrics.csv",
        "dap/fold-0/model.safetensors",
        "dap/fold-0/model.json",
        "dap/fold-1/plots/loss.png",
        "roc/grasp-n1.png",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    assert!(r["markdown"].as_str().unwrap().contains("| dap | grasp |"));
}

/// The test bed hides the mass from the picture: on three generator seeds, the reference that
/// reads the earlier explorations' F/T and touch scores at least 0.05 AUROC above the one that
/// sees the picture only, at 5 explorations, on grasps and on the pushes (their mean), and above
/// it on every seed.
#[test]
fn touch_tells_what_the_picture_hides() {
    let dir = tempfile::tempdir().unwrap();
    let mut gaps = Vec::new();
    for seed in ["21", "22", "23"] {
        let data = dir.path().join(format!("synth-{seed}"));
        json_of(&taxel(&["--json", "affordance", "synth", "--out", s(&data), "--seed", seed]));
        let run = dir.path().join(format!("cv-{seed}"));
        let r =
            cv(&data, &run, &["--models", "knn-vision,knn-touch", "--explorations", "5"], "seen");
        let mean = |model: &str, affordances: &[&str]| {
            let cells = r["cells"].as_array().unwrap();
            let values: Vec<f64> = affordances
                .iter()
                .map(|a| {
                    let c = cells.iter().find(|c| c["model"] == model && c["affordance"] == *a);
                    c.unwrap()["mean"].as_f64().unwrap()
                })
                .collect();
            values.iter().sum::<f64>() / values.len() as f64
        };
        let pushes = ["push_translate", "push_cw", "push_ccw"];
        let gap = [
            mean("knn-touch", &["grasp"]) - mean("knn-vision", &["grasp"]),
            mean("knn-touch", &pushes) - mean("knn-vision", &pushes),
        ];
        println!(
            "seed {seed}: knn-touch − knn-vision, grasp {:+.3}, pushes {:+.3}",
            gap[0], gap[1]
        );
        assert!(gap.iter().all(|&g| g > 0.0), "seed {seed}: {gap:?}");
        gaps.push(gap);
    }
    for (k, what) in ["grasp", "pushes"].iter().enumerate() {
        let mean = gaps.iter().map(|g| g[k]).sum::<f64>() / gaps.len() as f64;
        assert!(mean >= 0.05, "{what}: touch adds {mean:.3} on average");
    }
}

#[test]
fn dqn_guided_search_beside_the_map_only_planners() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("synth");
    json_of(&taxel(&[
        "--json",
        "affordance",
        "synth",
        "--out",
        s(&data),
        "--objects",
        "15",
        "--explorations",
        "4",
    ]));
    let run = dir.path().join("search");
    let r = json_of(&taxel(&[
        "--json",
        "affordance",
        "search",
        "--dataset",
        s(&data),
        "--out",
        s(&run),
        "--affordance",
        "push_translate",
        "--budget",
        "6",
        "--logged-steps",
        "3000",
        "--steps",
        "400",
        "--epochs",
        "2",
        "--width",
        "4",
        "--device",
        "cpu",
    ]));
    let curves = r["curves"].as_array().unwrap();
    assert_eq!(curves.len(), 3, "DQN, map argmax, random point");
    for c in curves {
        let within: Vec<f64> =
            c["within"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(within.len(), 6);
        assert!(
            within.windows(2).all(|w| w[0] <= w[1])
                && within.iter().all(|v| (0.0..=1.0).contains(v)),
            "{c}"
        );
    }
    assert!(r["test_objects"].as_u64().unwrap() > 0 && r["training_objects"].as_u64().unwrap() > 0);
    for f in [
        "report.md",
        "report.json",
        "affordance/model.safetensors",
        "logged/meta/info.json",
        "dqn/policy.safetensors",
        "dqn/policy.json",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    // Eq. 3's form: one value plus the direction and step-size heads, one target.
    let config = std::fs::read_to_string(run.join("dqn/config.toml")).unwrap();
    assert!(config.contains("heads = \"sum\""), "{config}");
    let policy: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("dqn/policy.json")).unwrap())
            .unwrap();
    assert_eq!(policy["network"]["output"]["heads"].as_array().unwrap().len(), 2);
    // Not a test-bed dataset: refused with the reason.
    let planted = dir.path().join("planted");
    planted_dataset(&planted);
    let o = taxel(&[
        "affordance",
        "search",
        "--dataset",
        s(&planted),
        "--out",
        s(&dir.path().join("x")),
    ]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("synth"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
