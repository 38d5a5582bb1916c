//! `taxel demo`: the main job, end to end (taxel-demo).

use anyhow::{Context, Result};
use taxel_demo::{run, DemoOptions};

use taxel::lab_args::DemoArgs;
use taxel::output::Printer;

pub fn demo(a: DemoArgs, out: &Printer) -> Result<()> {
    let mut options = if a.quick { DemoOptions::quick(&a.out) } else { DemoOptions::full(&a.out) };
    options.ablations = a.ablations;
    options.affordance = !a.no_affordance;
    options.seed = a.seed;
    if let Some(h) = a.hidden {
        options.hidden = h;
    }
    if let Some(s) = a.cql_steps {
        options.cql_steps = s;
    }
    let started = std::time::Instant::now();
    let report = run(&options, &mut |step| {
        if !out.json() {
            eprintln!("[{:>4.0} s] {step}", started.elapsed().as_secs_f64());
        }
    })
    .with_context(|| format!("running the demo into {}", a.out.display()))?;
    out.print(&serde_json::json!({"report": report.report, "seconds": report.seconds}), |_| {
        let mut t = String::new();
        for e in &report.evaluations {
            t += &format!("{:<10} retrieved {:>4.0} % of the training objects' trials, {:>4.0} % of the unseen ones'\n", e.policy, 100.0 * e.rate(1..=8), 100.0 * e.rate(9..=20));
        }
        t + &format!("the report: {} ({:.0} s)", report.report.display(), report.seconds)
    })
}
