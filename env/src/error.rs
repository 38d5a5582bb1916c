use crate::space::{Action, ActionSpace};

/// What went wrong between an environment, its options and the policies acting in it.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{env}: the action {action:?} is not in the action space {space:?}")]
    Action { env: String, space: ActionSpace, action: Action },
    #[error("the values {values:?} are not an action of {space:?}")]
    Values { space: ActionSpace, values: Vec<f32> },
    #[error("an observation of {found} values where {expected} were expected")]
    ObservationWidth { expected: usize, found: usize },
    #[error("no observation part {part:?}; the parts are {parts:?}")]
    NoPart { part: String, parts: Vec<String> },
    #[error("observation part {part:?} appears twice")]
    DuplicatePart { part: String },
    #[error("observation part {part:?} has no values")]
    EmptyPart { part: String },
    #[error("{pick}: part {part:?} holds {width} values; a part's values are [i] or [start:end] (end exclusive) within them")]
    PartValues { pick: String, part: String, width: usize },
    #[error("{part}:{reduction}: no such reduction (sum, mean, max, norm)")]
    UnknownReduction { part: String, reduction: String },
    #[error("no environment {name:?}; registered: {known:?}")]
    UnknownEnv { name: String, known: Vec<String> },
    #[error("an environment named {name:?} is registered already")]
    DuplicateEnv { name: String },
    #[error("{env} has no controller {name:?}; its controllers: {known:?}")]
    UnknownController { env: String, name: String, known: Vec<String> },
    #[error("{text:?} is not an option: write key=value")]
    OptionSyntax { text: String },
    #[error("{env} has no option {option:?}; its options: {known:?}")]
    UnknownOption { env: String, option: String, known: Vec<String> },
    #[error("{env}: option {option} = {value:?} is not {expected}")]
    OptionValue { env: String, option: String, value: String, expected: &'static str },
    /// A policy that could not act (a network that failed, a controller in an impossible state).
    #[error("policy {policy}: {problem}")]
    Policy { policy: String, problem: String },
}
