//! What an environment observes and what it accepts. Observations are flat `f32` vectors made of
//! named parts (a dataset stores part `p` as column `observation.p`), so a caller can select,
//! hide or reduce parts without knowing offsets; actions are discrete (one factor or several, as
//! seed 003's 8 directions × 5 step sizes) or continuous within bounds.

use std::ops::Range;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::Error;

/// One named block of an observation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObservationPart {
    pub name: String,
    pub width: usize,
}

/// The parts of an observation, in the order they are laid out.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObservationSpace {
    parts: Vec<ObservationPart>,
}

impl ObservationSpace {
    /// Parts with unique names and at least one value each.
    pub fn new(parts: Vec<ObservationPart>) -> Result<Self, Error> {
        for (i, p) in parts.iter().enumerate() {
            if p.width == 0 {
                return Err(Error::EmptyPart { part: p.name.clone() });
            }
            if parts[..i].iter().any(|q| q.name == p.name) {
                return Err(Error::DuplicatePart { part: p.name.clone() });
            }
        }
        Ok(Self { parts })
    }

    /// A space of one part.
    pub fn single(name: &str, width: usize) -> Self {
        Self { parts: vec![ObservationPart { name: name.to_owned(), width: width.max(1) }] }
    }

    pub fn parts(&self) -> &[ObservationPart] {
        &self.parts
    }

    /// Values per observation.
    pub fn width(&self) -> usize {
        self.parts.iter().map(|p| p.width).sum()
    }

    /// Where part `name` lies in the flat observation.
    pub fn range(&self, name: &str) -> Result<Range<usize>, Error> {
        let mut start = 0;
        for p in &self.parts {
            if p.name == name {
                return Ok(start..start + p.width);
            }
            start += p.width;
        }
        Err(Error::NoPart { part: name.to_owned(), parts: self.names() })
    }

    pub fn names(&self) -> Vec<String> {
        self.parts.iter().map(|p| p.name.clone()).collect()
    }

    /// A view that keeps the named parts, in the order given (each whole or reduced to one
    /// value) and hides the others.
    pub fn view(&self, picks: &[PartPick]) -> Result<ObservationView, Error> {
        let mut ranges = Vec::with_capacity(picks.len());
        let mut parts = Vec::with_capacity(picks.len());
        for pick in picks {
            let whole = self.range(&pick.part)?;
            let range = match pick.values {
                Some((start, end)) => {
                    let end = end.unwrap_or(whole.len());
                    if start >= end || end > whole.len() {
                        return Err(Error::PartValues {
                            pick: pick.to_string(),
                            part: pick.part.clone(),
                            width: whole.len(),
                        });
                    }
                    whole.start + start..whole.start + end
                }
                None => whole,
            };
            let width = if pick.reduce.is_some() { 1 } else { range.len() };
            ranges.push((range, pick.reduce));
            parts.push(ObservationPart { name: pick.part.clone(), width });
        }
        Ok(ObservationView { source_width: self.width(), ranges, space: Self::new(parts)? })
    }
}

/// How a part is reduced to a single value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reduction {
    Sum,
    Mean,
    Max,
    /// The Euclidean norm.
    Norm,
}

impl Reduction {
    fn apply(self, v: &[f32]) -> f32 {
        match self {
            Self::Sum => v.iter().sum(),
            Self::Mean => v.iter().sum::<f32>() / v.len() as f32,
            Self::Max => v.iter().copied().fold(f32::NEG_INFINITY, f32::max),
            Self::Norm => v.iter().map(|x| x * x).sum::<f32>().sqrt(),
        }
    }
}

/// One part of a view: `tactile` keeps it, `tactile:max` reduces it; `values` keeps some of
/// its values (a policy trained on `observation.state[0:20]`, a dataset's column part).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartPick {
    pub part: String,
    /// The first value and the end (exclusive; none: the part's end).
    pub values: Option<(usize, Option<usize>)>,
    pub reduce: Option<Reduction>,
}

impl std::fmt::Display for PartPick {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.part)?;
        match self.values {
            Some((start, Some(end))) => write!(f, "[{start}:{end}]")?,
            Some((start, None)) => write!(f, "[{start}:]")?,
            None => {}
        }
        if let Some(r) = self.reduce {
            write!(f, ":{}", format!("{r:?}").to_lowercase())?;
        }
        Ok(())
    }
}

impl std::str::FromStr for PartPick {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self, Error> {
        let Some((part, how)) = s.split_once(':') else {
            return Ok(Self { part: s.to_owned(), values: None, reduce: None });
        };
        let reduce = match how {
            "sum" => Reduction::Sum,
            "mean" => Reduction::Mean,
            "max" => Reduction::Max,
            "norm" => Reduction::Norm,
            other => {
                return Err(Error::UnknownReduction {
                    part: part.to_owned(),
                    reduction: other.to_owned(),
                })
            }
        };
        Ok(Self { part: part.to_owned(), values: None, reduce: Some(reduce) })
    }
}

