//! The heuristic planner of seed 000, IV-B: keep f_n^max within [f_n^l, f_n^h] while moving in
//! the retrieval direction at 0.8 α_{a,x}, and run the backward adjustment with step 2 fixed at
//! 10 mm when the contact condition holds.
//!
//! The paper prints the condition as f_{n,1} > f_n^l AND f_{n,i} ≤ f_n^h (i = 2, 3, 4); read
//! literally it holds during every ordinary push (every column in range), so it is read here as
//! "only column 1 touches": f_{n,1} > f_n^l and f_{n,i} ≤ f_n^l for i = 2, 3, 4.

use taxel_env::{Action, Error, Policy};
use taxel_features::reward::table_i;

/// Step 2 of the heuristic's adjustment (mm).
pub const ADJUST_MM: f64 = 10.0;

#[derive(Clone, Copy, Debug, Default)]
pub struct Heuristic;

impl Policy for Heuristic {
    fn describe(&self) -> String {
        "heuristic planner (seed 000, IV-B)".into()
    }

    fn act(&mut self, s: &[f32]) -> Result<Action, Error> {
        if s.len() != 9 {
            return Err(Error::ObservationWidth { expected: 9, found: s.len() });
        }
        let f_n: Vec<f64> = s[..4].iter().map(|&v| v as f64).collect();
        let (low, high) = (table_i::F_N_LOW, table_i::F_N_HIGH);
        let f_max = f_n.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let action = if f_n[0] > low && f_n[1..].iter().all(|&f| f <= low) {
            [0.0, 0.0, (ADJUST_MM / table_i::ALPHA_A_P_MM) as f32]
        } else if f_max > high {
            // Release the press.
            [-0.8, 0.0, -1.0]
        } else {
            [0.8, 0.0, -1.0]
        };
        Ok(Action::Continuous(action.to_vec()))
    }
}
