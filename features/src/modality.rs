//! Tactile modality reduction for ablations (seed 004, Table 2.2): the same (x, y, z) per taxel
//! seen as full 3-D force, normal force only, binary contact, or not at all.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Modality {
    /// No tactile input (the feature has width 0).
    None,
    /// 1 where the normal force exceeds the threshold, else 0.
    BinaryContact { threshold: f32 },
    NormalOnly,
    Full3d,
}

impl Modality {
    /// Output values per taxel.
    pub fn per_taxel(self) -> usize {
        match self {
            Self::None => 0,
            Self::BinaryContact { .. } | Self::NormalOnly => 1,
            Self::Full3d => 3,
        }
    }

    /// Reduces interleaved (x, y, z) taxels into `out` (`per_taxel()` values per taxel).
    pub fn apply(self, taxels: &[f32], out: &mut [f32]) {
        for (k, t) in taxels.chunks_exact(3).enumerate() {
            match self {
                Self::None => {}
                Self::BinaryContact { threshold } => out[k] = if t[2] > threshold { 1.0 } else { 0.0 },
                Self::NormalOnly => out[k] = t[2],
                Self::Full3d => out[3 * k..3 * k + 3].copy_from_slice(t),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_modality_keeps_what_it_says() {
        let taxels = [0.1, 0.2, 0.0, -0.3, 0.4, 0.5];
        let mut out = [9.0; 6];
        Modality::BinaryContact { threshold: 0.0 }.apply(&taxels, &mut out);
        assert_eq!(&out[..2], &[0.0, 1.0]);
        Modality::NormalOnly.apply(&taxels, &mut out);
        assert_eq!(&out[..2], &[0.0, 0.5]);
        Modality::Full3d.apply(&taxels, &mut out);
        assert_eq!(out, taxels);
        assert_eq!(Modality::None.per_taxel(), 0);
    }
}