/// The chosen parts of observations of one space.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservationView {
    source_width: usize,
    ranges: Vec<(Range<usize>, Option<Reduction>)>,
    space: ObservationSpace,
}

impl ObservationView {
    /// The space of the viewed observations.
    pub fn space(&self) -> &ObservationSpace {
        &self.space
    }

    /// Appends the view of `observation` to `out`.
    pub fn apply(&self, observation: &[f32], out: &mut Vec<f32>) -> Result<(), Error> {
        if observation.len() != self.source_width {
            return Err(Error::ObservationWidth {
                expected: self.source_width,
                found: observation.len(),
            });
        }
        for (range, reduce) in &self.ranges {
            let part = &observation[range.clone()];
            match reduce {
                Some(r) => out.push(r.apply(part)),
                None => out.extend_from_slice(part),
            }
        }
        Ok(())
    }
}

/// What an environment accepts. Datasets store discrete actions as one integer per factor and
/// continuous ones as floats; the serialised form is kept in a dataset's provenance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum ActionSpace {
    /// One of `n` actions.
    Discrete { n: usize },
    /// One choice per factor, taken together as one action (seed 003: 8 directions × 5 steps).
    Factorised { factors: Vec<usize> },
    /// A vector within per-dimension bounds.
    Box { low: Vec<f32>, high: Vec<f32> },
}

/// One action: an index per factor, or a vector.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Discrete(Vec<usize>),
    Continuous(Vec<f32>),
}

impl ActionSpace {
    /// Values per action in a dataset row.
    pub fn width(&self) -> usize {
        match self {
            Self::Discrete { .. } => 1,
            Self::Factorised { factors } => factors.len(),
            Self::Box { low, .. } => low.len(),
        }
    }

    /// The choices of each factor, for discrete spaces.
    pub fn factors(&self) -> Option<Vec<usize>> {
        match self {
            Self::Discrete { n } => Some(vec![*n]),
            Self::Factorised { factors } => Some(factors.clone()),
            Self::Box { .. } => None,
        }
    }

    /// Whether `action` belongs to the space.
    pub fn contains(&self, action: &Action) -> bool {
        match (self.factors(), action) {
            (Some(f), Action::Discrete(a)) => {
                a.len() == f.len() && a.iter().zip(&f).all(|(i, n)| i < n)
            }
            (None, Action::Continuous(v)) => {
                v.len() == self.width() && v.iter().all(|x| x.is_finite())
            }
            _ => false,
        }
    }

    /// Checks `action` against the space, naming the environment in the error.
    pub fn check(&self, env: &str, action: &Action) -> Result<(), Error> {
        if self.contains(action) {
            Ok(())
        } else {
            Err(Error::Action { env: env.to_owned(), space: self.clone(), action: action.clone() })
        }
    }

    /// A uniform draw from the space.
    pub fn sample(&self, rng: &mut impl Rng) -> Action {
        match self {
            Self::Box { low, high } => Action::Continuous(
                low.iter().zip(high).map(|(l, h)| l + (h - l) * rng.random::<f32>()).collect(),
            ),
            discrete => Action::Discrete(
                discrete
                    .factors()
                    .unwrap_or_default()
                    .iter()
                    .map(|&n| rng.random_range(0..n.max(1)))
                    .collect(),
            ),
        }
    }

    /// The dataset row of `action`.
    pub fn to_values(action: &Action) -> Vec<f32> {
        match action {
            Action::Discrete(i) => i.iter().map(|&x| x as f32).collect(),
            Action::Continuous(v) => v.clone(),
        }
    }

