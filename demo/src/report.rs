//! `REPORT.md`: every number the demo measured, Table II's layout, and its pictures.

use std::fmt::Write as _;
use std::path::Path;

use taxel_plot::Bars;
use taxel_sim::objects::CATALOGUE;

use crate::error::Error;
use crate::results::{DemoReport, Evaluation};

/// Success rate per object as grouped bars, one colour per policy (in the report's order), the
/// unseen objects over a grey band.
fn success_bars(evaluations: &[&Evaluation]) -> Bars {
    let trials = evaluations.first().and_then(|e| e.per_object.first()).map_or(0, |t| t.trials);
    let groups = CATALOGUE.iter().map(|o| o.id.to_string()).collect();
    let mut bars = Bars::new(
        format!(
            "Success rate per object and policy (seed 000 retrieval, {trials} trial{} each)",
            if trials == 1 { "" } else { "s" }
        ),
        "object (Obj-1 to Obj-20)",
        "success rate (%)",
        groups,
    )
    .y_range(0.0, 100.0)
    .band("unseen objects (9 to 20)", CATALOGUE.iter().map(|o| o.id >= 9).collect());
    for e in evaluations {
        let rates = CATALOGUE
            .iter()
            .map(|o| {
                let t = e.per_object.iter().find(|t| t.object == o.id)?;
                Some(100.0 * t.successes as f64 / t.trials.max(1) as f64)
            })
            .collect();
        bars = bars.series(e.policy.clone(), rates);
    }
    bars
}

fn percent(v: f64) -> String {
    format!("{:.0} %", 100.0 * v)
}

/// A share to a tenth of a percent (the heuristic's rare adjustments).
fn share(v: f64) -> String {
    format!("{:.1} %", 100.0 * v)
}

