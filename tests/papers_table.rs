//! docs/papers.md keeps its promise: every row that says "as the paper" names a test, and every
//! test it names exists (`file::function`, the file's stem and a `fn` in it), so the table cannot
//! drift from the code without this failing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use taxel_test_support::root;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy();
        if path.is_dir() && !name.starts_with('.') && name != "target" && name != "fixtures" {
            rust_files(&path, out);
        } else if name.ends_with(".rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_row_as_the_paper_names_tests_that_exist() {
    let root = root();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    let mut sources: HashMap<String, String> = HashMap::new();
    for f in files {
        // A module's mod.rs goes by its folder's name.
        let stem = match f.file_stem().unwrap().to_string_lossy().into_owned() {
            m if m == "mod" => {
                f.parent().unwrap().file_name().unwrap().to_string_lossy().into_owned()
            }
            stem => stem,
        };
        sources.entry(stem).or_default().push_str(&std::fs::read_to_string(&f).unwrap());
    }
    let table = std::fs::read_to_string(root.join("docs/papers.md")).unwrap();
    let (mut rows, mut named) = (0, 0);
    for line in table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| Paper") && !l.starts_with("|---"))
    {
        // The cells, with escaped pipes inside a cell kept.
        let cells: Vec<&str> = line.trim_matches('|').split(" | ").map(str::trim).collect();
        assert_eq!(cells.len(), 5, "a row of five cells: {line}");
        let (claim, tests) = (cells[3], cells[4]);
        let names: Vec<&str> = tests.split('`').skip(1).step_by(2).collect();
        if claim.starts_with("as the paper")
            || claim.starts_with("formula as the paper")
            || claim.starts_with("per-unit as the paper")
        {
            rows += 1;
            assert!(!names.is_empty(), "a row that says {claim:?} names no test: {line}");
        }
        for name in names {
            let (file, function) =
                name.split_once("::").unwrap_or_else(|| panic!("{name}: file::function"));
            let source = sources.get(file).unwrap_or_else(|| panic!("{name}: no file {file}.rs"));
            assert!(
                source.contains(&format!("fn {function}(")),
                "{name}: no fn {function} in {file}.rs"
            );
            named += 1;
        }
    }
    assert!(rows >= 25 && named >= 30, "{rows} rows as the paper, {named} tests named");
}

/// The bundled examples use the papers' numbers: seed 000's 60 s episodes, Table I with the
/// curriculum to 50 mm and the adjustment charged as it ran; seed 004's thesis constants in mm;
/// Table 2.2's binary contact.
#[test]
fn bundled_examples_use_the_papers_defaults() {
    use taxel_features::modality::{Modality, Slots};
    use taxel_features::pipeline::{PipelineSpec, Step};
    use taxel_features::reward::{read_spec, HeightReference, RewardSpec};
    let examples = root().join("examples");
    let retrieval =
        taxel_align::spec::BuildSpec::read(&examples.join("retrieval_build.toml")).unwrap();
    assert_eq!(retrieval.done.time_limit, Some(60.0));
    let Some(RewardSpec::Retrieval {
        r_t,
        k_o,
        f_low,
        f_high,
        r_f_high,
        k_g,
        d_g,
        goal_curriculum_max,
        r_p,
        charged_steps,
        primitive_failed,
        ..
    }) = retrieval.reward
    else {
        panic!("the retrieval preset")
    };
    assert_eq!(
        (r_t, k_o, f_low, f_high, r_f_high, k_g, d_g, goal_curriculum_max, r_p),
        (-0.1, 5.0, 0.2, 1.5, -10.0, 2.0, 20.0, 50.0, -10.0)
    );
    assert!(charged_steps.is_some() && primitive_failed.is_some());
    let push = taxel_align::spec::BuildSpec::read(&examples.join("push_build.toml")).unwrap();
    assert_eq!(push.done.time_limit, Some(60.0));
    let RewardSpec::InHandBall {
        c_r, c_l, z_d, mm_per_unit, height_reference, rest_height_mm, ..
    } = read_spec(&examples.join("hand_ball_reward.toml")).unwrap()
    else {
        panic!("the in-hand-ball preset")
    };
    assert_eq!(
        (c_r, c_l, z_d, mm_per_unit, height_reference, rest_height_mm),
        (0.51, 0.49, 60.0, 1000.0, HeightReference::Ground, 35.0)
    );
    let text = std::fs::read_to_string(examples.join("tactile_encodings.toml")).unwrap();
    let pipeline = PipelineSpec::from_toml(&text, Path::new("tactile_encodings.toml")).unwrap();
    assert!(pipeline.steps.iter().any(|s| matches!(
        s,
        Step::Modality {
            modality: Modality::BinaryContact { threshold: 0.0, layout: Slots::Paper },
            ..
        }
    )));
}
