//! The simulator's environments in taxel-env's registry.

/// Adds the simulator's environments to `registry`.
pub fn register(registry: &mut taxel_env::Registry) -> Result<(), taxel_env::Error> {
    registry.register(crate::retrieval::entry())
}
