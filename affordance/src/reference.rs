//! Non-neural references for `cv`: how much of an exploration dataset the picture explains, and
//! how much the earlier explorations' touch adds. Both score a query's point by the outcomes of
//! the training explorations of the same action on objects whose silhouette has the same layout,
//! weighted by a Gaussian kernel (Nadaraya–Watson) on the point's offset from the silhouette's
//! centroid (of every layout for a shape that training lacks); the touch reference also weighs by where the earlier explorations' F/T and touch put
//! the centre of mass ([`physics::mass_cues`], the test bed's sensor model read backwards). A
//! network that learns from touch should land between the two, or above the touch one.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::exploration::{ActionType, Exploration, ObjectEpisode, SIDE};
use crate::synth::physics;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reference {
    /// The silhouette and the point only.
    KnnVision,
    /// And the centre of mass that the previous explorations' F/T and touch tell.
    KnnTouch,
}

impl Reference {
    pub const ALL: [Reference; 2] = [Self::KnnVision, Self::KnnTouch];

    pub fn name(self) -> &'static str {
        match self {
            Self::KnnVision => "knn-vision",
            Self::KnnTouch => "knn-touch",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Self::KnnVision => "kNN (vision)",
            Self::KnnTouch => "kNN (vision + touch)",
        }
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|r| r.name() == s)
    }
}

/// The kernel's widths: the point's offset (px) and the centre of mass's (px), and the weight of
/// the action's base rate against the neighbours' outcomes.
const POINT_SIGMA: f64 = 3.0;
const MASS_SIGMA: f64 = 4.0;
const PRIOR_WEIGHT: f64 = 0.5;
/// Sampled across the silhouette's bounding box, the layout's grid.
const LAYOUT_GRID: usize = 5;
/// A pixel is the object's when a channel differs from the table's colour by more than this.
const OBJECT_CONTRAST: i32 = 16;

/// A silhouette's bounding box (width, height in steps of 5 px) and grid occupancy bits.
pub type Layout = (usize, usize, u32);

/// What the picture tells: which pixels are the object, its layout and centroid.
#[derive(Clone, Debug)]
pub struct Silhouette {
    pub object: Vec<bool>,
    /// The bounding box in steps of 5 px and the occupancy of a grid across it: two objects share
    /// a layout when they are the same shape turned the same way.
    pub layout: Layout,
    pub centroid: [f64; 2],
}

impl Silhouette {
    /// Segments an RGB image against the table, whose colour is the median of the image's border.
    pub fn of(image: &[u8]) -> Self {
        let border: Vec<usize> = (0..SIDE)
            .flat_map(|i| [i, (SIDE - 1) * SIDE + i, i * SIDE, i * SIDE + SIDE - 1])
            .collect();
        let table: [i32; 3] = std::array::from_fn(|c| {
            let mut values: Vec<u8> = border.iter().map(|&p| image[p * 3 + c]).collect();
            values.sort_unstable();
            values[values.len() / 2] as i32
        });
        let object: Vec<bool> = (0..SIDE * SIDE)
            .map(|p| (0..3).any(|c| (image[p * 3 + c] as i32 - table[c]).abs() > OBJECT_CONTRAST))
            .collect();
        let pixels: Vec<(usize, usize)> =
            (0..SIDE * SIDE).filter(|&p| object[p]).map(|p| (p % SIDE, p / SIDE)).collect();
        if pixels.is_empty() {
            return Self { object, layout: (0, 0, 0), centroid: [SIDE as f64 / 2.0; 2] };
        }
        let (u0, u1) =
            (pixels.iter().map(|p| p.0).min().unwrap(), pixels.iter().map(|p| p.0).max().unwrap());
        let (v0, v1) =
            (pixels.iter().map(|p| p.1).min().unwrap(), pixels.iter().map(|p| p.1).max().unwrap());
        let (w, h) = (u1 - u0 + 1, v1 - v0 + 1);
        let mut bits = 0u32;
        for j in 0..LAYOUT_GRID {
            for i in 0..LAYOUT_GRID {
                let u = u0 + (2 * i + 1) * w / (2 * LAYOUT_GRID);
                let v = v0 + (2 * j + 1) * h / (2 * LAYOUT_GRID);
                if object[v * SIDE + u] {
                    bits |= 1 << (j * LAYOUT_GRID + i);
                }
            }
        }
        let n = pixels.len() as f64;
        let centroid = [
            pixels.iter().map(|p| p.0 as f64).sum::<f64>() / n,
            pixels.iter().map(|p| p.1 as f64).sum::<f64>() / n,
        ];
        Self { object, layout: ((w + 2) / 5, (h + 2) / 5, bits), centroid }
    }

