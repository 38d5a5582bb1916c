//! The test bed's objects: building blocks of unit cells (long stick, short stick, T, L, X), each
//! in three hidden mass configurations (extra mass in one hollow cell), seen from above in an
//! 88 × 88 image where the configurations look the same. 2 mm per pixel, 20 mm cells.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Image side in pixels (also the affordance map's).
pub const SIDE: usize = 88;
/// Millimetres per pixel.
pub const MM_PER_PX: f64 = 2.0;
/// Pixels per cell (20 mm).
pub const CELL_PX: usize = 10;
/// The mass of a plain cell and the extra mass hidden in one hollow cell, kg: heavy enough to
/// pull the centre of mass three quarters of the way to its cell, so that the configurations'
/// outcomes differ where the picture cannot tell them apart.
pub const CELL_KG: f64 = 0.025;
pub const EXTRA_KG: f64 = 0.400;

pub const SHAPES: [Shape; 5] = [Shape::LongStick, Shape::ShortStick, Shape::T, Shape::L, Shape::X];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    LongStick,
    ShortStick,
    T,
    L,
    X,
}

impl Shape {
    pub fn name(self) -> &'static str {
        match self {
            Self::LongStick => "long-stick",
            Self::ShortStick => "short-stick",
            Self::T => "T",
            Self::L => "L",
            Self::X => "X",
        }
    }

    /// Its cells as (column, row) before rotation.
    fn cells(self) -> &'static [(i32, i32)] {
        match self {
            Self::LongStick => &[(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)],
            Self::ShortStick => &[(0, 0), (1, 0), (2, 0)],
            Self::T => &[(0, 0), (1, 0), (2, 0), (1, 1), (1, 2)],
            Self::L => &[(0, 0), (0, 1), (0, 2), (1, 2)],
            Self::X => &[(1, 0), (0, 1), (1, 1), (2, 1), (1, 2)],
        }
    }

    /// The hollow cells (indices into `cells`) that configurations 0, 1, 2 fill with extra mass.
    fn hollow(self) -> [usize; 3] {
        match self {
            Self::LongStick => [0, 2, 4],
            Self::ShortStick => [0, 1, 2],
            Self::T => [0, 2, 4],
            Self::L => [0, 2, 3],
            Self::X => [1, 0, 3],
        }
    }

    /// The colour every instance of the shape is painted in (mass configurations look alike).
    fn colour(self) -> [u8; 3] {
        match self {
            Self::LongStick => [200, 120, 60],
            Self::ShortStick => [70, 140, 200],
            Self::T => [90, 170, 90],
            Self::L => [190, 180, 70],
            Self::X => [160, 90, 170],
        }
    }
}

/// One object on the table: a shape at a pose, with one mass configuration.
#[derive(Clone, Debug)]
pub struct Object {
    pub shape: Shape,
    pub config: usize,
    /// Its cells' top-left pixels after rotation and placement.
    pub cells: Vec<(usize, usize)>,
    /// Each cell's mass, kg.
    pub masses: Vec<f64>,
}

impl Object {
    /// `shape` in configuration `config`, rotated by a multiple of 90° and placed near the centre.
    pub fn place(shape: Shape, config: usize, rng: &mut ChaCha8Rng) -> Self {
        let turns = rng.random_range(0..4);
        let rotated: Vec<(i32, i32)> = shape
            .cells()
            .iter()
            .map(|&(c, r)| match turns {
                0 => (c, r),
                1 => (-r, c),
                2 => (-c, -r),
                _ => (r, -c),
            })
            .collect();
        let (c0, r0) = (
            rotated.iter().map(|p| p.0).min().unwrap_or(0),
            rotated.iter().map(|p| p.1).min().unwrap_or(0),
        );
        let (cols, rows) = (
            rotated.iter().map(|p| p.0 - c0).max().unwrap_or(0) as usize + 1,
            rotated.iter().map(|p| p.1 - r0).max().unwrap_or(0) as usize + 1,
        );
        // Centred on the table, as the robot sets objects down, within half a cell (the paper's
        // objects lie in a fixed workspace; a pose anywhere in the image would make the test
        // bed's few hundred labels per affordance a lesson in translation instead of in mass).
        let centred = |n: usize| (SIDE - n * CELL_PX) / 2;
        let jitter = CELL_PX as i64 / 2;
        let (x0, y0) = (
            (centred(cols) as i64 + rng.random_range(-jitter..=jitter)) as usize,
            (centred(rows) as i64 + rng.random_range(-jitter..=jitter)) as usize,
        );
        let cells = rotated
            .iter()
            .map(|&(c, r)| (x0 + (c - c0) as usize * CELL_PX, y0 + (r - r0) as usize * CELL_PX))
            .collect();
        let heavy = shape.hollow()[config];
        let masses =
            (0..rotated.len()).map(|i| CELL_KG + if i == heavy { EXTRA_KG } else { 0.0 }).collect();
        Self { shape, config, cells, masses }
    }

