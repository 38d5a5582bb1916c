//! CartPole-v1 exactly as gymnasium 1.4 defines it: Euler integration at τ = 0.02 s, force ±10 N,
//! termination past |x| > 2.4 m or |θ| > 12°, reward 1 on every step (the terminal one too),
//! truncation after 500 steps; the state is kept in f64 and observed as f32.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::registry::EnvEntry;
use crate::{uniform, Action, ActionSpace, Env, Error, ObservationSpace, Policy, Step};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_CART + MASS_POLE;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;

#[derive(Clone, Debug, Default)]
pub struct CartPole {
    /// x, ẋ, θ, θ̇
    pub state: [f64; 4],
}

impl CartPole {
    fn observation(&self) -> Vec<f32> {
        self.state.iter().map(|&v| v as f32).collect()
    }
}

impl Env for CartPole {
    fn id(&self) -> &str {
        "CartPole-v1"
    }

    /// One part, `state` = (x, ẋ, θ, θ̇).
    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace::single("state", 4)
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }

    fn max_episode_steps(&self) -> usize {
        500
    }

    fn fps(&self) -> u32 {
        (1.0 / TAU).round() as u32
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for s in &mut self.state {
            *s = uniform(&mut rng, -0.05, 0.05);
        }
        self.observation()
    }

    fn step(&mut self, action: &Action) -> Result<Step, Error> {
        self.action_space().check(self.id(), action)?;
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if *action == Action::Discrete(vec![1]) { FORCE_MAG } else { -FORCE_MAG };
        let (sin, cos) = theta.sin_cos();
        let temp = (force + POLE_MASS_LENGTH * theta_dot * theta_dot * sin) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin - cos * temp)
            / (LENGTH * (4.0 / 3.0 - MASS_POLE * cos * cos / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos / TOTAL_MASS;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * x_acc,
            theta + TAU * theta_dot,
            theta_dot + TAU * theta_acc,
        ];
        let [x, _, theta, _] = self.state;
        let terminated = !(-X_THRESHOLD..=X_THRESHOLD).contains(&x)
            || !(-THETA_THRESHOLD..=THETA_THRESHOLD).contains(&theta);
        Ok(Step {
            observation: self.observation(),
            reward: 1.0,
            terminated,
            truncated: false,
            info: Default::default(),
        })
    }
}

/// A PD controller on the pole angle alone, u = 10 θ + 0.15 θ̇ (push right when positive),
/// damped too weakly to balance for long and blind to the cart: a mediocre demonstrator
/// (about 200 steps on its own, about 80 with 40 % random actions).
pub struct PoleAnglePd;

impl Policy for PoleAnglePd {
    fn describe(&self) -> String {
        "heuristic (PD on the pole angle, u = 10 θ + 0.15 θ̇)".into()
    }

    fn act(&mut self, o: &[f32]) -> Result<Action, Error> {
        if o.len() != 4 {
            return Err(Error::ObservationWidth { expected: 4, found: o.len() });
        }
        Ok(Action::Discrete(vec![usize::from(10.0 * o[2] + 0.15 * o[3] > 0.0)]))
    }
}

pub(crate) fn entry() -> EnvEntry {
    EnvEntry::without_options(
        "cartpole",
        &["cartpole-v1"],
        "gymnasium's CartPole-v1",
        || Box::new(CartPole::default()),
        ("PD on the pole angle, u = 10 θ + 0.15 θ̇", || Box::new(PoleAnglePd)),
    )
}
