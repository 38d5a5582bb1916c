//! The contract: what an environment gives back and takes, what a policy does, and the seeding
//! every runner shares.

use std::collections::BTreeMap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::space::{Action, ActionSpace, ObservationSpace};
use crate::Error;

/// Named numbers an environment reports beside the observation (the object's pose, success).
pub type Info = BTreeMap<String, f64>;

/// What one step gives back.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub observation: Vec<f32>,
    pub reward: f64,
    /// The episode reached a terminal state: no value after it.
    pub terminated: bool,
    /// The environment cut the episode short (its own limit; the runner applies
    /// [`Env::max_episode_steps`] as gymnasium's TimeLimit does).
    pub truncated: bool,
    pub info: Info,
}

pub trait Env {
    fn id(&self) -> &str;
    fn observation_space(&self) -> ObservationSpace;
    fn action_space(&self) -> ActionSpace;
    /// Steps after which an episode is truncated (gymnasium's TimeLimit).
    fn max_episode_steps(&self) -> usize;
    /// Control steps per second.
    fn fps(&self) -> u32;
    /// Starts an episode whose initial state is a function of `seed` alone.
    fn reset(&mut self, seed: u64) -> Vec<f32>;
    /// Applies `action`; one outside the action space is an error.
    fn step(&mut self, action: &Action) -> Result<Step, Error>;
}

/// Anything that chooses actions: a hand-written controller, a learned network, a random draw.
pub trait Policy {
    /// What to record as the behaviour that made a dataset.
    fn describe(&self) -> String;
    /// A new episode starts (stateful controllers forget the last one).
    fn reset(&mut self) {}
    fn act(&mut self, observation: &[f32]) -> Result<Action, Error>;
}

/// Uniformly random actions from a space, seeded.
pub struct RandomPolicy {
    space: ActionSpace,
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    pub fn new(space: ActionSpace, seed: u64) -> Self {
        // Its own stream: a runner seeded alike (collect's ε draws) stays independent of it.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(1);
        Self { space, rng }
    }
}

impl Policy for RandomPolicy {
    fn describe(&self) -> String {
        "random".into()
    }

    fn act(&mut self, _observation: &[f32]) -> Result<Action, Error> {
        Ok(self.space.sample(&mut self.rng))
    }
}

/// The reset seed of episode `episode` of a run seeded with `seed` (SplitMix64 of both), so that
/// every episode's start is reproducible on its own.
pub fn episode_seed(seed: u64, episode: u64) -> u64 {
    let mut z = seed ^ episode.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform draw in [lo, hi), as gymnasium's `np_random.uniform`.
pub(crate) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    use rand::Rng;
    lo + (hi - lo) * rng.random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CartPole, EnergySwingUp, Pendulum, PoleAnglePd};

    #[test]
    fn resets_depend_on_the_seed_alone() {
        let (mut a, mut b) = (CartPole::default(), CartPole::default());
        let first = a.reset(7);
        a.step(&Action::Discrete(vec![1])).unwrap();
        assert_eq!(a.reset(7), first);
        assert_eq!(b.reset(7), first);
        assert_ne!(b.reset(8), first);
        assert!(first.iter().all(|v| v.abs() <= 0.05));
        assert_ne!(episode_seed(1, 0), episode_seed(1, 1));
        assert_ne!(episode_seed(1, 0), episode_seed(2, 0));
    }

    #[test]
    fn controllers_are_policies_and_refuse_other_observations() {
        let mut pd = PoleAnglePd;
        assert_eq!(pd.act(&[0.0, 0.0, 0.1, 0.0]).unwrap(), Action::Discrete(vec![1]));
        assert_eq!(pd.act(&[0.0, 0.0, -0.1, 0.0]).unwrap(), Action::Discrete(vec![0]));
        assert!(matches!(
            pd.act(&[0.0; 3]),
            Err(Error::ObservationWidth { expected: 4, found: 3 })
        ));
        let mut swing = EnergySwingUp;
        let Action::Continuous(u) = swing.act(&[1.0, 0.0, 0.0]).unwrap() else {
            panic!("a torque")
        };
        assert_eq!(u, vec![0.0], "upright at rest needs no torque");
        let mut cart = CartPole::default();
        assert!(matches!(cart.step(&Action::Discrete(vec![2])), Err(Error::Action { .. })));
        assert!(matches!(
            Pendulum::default().step(&Action::Continuous(vec![f32::NAN])),
            Err(Error::Action { .. })
        ));
        let mut random = RandomPolicy::new(ActionSpace::Discrete { n: 2 }, 3);
        assert!((0..20).all(|_| cart.action_space().contains(&random.act(&[]).unwrap())));
    }
}
