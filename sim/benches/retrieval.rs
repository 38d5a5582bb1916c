//! `cargo bench -p taxel-sim`: how fast the retrieval task runs (control steps and physics steps
//! per second on one core) and the heuristic planner's success per object over ten trials, the
//! simulator's side of Table II.

use std::time::Instant;

use taxel_env::{Env, Policy};
use taxel_sim::heuristic::Heuristic;
use taxel_sim::objects::CATALOGUE;
use taxel_sim::retrieval::{info, Goal, Options, Retrieval, SUCCESS_MM};

fn main() {
    let (mut steps, mut seconds_simulated) = (0usize, 0.0);
    let start = Instant::now();
    println!("heuristic planner, 10 trials per object (1 = 100 mm within 60 s)");
    for object in CATALOGUE {
        let mut env = Retrieval::new(Options {
            objects: vec![object.id],
            goal: Goal::Fixed { mm: SUCCESS_MM },
            ..Options::default()
        })
        .expect("a catalogue object");
        let mut trials = String::new();
        for seed in 0..10 {
            let mut observation = env.reset(seed);
            let mut planner = Heuristic;
            loop {
                let s = env
                    .step(&planner.act(&observation).expect("nine values"))
                    .expect("a box action");
                steps += 1;
                observation = s.observation;
                if s.terminated || s.truncated {
                    seconds_simulated += s.info[info::TIME_S];
                    trials.push(if s.info[info::SUCCESS] == 1.0 { '1' } else { '0' });
                    break;
                }
            }
        }
        let wins = trials.chars().filter(|&c| c == '1').count();
        println!("  Obj-{:<2} {:<24} {trials}  {wins}/10", object.id, object.name);
    }
    let wall = start.elapsed().as_secs_f64();
    let periods = seconds_simulated * 10.0;
    println!("{steps} decisions, {periods:.0} control periods ({:.0} physics steps) in {wall:.1} s: {:.0} control periods/s, {:.0} physics steps/s, {:.0}× real time", periods * 50.0, periods / wall, periods * 50.0 / wall, seconds_simulated / wall);
}
