//! Offline learners trained from data of a mediocre behaviour policy in the built-in environments
//! must clearly beat that behaviour and behaviour cloning. Thresholds are set from measured runs
//! (see the README): CartPole (PD on the pole angle, 40 % random actions, 20 000 steps): behaviour
//! ≈ 73, BC ≈ 201, CQL ≈ 497 of 500. Pendulum (energy swing-up, action noise σ = 0.5):
//! behaviour ≈ −275, BC ≈ −330, CQL(H) ≈ −205.

use std::path::Path;

use taxel_offline_rl::collect::{collect, Behaviour, CollectOptions};
use taxel_offline_rl::env;
use taxel_offline_rl::eval::evaluate;
use taxel_offline_rl::policy::Policy;
use taxel_offline_rl::train::{train, Algorithm, TrainConfig};
use tch::Device;

fn returns(run: &Path, env_name: &str) -> f64 {
    let mut e = env::make(env_name).unwrap();
    evaluate(e.as_mut(), &Policy::load(run).unwrap(), 20, 0).mean
}

fn trained(dir: &Path, name: &str, config: TrainConfig) -> std::path::PathBuf {
    let run = dir.join(name);
    train(&config, &run, false, Device::Cpu, &mut ()).unwrap();
    run
}

#[test]
fn cql_on_cartpole_beats_the_behaviour_and_bc() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let mut e = env::make("cartpole").unwrap();
    let c = collect(e.as_mut(), &Behaviour::Heuristic, &CollectOptions { epsilon: 0.4, noise: 0.0, steps: 20_000, seed: 1 }, &data).unwrap();
    let behaviour = c.returns.mean;
    let base = TrainConfig { dataset: data, hidden: vec![64, 64], lr: 1e-3, fqe_steps: 0, ..TrainConfig::default() };
    let bc = returns(&trained(dir.path(), "bc", TrainConfig { algorithm: Algorithm::Bc, steps: 3_000, ..base.clone() }), "cartpole");
    let mut cql = TrainConfig { algorithm: Algorithm::Cql, steps: 10_000, ..base };
    cql.dqn.target_every = 0;
    let cql = returns(&trained(dir.path(), "cql", cql), "cartpole");
    println!("CartPole: behaviour {behaviour:.1}, BC {bc:.1}, CQL {cql:.1}");
    assert!(cql >= 400.0, "CQL returns {cql}");
    assert!(cql > behaviour + 200.0 && cql > bc + 100.0, "CQL {cql}, behaviour {behaviour}, BC {bc}");
}

#[test]
fn cql_on_pendulum_beats_the_behaviour_and_bc() {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let mut e = env::make("pendulum").unwrap();
    let c = collect(e.as_mut(), &Behaviour::Heuristic, &CollectOptions { epsilon: 0.0, noise: 0.5, steps: 20_000, seed: 1 }, &data).unwrap();
    let behaviour = c.returns.mean;
    let base = TrainConfig { dataset: data, fqe_steps: 0, ..TrainConfig::default() };
    let bc = returns(&trained(dir.path(), "bc", TrainConfig { algorithm: Algorithm::Bc, steps: 3_000, hidden: vec![64, 64], lr: 1e-3, ..base.clone() }), "pendulum");
    let mut cql = TrainConfig { algorithm: Algorithm::Cql, steps: 10_000, hidden: vec![128, 128], ..base };
    cql.sac.cql_samples = 4;
    let cql = returns(&trained(dir.path(), "cql", cql), "pendulum");
    println!("Pendulum: behaviour {behaviour:.1}, BC {bc:.1}, CQL {cql:.1}");
    assert!(cql > behaviour + 40.0 && cql > bc + 60.0, "CQL {cql}, behaviour {behaviour}, BC {bc}");
}