    /// The pixels an affordance can be tried at: the object for grasps, the first object pixel
    /// of every row for pushes (along +x).
    fn candidates(&self, affordance: ActionType) -> Vec<usize> {
        match affordance {
            ActionType::Grasp => (0..SIDE * SIDE).filter(|&i| self.object[i]).collect(),
            _ => (0..SIDE)
                .filter_map(|v| (0..SIDE).map(|u| v * SIDE + u).find(|&i| self.object[i]))
                .collect(),
        }
    }
}

/// The mean of each coordinate of the centre of mass over the explorations that tell it,
/// relative to the centroid.
fn mass_offset<'a>(
    explorations: impl Iterator<Item = &'a Exploration>,
    centroid: [f64; 2],
) -> [Option<f64>; 2] {
    let mut sums = [(0.0, 0usize); 2];
    for x in explorations {
        for (s, cue) in sums.iter_mut().zip(physics::mass_cues(x)) {
            if let Some(c) = cue {
                *s = (s.0 + c, s.1 + 1);
            }
        }
    }
    std::array::from_fn(|k| (sums[k].1 > 0).then(|| sums[k].0 / sums[k].1 as f64 - centroid[k]))
}

/// A training exploration as the references see it.
struct Neighbour {
    offset: [f64; 2],
    mass: [Option<f64>; 2],
    success: f64,
}

/// A reference fitted to training episodes: their explorations grouped by action and layout.
pub struct Fitted {
    reference: Reference,
    groups: HashMap<(ActionType, Layout), Vec<Neighbour>>,
    base: [f64; 4],
}

impl Fitted {
    /// Every training exploration is a neighbour, its centre of mass told by all the other
    /// explorations of its episode.
    pub fn fit(episodes: &[&ObjectEpisode], reference: Reference) -> Self {
        let mut groups: HashMap<_, Vec<Neighbour>> = HashMap::new();
        let mut tried = [(0.0, 0.0); 4];
        for ep in episodes {
            for (i, x) in ep.explorations.iter().enumerate() {
                let s = Silhouette::of(&x.image);
                let others = ep.explorations.iter().enumerate().filter(|&(j, _)| j != i);
                let mass = mass_offset(others.map(|(_, x)| x), s.centroid);
                let success = if x.success { 1.0 } else { 0.0 };
                let t = &mut tried[x.action.index()];
                *t = (t.0 + success, t.1 + 1.0);
                groups.entry((x.action, s.layout)).or_default().push(Neighbour {
                    offset: [x.point[0] as f64 - s.centroid[0], x.point[1] as f64 - s.centroid[1]],
                    mass,
                    success,
                });
            }
        }
        let base = tried.map(|(s, n)| if n > 0.0 { s / n } else { 0.0 });
        Self { reference, groups, base }
    }

    /// The training explorations of `action` on objects of `layout`. An unseen shape (the unseen
    /// protocol) has none of its layout: those of every layout stand in, at the same offset from
    /// their centroids.
    fn neighbours(&self, action: ActionType, layout: Layout) -> Vec<&Neighbour> {
        match self.groups.get(&(action, layout)) {
            Some(group) => group.iter().collect(),
            None => {
                self.groups.iter().filter(|(k, _)| k.0 == action).flat_map(|(_, g)| g).collect()
            }
        }
    }

