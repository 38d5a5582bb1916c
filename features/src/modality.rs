//! Tactile modality reduction for ablations (seed 004, Table 2.2): the same (x, y, z) per taxel
//! seen as full 3-D force, normal force only, binary contact, or not at all. Table 2.2 keeps three
//! slots per sensor whatever the modality — binary `[b, 0, 0]`, normal `[0, 0, f_n]`, 3-D
//! `[f_t1, f_t2, f_n]` — so that a policy's input has one size across the ablation; that is the
//! default layout, and `layout = "compact"` keeps only the values that vary.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum Modality {
    /// No tactile input (Table 2.2's null state: the feature has width 0).
    None,
    /// b = 1 where the normal force exceeds the threshold (contact: f_n > 0), else 0.
    BinaryContact {
        #[serde(default)]
        threshold: f32,
        #[serde(default)]
        layout: Slots,
    },
    NormalOnly {
        #[serde(default)]
        layout: Slots,
    },
    Full3d,
}

/// Where a reduced modality's values sit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Slots {
    /// Table 2.2: three slots per taxel, the unused ones 0.
    #[default]
    Paper,
    /// One value per taxel.
    Compact,
}

impl Modality {
    /// Output values per taxel.
    pub fn per_taxel(self) -> usize {
        match self {
            Self::None => 0,
            Self::BinaryContact { layout: Slots::Compact, .. }
            | Self::NormalOnly { layout: Slots::Compact } => 1,
            Self::BinaryContact { layout: Slots::Paper, .. }
            | Self::NormalOnly { layout: Slots::Paper }
            | Self::Full3d => 3,
        }
    }

    /// Reduces interleaved (x, y, z) taxels into `out` (`per_taxel()` values per taxel).
    pub fn apply(self, taxels: &[f32], out: &mut [f32]) {
        let width = self.per_taxel();
        for (k, t) in taxels.chunks_exact(3).enumerate() {
            let slots = &mut out[width * k..width * (k + 1)];
            match self {
                Self::None => {}
                Self::Full3d => slots.copy_from_slice(t),
                Self::BinaryContact { threshold, .. } => {
                    slots.fill(0.0);
                    slots[0] = if t[2] > threshold { 1.0 } else { 0.0 };
                }
                Self::NormalOnly { .. } => {
                    slots.fill(0.0);
                    slots[width - 1] = t[2];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Modality {
        toml::from_str(text).unwrap()
    }

    /// Table 2.2's rows for two taxels, one touching (f_n = 0.5) and one not (f_n = 0).
    #[test]
    fn each_modality_is_table_2_2() {
        let taxels = [0.1, 0.2, 0.0, -0.3, 0.4, 0.5];
        let reduce = |m: Modality| {
            let mut out = vec![9.0; m.per_taxel() * 2];
            m.apply(&taxels, &mut out);
            out
        };
        let binary = parse("mode = \"binary_contact\"");
        assert_eq!(
            binary,
            Modality::BinaryContact { threshold: 0.0, layout: Slots::Paper },
            "contact is f_n > 0"
        );
        assert_eq!(reduce(binary), [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(reduce(parse("mode = \"normal_only\"")), [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]);
        assert_eq!(reduce(Modality::Full3d), taxels);
        assert_eq!(
            reduce(parse("mode = \"binary_contact\"\nlayout = \"compact\"\nthreshold = 0.6")),
            [0.0, 0.0]
        );
        assert_eq!(reduce(parse("mode = \"normal_only\"\nlayout = \"compact\"")), [0.0, 0.5]);
        assert!(reduce(Modality::None).is_empty());
    }
}
