//! The environments every registry starts with.

use crate::registry::Registry;

impl Registry {
    /// CartPole-v1 and Pendulum-v1 with their controllers.
    pub fn builtin() -> Self {
        let mut r = Self::default();
        r.register(crate::cartpole::entry()).expect("unique built-in names");
        r.register(crate::pendulum::entry()).expect("unique built-in names");
        r
    }
}
