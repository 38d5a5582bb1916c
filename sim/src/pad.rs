//! The XELA uSPa44-like pad: 4×4 taxels, each read as (shear x, shear y, normal) in the pad's
//! frame, as the XELA driver streams them (row-major, taxel k = row·4 + col, 48 values).
//!
//! A rigid pad on a rigid object touches at a few points, so each taxel is its own small, soft
//! dome (a sphere geom, as the uSkin's taxels are domes under the skin): the force on taxel k is the sum of MuJoCo's contact forces (`mj_contactForce`) on
//! that geom, rotated from each contact's frame into the pad's. The pad frame: z is the pad's
//! outward normal, x runs along a row (columns 0…3), y along a column (rows 0…3); a positive
//! normal reading is compression.

use mujoco_rs::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

pub const ROWS: usize = 4;
pub const COLS: usize = 4;
pub const TAXELS: usize = ROWS * COLS;
/// Values per sample: (x, y, z) per taxel.
pub const WIDTH: usize = 3 * TAXELS;
/// Centre-to-centre distance of neighbouring taxels (uSPa44: 4.7 mm).
pub const PITCH_M: f64 = 0.0047;
/// Radius of a taxel's dome; its top is the pad's contact face.
pub const TAXEL_RADIUS_M: f64 = 0.002;

/// The taxel geoms of a pad body, as MJCF: the pad's normal is the body's +z axis, taxel k at
/// (x, y) = ((col − 1.5)·pitch, (row − 1.5)·pitch), its dome's top at z = radius. Soft contacts (a 10 ms time constant) let
/// several taxels share a load, as the elastomer of the real pad does.
pub fn taxel_geoms(prefix: &str) -> String {
    let mut xml = String::new();
    for k in 0..TAXELS {
        let (row, col) = (k / COLS, k % COLS);
        let x = (col as f64 - 1.5) * PITCH_M;
        let y = (row as f64 - 1.5) * PITCH_M;
        xml.push_str(&format!(
            "<geom name=\"{prefix}{k}\" class=\"taxel\" type=\"sphere\" pos=\"{x:.5} {y:.5} 0\" size=\"{TAXEL_RADIUS_M}\"/>\n"
        ));
    }
    xml
}

/// The `<default class="taxel">` every pad needs: friction of a silicone skin, soft contact.
pub const TAXEL_DEFAULT: &str = "<default class=\"taxel\"><geom friction=\"0.6 0.005 0.0001\" solref=\"0.01 1\" solimp=\"0.9 0.95 0.001\" rgba=\"0.9 0.9 0.2 1\" condim=\"3\"/></default>";

/// Reads one pad of a compiled model.
#[derive(Clone, Debug)]
pub struct Pad {
    body: usize,
    /// Geom id → taxel index (None for geoms of other bodies).
    taxel_of_geom: Vec<Option<usize>>,
}

impl Pad {
    /// The pad whose body is `body` and whose taxel geoms are named `prefix`0…15.
    pub fn find(model: &MjModel, body: &str, prefix: &str) -> Option<Self> {
        let body = model.name_to_id(MjtObjBase::mjOBJ_BODY, body)?;
        let mut taxel_of_geom = vec![None; model.ffi().ngeom as usize];
        for k in 0..TAXELS {
            taxel_of_geom[model.name_to_id(MjtObjBase::mjOBJ_GEOM, &format!("{prefix}{k}"))?] =
                Some(k);
        }
        Some(Self { body, taxel_of_geom })
    }

    /// The 48 noise-free readings (N) of the current state: per taxel the force the touching
    /// bodies exert on it, in the pad frame, normal as compression.
    pub fn read<M: mujoco_rs::wrappers::mj_model::traits::ModelType>(
        &self,
        data: &MjData<M>,
    ) -> [f64; WIDTH] {
        let mut out = [0.0; WIDTH];
        let r = data.xmat()[self.body];
        for (i, c) in data.contact().iter().enumerate() {
            let (g1, g2) = (c.geom[0], c.geom[1]);
            let taxel = |g: i32| {
                usize::try_from(g).ok().and_then(|g| self.taxel_of_geom.get(g).copied().flatten())
            };
            // mj_contactForce gives the force of geom1 on geom2 in the contact frame (rows of
            // `frame`: normal from geom1 to geom2, then two tangents).
            let (k, sign) = match (taxel(g1), taxel(g2)) {
                (_, Some(k)) => (k, 1.0),
                (Some(k), None) => (k, -1.0),
                (None, None) => continue,
            };
            let f = data.contact_force(i);
            let fr = &c.frame;
            let world =
                [0, 1, 2].map(|a| sign * (f[0] * fr[a] + f[1] * fr[3 + a] + f[2] * fr[6 + a]));
            // World → pad: the columns of the body's rotation matrix are its axes.
            let along =
                |axis: usize| world[0] * r[axis] + world[1] * r[3 + axis] + world[2] * r[6 + axis];
            out[3 * k] += along(0);
            out[3 * k + 1] += along(1);
            out[3 * k + 2] -= along(2);
        }
        out
    }
}

