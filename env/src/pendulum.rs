//! Pendulum-v1 exactly as gymnasium 1.4 defines it: g = 10, m = l = 1, dt = 0.05 s, torque
//! clipped to ±2, angular speed to ±8; reward −(θ² + 0.1 θ̇² + 0.001 u²) with θ normalised to
//! [−π, π); observation (cos θ, sin θ, θ̇); never terminates, truncated after 200 steps.

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::registry::EnvEntry;
use crate::{uniform, Action, ActionSpace, Env, Error, ObservationSpace, Policy, Step};

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;
const PUMP_GAIN: f64 = 0.02;

#[derive(Clone, Debug, Default)]
pub struct Pendulum {
    /// θ, θ̇
    pub state: [f64; 2],
}

fn angle_normalize(x: f64) -> f64 {
    (x + PI).rem_euclid(2.0 * PI) - PI
}

impl Pendulum {
    fn observation(&self) -> Vec<f32> {
        let [th, thdot] = self.state;
        vec![th.cos() as f32, th.sin() as f32, thdot as f32]
    }
}

impl Env for Pendulum {
    fn id(&self) -> &str {
        "Pendulum-v1"
    }

    /// One part, `state` = (cos θ, sin θ, θ̇).
    fn observation_space(&self) -> ObservationSpace {
        ObservationSpace::single("state", 3)
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box { low: vec![-MAX_TORQUE], high: vec![MAX_TORQUE] }
    }

    fn max_episode_steps(&self) -> usize {
        200
    }

    fn fps(&self) -> u32 {
        (1.0 / DT).round() as u32
    }

    fn reset(&mut self, seed: u64) -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        self.state = [uniform(&mut rng, -PI, PI), uniform(&mut rng, -1.0, 1.0)];
        self.observation()
    }

    fn step(&mut self, action: &Action) -> Result<Step, Error> {
        // gymnasium clips out-of-bounds torques rather than refusing them.
        let u = match action {
            Action::Continuous(v) if v.len() == 1 && v[0].is_finite() => {
                v[0].clamp(-MAX_TORQUE, MAX_TORQUE)
            }
            other => {
                return Err(Error::Action {
                    env: self.id().to_owned(),
                    space: self.action_space(),
                    action: other.clone(),
                })
            }
        };
        let [th, thdot] = self.state;
        // gymnasium keeps the clipped action in float32, and NumPy computes `0.001 * u**2` and
        // `3 / (m l²) * u` in float32 before they meet the float64 state.
        let costs = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + (0.001f32 * (u * u)) as f64;
        let torque_term = ((3.0 / (M * L * L)) as f32 * u) as f64;
        let new_thdot = (thdot + (3.0 * G / (2.0 * L) * th.sin() + torque_term) * DT)
            .clamp(-MAX_SPEED, MAX_SPEED);
        self.state = [th + new_thdot * DT, new_thdot];
        Ok(Step {
            observation: self.observation(),
            reward: -costs,
            terminated: false,
            truncated: false,
            info: Default::default(),
        })
    }
}

/// Energy-based swing-up u = k θ̇ (0 − E) on E = θ̇²/2 + 15 (cos θ − 1) (zero upright at rest)
/// with a gentle gain, so the swing-up takes several swings, then a PD controller holds the pole
/// near the top: a mediocre, learnable-from demonstrator.
pub struct EnergySwingUp;

impl Policy for EnergySwingUp {
    fn describe(&self) -> String {
        "heuristic (energy swing-up, PD near the top)".into()
    }

    fn act(&mut self, o: &[f32]) -> Result<Action, Error> {
        if o.len() != 3 {
            return Err(Error::ObservationWidth { expected: 3, found: o.len() });
        }
        let (cos, sin, thdot) = (o[0] as f64, o[1] as f64, o[2] as f64);
        let th = sin.atan2(cos);
        let u = if cos > 0.85 {
            -(10.0 * th + 2.0 * thdot)
        } else {
            let energy = 0.5 * thdot * thdot + 1.5 * G / L * (cos - 1.0);
            -PUMP_GAIN * energy * thdot
        };
        Ok(Action::Continuous(vec![u.clamp(-MAX_TORQUE as f64, MAX_TORQUE as f64) as f32]))
    }
}

pub(crate) fn entry() -> EnvEntry {
    EnvEntry::without_options(
        "pendulum",
        &["pendulum-v1"],
        "gymnasium's Pendulum-v1",
        || Box::new(Pendulum::default()),
        ("energy swing-up, PD near the top", || Box::new(EnergySwingUp)),
    )
}