    /// The action a dataset row (or a policy's output in environment units) stands for:
    /// discrete values are rounded to indices, continuous ones kept.
    pub fn from_values(&self, values: &[f32]) -> Result<Action, Error> {
        let action = match self {
            Self::Box { .. } => Action::Continuous(values.to_vec()),
            _ if values.iter().any(|v| !(v.is_finite() && *v >= -0.5)) => {
                Action::Continuous(values.to_vec())
            }
            _ => Action::Discrete(values.iter().map(|v| v.round() as usize).collect()),
        };
        if self.contains(&action) {
            Ok(action)
        } else {
            Err(Error::Values { space: self.clone(), values: values.to_vec() })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn space() -> ObservationSpace {
        ObservationSpace::new(vec![
            ObservationPart { name: "pose".into(), width: 3 },
            ObservationPart { name: "normal".into(), width: 4 },
            ObservationPart { name: "speed".into(), width: 1 },
        ])
        .unwrap()
    }

    #[test]
    fn views_select_hide_and_reduce_parts_by_name() {
        let s = space();
        assert_eq!(s.width(), 8);
        assert_eq!(s.range("normal").unwrap(), 3..7);
        let obs = [1.0, 2.0, 3.0, 0.5, -1.0, 3.0, 0.5, 9.0];
        let picks: Vec<PartPick> =
            ["speed", "normal:max", "pose:norm", "normal:sum", "normal:mean"]
                .iter()
                .map(|p| p.parse().unwrap())
                .collect();
        let view = s.view(&picks).unwrap_err();
        assert!(
            matches!(view, Error::DuplicatePart { .. }),
            "a part viewed twice is refused: {view}"
        );
        let picks: Vec<PartPick> =
            ["speed", "normal:max", "pose:norm"].iter().map(|p| p.parse().unwrap()).collect();
        let view = s.view(&picks).unwrap();
        let mut out = Vec::new();
        view.apply(&obs, &mut out).unwrap();
        assert_eq!(out, vec![9.0, 3.0, 14f32.sqrt()]);
        assert_eq!(view.space().names(), vec!["speed", "normal", "pose"]);
        assert_eq!(view.space().width(), 3);
        let hidden = s.view(&["pose".parse().unwrap()]).unwrap();
        out.clear();
        hidden.apply(&obs, &mut out).unwrap();
        assert_eq!(out, vec![1.0, 2.0, 3.0]);
        assert!(matches!(s.range("tactile"), Err(Error::NoPart { .. })));
        assert!(matches!("normal:median".parse::<PartPick>(), Err(Error::UnknownReduction { .. })));
        let values = |part: &str, start, end| PartPick {
            part: part.into(),
            values: Some((start, end)),
            reduce: None,
        };
        let tail = s.view(&[values("normal", 2, None), values("pose", 0, Some(1))]).unwrap();
        let mut some_values = Vec::new();
        tail.apply(&obs, &mut some_values).unwrap();
        assert_eq!(some_values, vec![3.0, 0.5, 1.0], "normal's last two values, then pose's first");
        let past = s.view(&[values("normal", 2, Some(5))]).unwrap_err();
        assert!(
            matches!(past, Error::PartValues { width: 4, .. })
                && past.to_string().starts_with("normal[2:5]"),
            "{past}"
        );
        assert!(matches!(
            hidden.apply(&obs[..3], &mut out),
            Err(Error::ObservationWidth { expected: 8, found: 3 })
        ));
        let mean = s.view(&["normal:mean".parse().unwrap()]).unwrap();
        out.clear();
        mean.apply(&obs, &mut out).unwrap();
        assert_eq!(out, vec![0.75]);
    }

    #[test]
    fn spaces_refuse_empty_and_duplicate_parts() {
        let p = |n: &str, w| ObservationPart { name: n.into(), width: w };
        assert!(matches!(ObservationSpace::new(vec![p("a", 0)]), Err(Error::EmptyPart { .. })));
        assert!(matches!(
            ObservationSpace::new(vec![p("a", 1), p("a", 2)]),
            Err(Error::DuplicatePart { .. })
        ));
    }

    #[test]
    fn factorised_actions_round_trip_through_dataset_rows() {
        let s = ActionSpace::Factorised { factors: vec![8, 5] };
        assert_eq!(s.width(), 2);
        let a = Action::Discrete(vec![7, 4]);
        assert!(s.contains(&a));
        assert!(!s.contains(&Action::Discrete(vec![8, 0])));
        assert!(!s.contains(&Action::Discrete(vec![1])));
        assert_eq!(s.from_values(&ActionSpace::to_values(&a)).unwrap(), a);
        assert!(matches!(s.from_values(&[8.0, 0.0]), Err(Error::Values { .. })));
        assert!(matches!(s.from_values(&[-3.0, 0.0]), Err(Error::Values { .. })));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        for _ in 0..100 {
            assert!(s.contains(&s.sample(&mut rng)));
        }
        let b = ActionSpace::Box { low: vec![-2.0], high: vec![2.0] };
        assert!(b.contains(&Action::Continuous(vec![1.5])));
        assert!(!b.contains(&Action::Continuous(vec![f32::NAN])));
        assert!(b.check("pendulum", &Action::Discrete(vec![0])).is_err());
        // The serialised form datasets record (and older datasets hold).
        let json = serde_json::to_string(&ActionSpace::Discrete { n: 2 }).unwrap();
        assert_eq!(json, r#"{"kind":"discrete","n":2}"#);
        assert_eq!(serde_json::to_string(&s).unwrap(), r#"{"kind":"factorised","factors":[8,5]}"#);
    }
}
