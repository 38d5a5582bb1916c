//! Offline learners trained from data of a mediocre behaviour policy in the built-in environments
//! must clearly beat that behaviour and behaviour cloning. Thresholds are set from measured runs
//! (see the README): CartPole (PD on the pole angle, 40 % random actions, 20 000 steps): behaviour
//! ≈ 70, BC ≈ 218, CQL ≈ 441 / 484 / 478 for seeds 0–2. Pendulum (energy swing-up, action noise
//! σ = 0.5): behaviour ≈ −308, BC ≈ −302, CQL(H) ≈ −191. FQE, from the data alone, against the
//! discounted return measured over 100 episodes in the environment: CartPole 103.6 vs 98.7,
//! Pendulum −156.4 vs −149.4. On the same Pendulum data (50 episodes each): IQL (128-128, 10 000
//! steps) −187 / −188 / −190 for seeds 0–2, TD3+BC (64-64, 5 000 steps) −221 / −195 / −208. (Measured with per-episode reset seeds; with the one shared stream
//! collection used before, the data differed and CQL gave 495–500 on CartPole, −203 on Pendulum.)

use taxel_env::{EnvOptions, Registry};
use taxel_offline_rl::algorithm::Algorithm;
use taxel_offline_rl::collect::{collect, CollectOptions};
use taxel_offline_rl::config::TrainConfig;
use taxel_offline_rl::eval::evaluate;
use taxel_offline_rl::policy::ExportedPolicy;
use taxel_offline_rl::train::train;
use tch::Device;

/// One trained policy: its mean return in the environment over 20 episodes, its mean discounted
/// return there, and the run's offline FQE estimate of the latter (when FQE ran).
struct Scored {
    mean: f64,
    discounted: f64,
    fqe: Option<f64>,
}

/// Collects behaviour data in `env_name`, then trains BC (3 000 steps, 64-64) and `learner` with
/// each of `seeds` on it (FQE for the first seed only, as `learner.fqe_steps` says); returns the
/// behaviour's mean return, BC's and each of the learner's runs'.
fn behaviour_bc_and(
    env_name: &str,
    behaviour: CollectOptions,
    learner: TrainConfig,
    seeds: &[u64],
) -> (f64, f64, Vec<Scored>) {
    tch::set_num_threads(1);
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let (registry, none) = (Registry::builtin(), EnvOptions::default());
    let mut e = registry.make(env_name, &none).unwrap();
    let c = collect(
        e.as_mut(),
        registry.controller(env_name, "heuristic", &none).unwrap().as_mut(),
        &behaviour,
        &data,
    )
    .unwrap();
    let base = TrainConfig { dataset: data, fqe_steps: 0, ..TrainConfig::default() };
    let scored = |name: &str, config: TrainConfig| {
        let run = dir.path().join(name);
        let summary = train(&config, &run, false, Device::Cpu, &mut ()).unwrap();
        let mut e = registry.make(env_name, &none).unwrap();
        let mut policy = ExportedPolicy::load(&run).unwrap().in_env(e.as_ref()).unwrap();
        let r = evaluate(e.as_mut(), &mut policy, 20, 0, config.gamma).unwrap();
        // FQE averages over all the data's episode starts (~100 here), so the truth does too.
        let truth = summary.offline.fqe_initial_value.map(|_| {
            evaluate(e.as_mut(), &mut policy, 100, 1, config.gamma)
                .unwrap()
                .discounted
                .unwrap()
                .mean
        });
        Scored {
            mean: r.mean,
            discounted: truth.unwrap_or(f64::NAN),
            fqe: summary.offline.fqe_initial_value,
        }
    };
    let bc = scored(
        "bc",
        TrainConfig {
            algorithm: Algorithm::Bc,
            steps: 3_000,
            hidden: vec![64, 64],
            lr: 1e-3,
            ..base.clone()
        },
    )
    .mean;
    let runs = seeds
        .iter()
        .enumerate()
        .map(|(i, &seed)| {
            let fqe_steps = if i == 0 { learner.fqe_steps } else { 0 };
            scored(
                &format!("{}{seed}", learner.algorithm.name()),
                TrainConfig { dataset: base.dataset.clone(), fqe_steps, seed, ..learner.clone() },
            )
        })
        .collect();
    (c.returns.mean, bc, runs)
}

