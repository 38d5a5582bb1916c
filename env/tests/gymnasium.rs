//! The built-in CartPole-v1 and Pendulum-v1 against gymnasium's own: the same states stepped
//! with the same actions give the same observations, rewards and terminations, and the same
//! limits.

use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use taxel_env::{Action, ActionSpace, CartPole, Env, Pendulum};
use taxel_test_support::{python, root};

fn gymnasium(cases: &Value) -> Value {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let (input, output) = (dir.path().join("in.json"), dir.path().join("out.json"));
    std::fs::write(&input, cases.to_string()).unwrap();
    let status = Command::new(python)
        .arg(root().join("tests/python/gym_reference.py"))
        .arg(&input)
        .arg(&output)
        .status()
        .unwrap();
    assert!(status.success());
    serde_json::from_str(&std::fs::read_to_string(output).unwrap()).unwrap()
}

#[test]
fn cartpole_and_pendulum_step_like_gymnasium() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut cart = Vec::new();
    for _ in 0..8 {
        let state: Vec<f64> = (0..4).map(|_| rng.random_range(-0.2..0.2)).collect();
        let actions: Vec<u8> = (0..200).map(|_| rng.random_range(0..2)).collect();
        cart.push(json!({"state": state, "actions": actions}));
    }
    let mut pend = Vec::new();
    for _ in 0..8 {
        let state = vec![rng.random_range(-3.5..3.5), rng.random_range(-8.0..8.0)];
        // Beyond the ±2 limit too: both must clip.
        let actions: Vec<f32> = (0..200).map(|_| rng.random_range(-3.0f32..3.0)).collect();
        pend.push(json!({"state": state, "actions": actions}));
    }
    let truth = gymnasium(&json!({"cartpole": cart, "pendulum": pend}));

    for (key, cases) in [("cartpole", &cart), ("pendulum", &pend)] {
        let t = &truth[key];
        // An environment started from a given state.
        let start = |state: &[f64]| -> Box<dyn Env> {
            match key {
                "cartpole" => Box::new(CartPole { state: state.try_into().unwrap() }),
                _ => Box::new(Pendulum { state: state.try_into().unwrap() }),
            }
        };
        let probe = start(&vec![0.0; if key == "cartpole" { 4 } else { 2 }]);
        assert_eq!(
            probe.max_episode_steps() as u64,
            t["max_episode_steps"].as_u64().unwrap(),
            "{key}"
        );
        let space = probe.action_space();
        match &space {
            ActionSpace::Discrete { n } => {
                assert_eq!(*n as u64, t["action_space"]["n"].as_u64().unwrap())
            }
            ActionSpace::Box { low, high } => {
                assert_eq!(low[0] as f64, t["action_space"]["low"][0].as_f64().unwrap());
                assert_eq!(high[0] as f64, t["action_space"]["high"][0].as_f64().unwrap());
            }
            other => panic!("{key}: {other:?}"),
        }
        let mut steps = 0;
        for (case, run) in cases.iter().zip(t["runs"].as_array().unwrap()) {
            let state: Vec<f64> = serde_json::from_value(case["state"].clone()).unwrap();
            let mut env = start(&state);
            for (i, a) in case["actions"]
                .as_array()
                .unwrap()
                .iter()
                .enumerate()
                .take(run["rewards"].as_array().unwrap().len())
            {
                let a = a.as_f64().unwrap();
                let action = match space {
                    ActionSpace::Box { .. } => Action::Continuous(vec![a as f32]),
                    _ => Action::Discrete(vec![a as usize]),
                };
                let s = env.step(&action).unwrap();
                let want: Vec<f32> =
                    serde_json::from_value(run["observations"][i].clone()).unwrap();
                for (g, w) in s.observation.iter().zip(&want) {
                    assert!(
                        (g - w).abs() <= 1e-5 * w.abs().max(1.0),
                        "{key} step {i}: {:?} vs {want:?}",
                        s.observation
                    );
                }
                let r = run["rewards"][i].as_f64().unwrap();
                assert!(
                    (s.reward - r).abs() <= 1e-6 * r.abs().max(1.0),
                    "{key} step {i}: reward {} vs {r}",
                    s.reward
                );
                assert_eq!(s.terminated, run["terminated"][i].as_bool().unwrap(), "{key} step {i}");
                steps += 1;
            }
        }
        assert!(steps > 100, "{key}: {steps} steps compared");
    }
}