/// XELA-like imperfections: a per-episode offset on every channel (the drift a re-calibration
/// leaves) and white noise on every sample; the normal channels of untouched taxels stay near 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Standard deviation of the per-episode offsets (N).
    pub offset_sd: f64,
    /// Standard deviation of the per-sample noise (N).
    pub sample_sd: f64,
}

impl Default for Noise {
    /// 0.01 N offsets, 0.005 N per sample: a calibrated uSPa44's resolution is about 0.01 N.
    fn default() -> Self {
        Self { offset_sd: 0.01, sample_sd: 0.005 }
    }
}

impl Noise {
    pub const NONE: Noise = Noise { offset_sd: 0.0, sample_sd: 0.0 };

    pub fn offsets(&self, rng: &mut ChaCha8Rng) -> [f64; WIDTH] {
        std::array::from_fn(|_| self.offset_sd * normal(rng))
    }

    /// Adds the episode's offsets and fresh noise to a reading.
    pub fn apply(&self, reading: &mut [f64; WIDTH], offsets: &[f64; WIDTH], rng: &mut ChaCha8Rng) {
        for (v, o) in reading.iter_mut().zip(offsets) {
            *v += o + self.sample_sd * normal(rng);
        }
    }
}

/// A standard normal draw (Box–Muller), so that the noise depends on the seed alone.
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = 1.0 - rng.random::<f64>();
    let v: f64 = rng.random::<f64>();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pad facing up with a box of mass m resting on it: a known load. `offset` shifts the box
    /// along the pad's x by whole columns.
    fn loaded(mass: f64, half: (f64, f64), offset_x: f64) -> [f64; WIDTH] {
        let xml = format!(
            "<mujoco><option timestep=\"0.002\"/><default>{TAXEL_DEFAULT}</default><worldbody>\
             <body name=\"pad\" pos=\"0 0 0.1\">{}</body>\
             <body pos=\"{offset_x} 0 {z}\"><freejoint/><geom type=\"box\" size=\"{} {} 0.005\" mass=\"{mass}\" friction=\"0.5 0.005 0.0001\"/></body>\
             </worldbody></mujoco>",
            taxel_geoms("t"),
            half.0,
            half.1,
            z = 0.1 + TAXEL_RADIUS_M + 0.005 + 0.0005,
        );
        let model = MjModel::from_xml_string(&xml).unwrap();
        let mut data = MjData::new(&model);
        for _ in 0..1500 {
            data.step();
        }
        data.forward();
        Pad::find(&model, "pad", "t").unwrap().read(&data)
    }

    #[test]
    fn a_resting_box_loads_every_taxel_with_its_share_of_its_weight() {
        let (m, g) = (0.2, 9.81);
        let r = loaded(m, (0.012, 0.012), 0.0);
        let normals: Vec<f64> = (0..TAXELS).map(|k| r[3 * k + 2]).collect();
        let total: f64 = normals.iter().sum();
        assert!((total - m * g).abs() < 1e-3 * m * g, "Σ f_n = {total} N, m g = {} N", m * g);
        // A flat box centred on the pad and covering it loads all 16 taxels alike.
        for (k, f) in normals.iter().enumerate() {
            assert!(
                (f - m * g / 16.0).abs() < 0.02 * m * g / 16.0,
                "taxel {k}: {f} N of {}",
                m * g / 16.0
            );
        }
        let shear: f64 = (0..TAXELS).map(|k| r[3 * k].abs() + r[3 * k + 1].abs()).sum();
        assert!(shear < 1e-3, "a box at rest pulls no taxel sideways: {shear}");
    }

    #[test]
    fn a_box_over_two_columns_loads_only_those() {
        let (m, g) = (0.1, 9.81);
        // Half-width of one pitch, shifted by one pitch: it covers columns 2 and 3 only.
        let r = loaded(m, (PITCH_M * 0.9, 0.012), PITCH_M);
        for k in 0..TAXELS {
            let f = r[3 * k + 2];
            if k % COLS >= 2 {
                assert!(
                    (f - m * g / 8.0).abs() < 0.05 * m * g / 8.0,
                    "taxel {k}: {f} N of {}",
                    m * g / 8.0
                );
            } else {
                assert!(f.abs() < 1e-9, "taxel {k} is not under the box: {f} N");
            }
        }
    }
}