    /// The score of trying `action` at pixel (u, v) of an object with silhouette `s`, whose
    /// centre of mass the earlier explorations put at `mass` (relative to the centroid), from the
    /// action's `neighbours`.
    fn score(
        &self,
        action: ActionType,
        neighbours: &[&Neighbour],
        s: &Silhouette,
        mass: [Option<f64>; 2],
        u: f64,
        v: f64,
    ) -> f64 {
        let base = self.base[action.index()];
        let offset = [u - s.centroid[0], v - s.centroid[1]];
        let (mut weighted, mut weights) = (PRIOR_WEIGHT * base, PRIOR_WEIGHT);
        for n in neighbours {
            let d2 = (n.offset[0] - offset[0]).powi(2) + (n.offset[1] - offset[1]).powi(2);
            let mut exponent = d2 / (2.0 * POINT_SIGMA * POINT_SIGMA);
            if self.reference == Reference::KnnTouch {
                for (query, neighbour) in mass.iter().zip(&n.mass) {
                    if let (Some(a), Some(b)) = (query, neighbour) {
                        exponent += (a - b).powi(2) / (2.0 * MASS_SIGMA * MASS_SIGMA);
                    }
                }
            }
            let w = (-exponent).exp();
            weighted += w * n.success;
            weights += w;
        }
        weighted / weights
    }

    /// The affordance maps of each query of `episodes` with exactly `n` previous explorations,
    /// as [`crate::train::Trained::predict`] gives them: the score at every candidate pixel of
    /// each affordance and at the executed point, zero elsewhere.
    pub fn predict(&self, episodes: &[&ObjectEpisode], n: usize) -> Vec<(usize, usize, Vec<f32>)> {
        let mut out = Vec::new();
        for (e, ep) in episodes.iter().enumerate() {
            for q in n..ep.explorations.len() {
                let x = &ep.explorations[q];
                let s = Silhouette::of(&x.image);
                let mass = match self.reference {
                    Reference::KnnVision => [None, None],
                    Reference::KnnTouch => {
                        mass_offset(ep.explorations[q - n..q].iter(), s.centroid)
                    }
                };
                let neighbours = ActionType::ALL.map(|a| self.neighbours(a, s.layout));
                let score = |a: ActionType, u: usize, v: usize| {
                    self.score(a, &neighbours[a.index()], &s, mass, u as f64, v as f64) as f32
                };
                let mut maps = vec![0f32; 4 * SIDE * SIDE];
                for a in ActionType::ALL {
                    let plane = &mut maps[a.index() * SIDE * SIDE..(a.index() + 1) * SIDE * SIDE];
                    for i in s.candidates(a) {
                        plane[i] = score(a, i % SIDE, i / SIDE);
                    }
                }
                let (u, v) =
                    ((x.point[0] as usize).min(SIDE - 1), (x.point[1] as usize).min(SIDE - 1));
                maps[x.action.index() * SIDE * SIDE + v * SIDE + u] = score(x.action, u, v);
                out.push((e, q, maps));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{episode, SynthOptions};

    /// The silhouette segmented from the camera's noisy picture is the generator's object mask,
    /// and the three mass configurations of an instance share its layout.
    #[test]
    fn the_silhouette_is_the_objects_mask() {
        let opts = SynthOptions { objects: 10, explorations: 2, seed: 5 };
        for instance in 0..opts.objects {
            let eps: Vec<ObjectEpisode> = (0..3).map(|c| episode(&opts, instance, c)).collect();
            let layouts: Vec<_> =
                eps.iter().map(|e| Silhouette::of(&e.explorations[0].image).layout).collect();
            assert!(layouts.windows(2).all(|w| w[0] == w[1]), "{layouts:?}");
            for ep in &eps {
                let s = Silhouette::of(&ep.explorations[1].image);
                assert_eq!(s.object, ep.regions.as_ref().unwrap().object, "{}", ep.shape);
            }
        }
    }
}
