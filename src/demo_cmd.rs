//! `taxel demo`: the main job, end to end (taxel-demo).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use taxel_demo::{run, DemoOptions};

use crate::output::Printer;

#[derive(Args)]
pub struct DemoArgs {
    /// Where everything goes; REPORT.md is written there.
    #[arg(long, default_value = "runs/demo")]
    pub out: PathBuf,
    /// The same steps, small (under 3 minutes; for CI).
    #[arg(long)]
    pub quick: bool,
    /// Also the ablations of IV-C (no backward adjustment) and IV-D (no curriculum on goals).
    #[arg(long)]
    pub ablations: bool,
    /// Leave out seed 003's affordance cross-validation.
    #[arg(long)]
    pub no_affordance: bool,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Hidden layers of the offline learners (default 64,64; the seed's are 256,256).
    #[arg(long, value_delimiter = ',')]
    pub hidden: Option<Vec<i64>>,
    /// Gradient steps of SAC+CQL (the slowest learner: about 10 steps/s at 256,256 on two cores).
    #[arg(long)]
    pub cql_steps: Option<u64>,
}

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
