//! taxel-affordance: visuo-tactile affordance networks (tAGN, AGN, DAP) of seed 003, their
//! training from exploration datasets, AUROC and k-fold cross-validation.

pub mod error;

pub use error::Error;