    pub fn mass(&self) -> f64 {
        self.masses.iter().sum()
    }

    /// Whether pixel (u, v) is on the object.
    pub fn covers(&self, u: usize, v: usize) -> bool {
        self.cells
            .iter()
            .any(|&(x, y)| (x..x + CELL_PX).contains(&u) && (y..y + CELL_PX).contains(&v))
    }

    /// The centre of mass in millimetres (x right, y down, as the image).
    pub fn com_mm(&self) -> (f64, f64) {
        let m = self.mass();
        let (mut x, mut y) = (0.0, 0.0);
        for (&(cx, cy), &mi) in self.cells.iter().zip(&self.masses) {
            x += mi * (cx as f64 + CELL_PX as f64 / 2.0) * MM_PER_PX;
            y += mi * (cy as f64 + CELL_PX as f64 / 2.0) * MM_PER_PX;
        }
        (x / m, y / m)
    }

    /// The mass-weighted mean distance of the cells from the centre of mass (mm): seed 003's
    /// objects slide on their cells, so this is the c = m_max / f_max of the pushing model.
    pub fn friction_radius_mm(&self) -> f64 {
        let (cx, cy) = self.com_mm();
        let m = self.mass();
        self.cells
            .iter()
            .zip(&self.masses)
            .map(|(&(x, y), &mi)| {
                let (px, py) = (
                    (x as f64 + CELL_PX as f64 / 2.0) * MM_PER_PX,
                    (y as f64 + CELL_PX as f64 / 2.0) * MM_PER_PX,
                );
                mi * ((px - cx).powi(2) + (py - cy).powi(2)).sqrt()
            })
            .sum::<f64>()
            / m
    }

    /// The top-down picture: the same for every mass configuration of a shape at a pose; `noise`
    /// is the camera's (one draw per exploration).
    pub fn render(&self, rng: &mut ChaCha8Rng, noise: f64) -> Vec<u8> {
        let colour = self.shape.colour();
        let mut img = vec![0u8; SIDE * SIDE * 3];
        for v in 0..SIDE {
            for u in 0..SIDE {
                let on = self.covers(u, v);
                let border = on
                    && self.cells.iter().any(|&(x, y)| {
                        (u == x || u + 1 == x + CELL_PX || v == y || v + 1 == y + CELL_PX)
                            && (x..x + CELL_PX).contains(&u)
                            && (y..y + CELL_PX).contains(&v)
                    });
                let base = if on { colour } else { [96, 96, 100] };
                for (k, &b) in base.iter().enumerate() {
                    let shade = if border { 0.75 } else { 1.0 };
                    let n: f64 = (rng.random::<f64>() - 0.5) * 2.0 * noise;
                    img[(v * SIDE + u) * 3 + k] = (b as f64 * shade + n).clamp(0.0, 255.0) as u8;
                }
            }
        }
        img
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn configurations_look_alike_and_move_the_centre_of_mass() {
        let mut renders = Vec::new();
        let mut coms = Vec::new();
        for config in 0..3 {
            let obj = Object::place(Shape::LongStick, config, &mut ChaCha8Rng::seed_from_u64(4));
            renders.push(obj.render(&mut ChaCha8Rng::seed_from_u64(9), 0.0));
            coms.push(obj.com_mm());
            assert!((obj.mass() - (5.0 * CELL_KG + EXTRA_KG)).abs() < 1e-12);
        }
        assert!(renders.windows(2).all(|w| w[0] == w[1]), "the hidden mass does not show");
        let spread = coms.iter().map(|c| c.0 + c.1).fold(f64::NEG_INFINITY, f64::max)
            - coms.iter().map(|c| c.0 + c.1).fold(f64::INFINITY, f64::min);
        assert!(spread > 20.0, "the end configurations move the centre of mass by cells: {coms:?}");
    }

    #[test]
    fn every_shape_fits_the_image_with_a_margin() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        for shape in SHAPES {
            for _ in 0..20 {
                let o = Object::place(shape, 1, &mut rng);
                assert!(
                    o.cells.iter().all(|&(x, y)| x >= CELL_PX
                        && y >= CELL_PX
                        && x + 2 * CELL_PX <= SIDE
                        && y + 2 * CELL_PX <= SIDE),
                    "{shape:?}: {:?}",
                    o.cells
                );
            }
        }
    }
}
