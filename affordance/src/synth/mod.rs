//! `taxel affordance synth`: a test bed of seed 003's setting, not a claim about real objects.
//! Building-block objects (five shapes) each in three mass configurations that look the same;
//! every episode explores one object in one configuration with grasps and pushes whose outcomes,
//! touch and F/T come from quasi-static physics ([`physics`]). Deterministic for a seed: every
//! episode draws from its own stream, so episodes are generated in parallel.

pub mod physics;
pub mod world;

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use taxel_datasets::Written;

use crate::exploration::{self, ActionType, Exploration, ObjectEpisode, Regions};
use crate::Error;
use world::{Object, SHAPES, SIDE};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SynthOptions {
    /// Object instances (shapes in turn, each at its own pose); each gives three episodes.
    pub objects: usize,
    /// Explorations per episode.
    pub explorations: usize,
    pub seed: u64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self { objects: 30, explorations: 12, seed: 0 }
    }
}

/// A stream of its own for every (instance, configuration, purpose).
fn stream(seed: u64, instance: usize, config: usize, purpose: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((instance as u64) << 8 | (config as u64) << 4 | purpose) + 1);
    rng
}

/// Instance `instance` (its shape and pose) in configuration `config`, with its episode's sensor
/// offsets and the stream its explorations draw from next.
pub fn instance(
    opts: &SynthOptions,
    instance: usize,
    config: usize,
) -> (Object, Vec<f32>, ChaCha8Rng) {
    let shape = SHAPES[instance % SHAPES.len()];
    // The pose is the instance's: its three configurations lie where the others do.
    let obj = Object::place(shape, config, &mut stream(opts.seed, instance, 0, 0));
    let mut rng = stream(opts.seed, instance, config, 1);
    let offsets = physics::sensor_offsets(&mut rng);
    (obj, offsets, rng)
}

/// The options a dataset of `synth` was made with (from its provenance).
pub fn options_of(ds: &taxel_datasets::Dataset) -> Option<SynthOptions> {
    serde_json::from_value(ds.provenance()?.get("synth")?.get("options")?.clone()).ok()
}

/// One episode: instance `instance` in configuration `config`.
pub fn episode(opts: &SynthOptions, instance: usize, config: usize) -> ObjectEpisode {
    let (obj, offsets, mut rng) = self::instance(opts, instance, config);
    let shape = obj.shape;
    let pixels: Vec<(usize, usize)> =
        (0..SIDE * SIDE).map(|i| (i % SIDE, i / SIDE)).filter(|&(u, v)| obj.covers(u, v)).collect();
    let rows: Vec<usize> =
        (0..SIDE).filter(|&v| physics::push_contact(&obj, v).is_some()).collect();
    let mut explorations = Vec::with_capacity(opts.explorations);
    for _ in 0..opts.explorations {
        let image = obj.render(&mut rng, 6.0);
        let action = ActionType::ALL[rng.random_range(0..4)];
        let (point, outcome) = match action {
            ActionType::Grasp => {
                let (u, v) = pixels[rng.random_range(0..pixels.len())];
                ([u as f32, v as f32], physics::grasp(&obj, u, v, &offsets, &mut rng))
            }
            push => {
                let v = rows[rng.random_range(0..rows.len())];
                let u = physics::push_contact(&obj, v).expect("a row of the object");
                ([u as f32, v as f32], physics::push(&obj, v, push, &offsets, &mut rng))
            }
        };
        let [r0, r1, r2] = &outcome.readings;
        // The temporal difference of three successive readings, as taxel_features::temporal
        // defines it: (now − before, before − the one before).
        let tactile = r2
            .iter()
            .zip(r1)
            .map(|(a, b)| a - b)
            .chain(r1.iter().zip(r0).map(|(a, b)| a - b))
            .collect();
        explorations.push(Exploration {
            image,
            point,
            action,
            tactile,
            ft: outcome.ft,
            success: outcome.success,
            why: outcome.why,
        });
    }
    let regions = Regions {
        object: (0..SIDE * SIDE).map(|i| obj.covers(i % SIDE, i / SIDE)).collect(),
        affordances: ActionType::ALL.map(|a| physics::region(&obj, a)),
    };
    ObjectEpisode {
        object_id: instance as i64,
        shape: shape.name().to_owned(),
        config: config as i64,
        explorations,
        regions: Some(regions),
    }
}

/// Every episode of the test bed, in (instance, configuration) order.
pub fn generate(opts: &SynthOptions) -> Vec<ObjectEpisode> {
    (0..opts.objects * 3).into_par_iter().map(|k| episode(opts, k / 3, k % 3)).collect()
}

#[derive(Debug, Serialize)]
pub struct Synthesised {
    pub written: Written,
    pub options: SynthOptions,
    /// Per action type: (explorations, successes).
    pub base_rates: Vec<(String, usize, usize)>,
}

pub fn synth(out: &Path, opts: &SynthOptions) -> Result<Synthesised, Error> {
    let episodes = generate(opts);
    let base_rates: Vec<(String, usize, usize)> = ActionType::ALL
        .iter()
        .map(|&a| {
            let tried: Vec<&Exploration> =
                episodes.iter().flat_map(|e| &e.explorations).filter(|x| x.action == a).collect();
            (a.name().to_owned(), tried.len(), tried.iter().filter(|x| x.success).count())
        })
        .collect();
    let provenance = vec![(
        "synth",
        serde_json::json!({"generator": "taxel affordance synth (seed 003's setting, quasi-static physics)", "options": opts, "base_rates": base_rates}),
    )];
    let written = exploration::write(
        out,
        &episodes,
        &format!("taxel affordance synth, seed {}", opts.seed),
        provenance,
    )?;
    Ok(Synthesised { written, options: opts.clone(), base_rates })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generation_is_deterministic_and_parallel_safe() {
        let opts = SynthOptions { objects: 5, explorations: 6, seed: 7 };
        let (a, b) = (generate(&opts), generate(&opts));
        assert_eq!(a, b);
        assert_eq!(a.len(), 15);
        assert_ne!(generate(&SynthOptions { seed: 8, ..opts.clone() }), a);
        // The three configurations of an instance look alike (up to camera noise) and have
        // different ground truth.
        let mean_diff = |x: &[u8], y: &[u8]| {
            x.iter().zip(y).map(|(p, q)| (*p as f64 - *q as f64).abs()).sum::<f64>()
                / x.len() as f64
        };
        assert!(mean_diff(&a[0].explorations[0].image, &a[1].explorations[0].image) < 6.0);
        let (r0, r2) = (a[0].regions.as_ref().unwrap(), a[2].regions.as_ref().unwrap());
        assert_eq!(r0.object, r2.object);
        assert_ne!(r0.affordances[0], r2.affordances[0]);
        assert!(a
            .iter()
            .flat_map(|e| &e.explorations)
            .all(|x| x.tactile.len() == exploration::TACTILE && !x.why.is_empty()));
    }
}