pub fn write(r: &DemoReport) -> Result<(), Error> {
    let out = &r.options.out;
    let rel = |p: &Path| p.strip_prefix(out).unwrap_or(p).display().to_string();
    let mut md = String::new();
    let _ = writeln!(md, "# taxel demo: seed 000's tactile retrieval in MuJoCo, end to end\n");
    let _ = writeln!(
        md,
        "Made by `taxel demo` in {:.0} s (seed {}). Every number below comes from this run; the settings are in `demo.json`.\n",
        r.seconds, r.options.seed
    );
    let _ = writeln!(md, "## 1. Experience, recorded as a robot would\n");
    let _ = writeln!(
        md,
        "The behaviour is the heuristic planner of IV-B with a uniformly random decision {} of the time and Gaussian noise (σ = {}) on its other decisions (the seed trains SAC online on the robot; online SAC in the simulator runs at about 17 environment steps/s on two cores, too slow for this demo). Each set is one MCAP file of ROS 2 messages, ingested and built with `examples/retrieval_build.toml`.\n",
        percent(r.options.epsilon),
        r.options.noise
    );
    let _ = writeln!(md, "| set | objects | episodes | messages | goal d_g reached | dataset frames |\n|---|---|---|---|---|---|");
    for s in &r.sets {
        let _ = writeln!(
            md,
            "| {} | Obj-{} | {} | {} | {} | {} |",
            s.name,
            s.objects,
            s.episodes,
            s.messages,
            percent(s.behaviour_goal_rate),
            s.frames
        );
    }
    let _ = writeln!(md, "\nMerged (focused training): `{}`.\n", rel(&r.merged));
    let _ =
        writeln!(md, "## 2. Offline training on the merged buffer (no simulator interaction)\n");
    let _ = writeln!(md, "On the held-out episodes' first states: the critic's own value Q(s₀, π(s₀)), Fitted Q Evaluation of the policy, and the data's discounted return (what the behaviour got).\n");
    let _ = writeln!(md, "| policy | gradient steps | seconds | Q(s₀, π(s₀)) | FQE | data's return | learning curves |\n|---|---|---|---|---|---|---|");
    let value = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.1}"));
    for p in &r.policies {
        let _ = writeln!(
            md,
            "| {} | {} | {:.0} | {} | {} | {:.1} | `{}/plots/` |",
            p.name,
            p.steps,
            p.seconds,
            value(p.initial_value),
            value(p.fqe),
            p.data_return,
            rel(&p.run)
        );
    }
    let _ = writeln!(
        md,
        "\n## 3. Retrieval success (Table II): 100 mm within 60 s, {} trial(s) per object\n",
        r.options.trials
    );
    let mut header = String::from("| policy |");
    let mut rule = String::from("|---|");
    for o in CATALOGUE {
        let _ = write!(header, " {} |", o.id);
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{header} train (1–8) | test (9–20) | overall |\n{rule}---|---|---|");
    let mut all: Vec<&Evaluation> = r.evaluations.iter().collect();
    all.extend(r.ablation_no_primitive.iter());
    for e in &all {
        let mut row = format!("| {} |", e.policy);
        for t in &e.per_object {
            let _ = write!(row, " {}/{} |", t.successes, t.trials);
        }
        let _ = writeln!(
            md,
            "{row} {} | {} | {} |",
            percent(e.rate(1..=8)),
            percent(e.rate(9..=20)),
            percent(e.rate(1..=20))
        );
    }
    let _ = writeln!(md, "\nWhat each policy did over its trials:\n\n| policy | decisions | backward adjustments | mean a_x of the moves |\n|---|---|---|---|");
    for e in &all {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:+.2} |",
            e.policy,
            e.decisions,
            share(e.adjustment_share),
            e.mean_a_x
        );
    }
    if let (Some(heuristic), Some(best)) = (
        r.evaluations.first(),
        r.evaluations.iter().skip(1).max_by(|a, b| a.rate(9..=20).total_cmp(&b.rate(9..=20))),
    ) {
        let verdict =
            if best.rate(9..=20) > heuristic.rate(9..=20) { "beats" } else { "does not beat" };
        let _ = writeln!(
            md,
            "\nOn the unseen objects the best offline policy, {}, retrieved {} of the trials and {verdict} the heuristic planner ({}); over all twenty objects {} against {}.\n",
            best.policy,
            percent(best.rate(9..=20)),
            percent(heuristic.rate(9..=20)),
            percent(best.rate(1..=20)),
            percent(heuristic.rate(1..=20))
        );
    }
    for p in &r.policies {
        let Some(q) = p.initial_value else { continue };
        let Some(e) = all.iter().find(|e| e.policy == p.name) else { continue };
        let (gap, scale) = (q - p.data_return, p.data_return.abs().max(1.0));
        let reading = if gap > 0.25 * scale {
            "overrates the start: it values actions the data never took, the extrapolation error of off-policy learning from a fixed buffer"
        } else if gap < -0.25 * scale {
            "is conservative: it values its policy below what the data got"
        } else {
            "is close to the data's return"
        };
        let _ = writeln!(
            md,
            "{}'s critic values the held-out first states at {q:.1} against the data's discounted return of {:.1}, so it {reading}; its policy ran the backward adjustment at {} of its decisions and moved with a mean a_x of {:+.2} (the heuristic: {} and {:+.2}).",
            p.name,
            p.data_return,
            share(e.adjustment_share),
            e.mean_a_x,
            share(r.evaluations[0].adjustment_share),
            r.evaluations[0].mean_a_x
        );
    }
    let bars = success_bars(&r.evaluations.iter().collect::<Vec<_>>());
    taxel_plot::png(&bars, &out.join("plots/success.png"))?;
    let _ = writeln!(md, "\n![success per object](plots/success.png)\n");
    let _ = writeln!(md, "The objects (`taxel sim objects`):\n");
    for o in CATALOGUE {
        let _ = writeln!(
            md,
            "- Obj-{} {} ({}, {:.2} kg, μ {:.2})",
            o.id,
            o.name,
            o.kind(),
            o.mass_kg,
            o.friction
        );
    }
    if r.ablation_no_primitive.is_some() || !r.ablation_curriculum.is_empty() {
        let _ = writeln!(md, "\n## 4. Ablations\n");
        if r.ablation_no_primitive.is_some() {
            let _ = writeln!(md, "IV-C: the row `SAC (no primitive)` above was recorded, trained and evaluated with the backward adjustment off.\n");
        }
        if !r.ablation_curriculum.is_empty() {
            let _ = writeln!(md, "IV-D: online SAC on the cylinders; environment steps until the first episode that reached its terminal goal.\n\n| goal | environment steps | first goal at |\n|---|---|---|");
            for a in &r.ablation_curriculum {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} |",
                    a.goal,
                    a.env_steps,
                    a.first_goal_at.map_or("not reached".into(), |s| s.to_string())
                );
            }
        }
    }
    if let Some(table) = &r.affordance_markdown {
        let _ = writeln!(md, "\n## 5. Seed 003: affordances under {}-fold cross-validation (synthetic test bed of {} objects)\n", r.options.affordance_folds, r.options.affordance_objects);
        let _ = writeln!(md, "{table}\n\nROC curves: `affordance/cv/roc/`; sample affordance maps: `affordance/cv/maps/`.");
    }
    taxel_storage::write_file(
        &out.join("demo.json"),
        serde_json::to_string_pretty(r).expect("serialisable").as_bytes(),
    )?;
    taxel_storage::write_file(&r.report, md.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::results::Trials;

    #[test]
    fn the_success_bars_name_objects_policies_and_the_unseen_band() {
        let evaluation = |policy: &str| Evaluation {
            policy: policy.into(),
            per_object: CATALOGUE
                .iter()
                .map(|o| Trials {
                    object: o.id,
                    successes: o.id as usize % 5,
                    trials: 5,
                    mean_advance_mm: 0.0,
                })
                .collect(),
            decisions: 0,
            adjustment_share: 0.0,
            mean_a_x: 0.0,
        };
        let (heuristic, sac) = (evaluation("heuristic"), evaluation("SAC (merged)"));
        let expected = [
            "Success rate per object and policy (seed 000 retrieval, 5 trials each)",
            "object (Obj-1 to Obj-20)",
            "success rate (%)",
            "unseen objects (9 to 20)",
            "heuristic",
            "SAC (merged)",
            "1",
            "20",
            "100",
        ];
        assert_eq!(
            taxel_plot::missing_words(&success_bars(&[&heuristic, &sac]), &expected).unwrap(),
            Vec::<String>::new()
        );
    }
}