#[test]
fn cql_on_cartpole_beats_the_behaviour_and_bc() {
    let mut cql = TrainConfig {
        algorithm: Algorithm::Cql,
        steps: 10_000,
        hidden: vec![64, 64],
        lr: 1e-3,
        ..TrainConfig::default()
    };
    cql.dqn.target_every = 0;
    let (behaviour, bc, runs) = behaviour_bc_and(
        "cartpole",
        CollectOptions { epsilon: 0.4, noise: 0.0, steps: 20_000, seed: 1 },
        cql,
        &[0, 1, 2],
    );
    let means: Vec<f64> = runs.iter().map(|r| r.mean).collect();
    println!("CartPole: behaviour {behaviour:.1}, BC {bc:.1}, CQL {means:.1?} (seeds 0–2)");
    for cql in means {
        assert!(cql >= 400.0, "CQL returns {cql}");
        assert!(
            cql > behaviour + 200.0 && cql > bc + 100.0,
            "CQL {cql}, behaviour {behaviour}, BC {bc}"
        );
    }
    // FQE from the data alone against the discounted return measured in the environment.
    let (fqe, truth) = (runs[0].fqe.unwrap(), runs[0].discounted);
    println!("CartPole: FQE {fqe:.2}, discounted return in the environment {truth:.2}");
    assert!((fqe - truth).abs() < 0.1 * truth, "FQE {fqe}, measured {truth}");
}

#[test]
fn cql_on_pendulum_beats_the_behaviour_and_bc() {
    let mut cql = TrainConfig {
        algorithm: Algorithm::Cql,
        steps: 10_000,
        hidden: vec![128, 128],
        ..TrainConfig::default()
    };
    cql.sac.cql_samples = 4;
    let (behaviour, bc, runs) = behaviour_bc_and(
        "pendulum",
        CollectOptions { epsilon: 0.0, noise: 0.5, steps: 20_000, seed: 1 },
        cql,
        &[0],
    );
    let cql = runs[0].mean;
    println!("Pendulum: behaviour {behaviour:.1}, BC {bc:.1}, CQL {cql:.1}");
    let (fqe, truth) = (runs[0].fqe.unwrap(), runs[0].discounted);
    println!("Pendulum: FQE {fqe:.2}, discounted return in the environment {truth:.2}");
    assert!((fqe - truth).abs() < 0.25 * truth.abs(), "FQE {fqe}, measured {truth}");
    assert!(cql > behaviour + 40.0 && cql > bc + 60.0, "CQL {cql}, behaviour {behaviour}, BC {bc}");
}

/// The learners without out-of-distribution queries, on the Pendulum data of the CQL test: each
/// seed clearly above the behaviour (−308) and BC (−302).
fn pendulum_learner_beats_the_behaviour_and_bc(learner: TrainConfig) {
    let name = learner.algorithm.name();
    let (behaviour, bc, runs) = behaviour_bc_and(
        "pendulum",
        CollectOptions { epsilon: 0.0, noise: 0.5, steps: 20_000, seed: 1 },
        learner,
        &[0, 1, 2],
    );
    let means: Vec<f64> = runs.iter().map(|r| r.mean).collect();
    println!("Pendulum: behaviour {behaviour:.1}, BC {bc:.1}, {name} {means:.1?} (seeds 0–2)");
    for m in means {
        assert!(
            m > behaviour + 40.0 && m > bc + 40.0,
            "{name} {m}, behaviour {behaviour}, BC {bc}"
        );
    }
}

#[test]
fn iql_on_pendulum_beats_the_behaviour_and_bc() {
    pendulum_learner_beats_the_behaviour_and_bc(TrainConfig {
        algorithm: Algorithm::Iql,
        steps: 10_000,
        hidden: vec![128, 128],
        fqe_steps: 0,
        ..TrainConfig::default()
    });
}

#[test]
fn td3bc_on_pendulum_beats_the_behaviour_and_bc() {
    pendulum_learner_beats_the_behaviour_and_bc(TrainConfig {
        algorithm: Algorithm::Td3bc,
        steps: 5_000,
        hidden: vec![64, 64],
        fqe_steps: 0,
        ..TrainConfig::default()
    });
}
