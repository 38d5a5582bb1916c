//! Outcomes and sensations of the test bed's explorations, from quasi-static physics.
//!
//! Grasp: a parallel gripper closes along the image's y axis at (u, v). It fits when the object's
//! run of material through the point is no wider than its opening; lifted, the object stays put
//! when the gravity torque about the grasp axis, m g (x_com − x), stays within the torsional
//! friction of the two finger pads, 2 μ F_grip r_eff. Each pad (4 × 4 taxels, (x, y, z) each,
//! z normal) feels the grip as normal force, the weight as shear along its y (vertical), and the
//! torque as a rotational shear field around its centre (capped at the friction limit when the
//! object slips); the F/T sensor feels the net wrench, its torque as noisy as such sensors are.
//!
//! Push: the closed gripper pushes along +x at row v, its pad on the object's left face. With a
//! sticking contact and the ellipsoidal limit surface (Lynch 1992), a push of δ moves the centre
//! of mass by |v| δ and turns the object by ω δ, where for the contact r = (x, y) relative to the
//! centre of mass and c the friction radius, v = ((c² + x²), x y) / (c² + x² + y²) and
//! ω = (x v_y − y v_x) / c². Over a 10 mm push: translational when the turn stays under 10°; CW or
//! CCW rotational (seed
//! 003, III-A): it turns more while the centre of mass moves less than κ δ. The pad feels the push
//! force with its pressure shifted towards the centre of mass and the sideways drag; the F/T the
//! force only (its torque is the tool's lever, the same wherever the centre of mass is).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::world::{Object, CELL_PX, MM_PER_PX, SIDE};
use crate::exploration::{ActionType, Exploration};

const G: f64 = 9.81;
/// Grip force (N, firm enough for the heavy configurations that grasps hold about as often as
/// the paper's), pad friction, effective torsional radius of a pad (m), gripper opening (mm).
const GRIP_N: f64 = 14.0;
const PAD_MU: f64 = 0.6;
const PAD_RADIUS_M: f64 = 0.004;
const OPENING_MM: f64 = 45.0;
/// Taxel pitch (mm) of a 4 × 4 pad.
const PITCH_MM: f64 = 4.0;
/// Table friction under the object, push length (mm), turn under which a push translates (rad),
/// and κ: the largest CoM travel per push length of a rotational push.
const TABLE_MU: f64 = 0.4;
const PUSH_MM: f64 = 10.0;
const TRANSLATE_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;
const KAPPA: f64 = 0.5;
/// Sensor noise: per-taxel offsets and noise (N), F/T force (N) and torque (N m).
const TAXEL_OFFSET_N: f64 = 0.05;
const TAXEL_NOISE_N: f64 = 0.01;
const FT_FORCE_NOISE_N: f64 = 0.3;
const FT_TORQUE_NOISE_NM: f64 = 0.02;
/// The pushing pad's pressure model: it leans fully (by `LEAN_GAIN` at its outer taxels) when the
/// centre of mass lies `LEAN_SPAN_MM` or more above or below the pad's centre; on first touch the
/// pad feels `TOUCH_SHARE` of the push force.
const LEAN_SPAN_MM: f64 = 2.0 * CELL_PX as f64 * MM_PER_PX;
const LEAN_GAIN: f64 = 0.8;
const TOUCH_SHARE: f64 = 0.1;

/// Values of one reading of both pads: 2 × 16 taxels × (x, y, z).
pub const PADS: usize = 96;

/// What one exploration gave.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub success: bool,
    pub why: String,
    /// Three successive readings of both pads (before contact, in contact, acting).
    pub readings: [Vec<f32>; 3],
    /// Force (x, y, z) and torque (x, y, z) at the wrist while acting.
    pub ft: [f32; 6],
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The pads' fixed offsets (one sensor pair per episode) with a reading's noise on top.
fn reading(offsets: &[f32], rng: &mut ChaCha8Rng) -> Vec<f32> {
    offsets.iter().map(|&o| o + (TAXEL_NOISE_N * gauss(rng)) as f32).collect()
}

pub fn sensor_offsets(rng: &mut ChaCha8Rng) -> Vec<f32> {
    (0..PADS).map(|_| (TAXEL_OFFSET_N * gauss(rng)) as f32).collect()
}

/// The vertical run of object pixels through (u, v): its top and bottom rows.
fn vertical_run(obj: &Object, u: usize, v: usize) -> Option<(usize, usize)> {
    if !obj.covers(u, v) {
        return None;
    }
    let (mut top, mut bottom) = (v, v);
    while top > 0 && obj.covers(u, top - 1) {
        top -= 1;
    }
    while bottom + 1 < SIDE && obj.covers(u, bottom + 1) {
        bottom += 1;
    }
    Some((top, bottom))
}

/// The pad's taxel offsets from its centre (mm), row-major: 4 × 4 at `PITCH_MM`.
fn taxels() -> impl Iterator<Item = (f64, f64)> {
    (0..4).flat_map(|r| {
        (0..4).map(move |c| ((c as f64 - 1.5) * PITCH_MM, (r as f64 - 1.5) * PITCH_MM))
    })
}

/// The grasp at (u, v): whether it holds, and what the pads and the F/T feel.
pub fn grasp(obj: &Object, u: usize, v: usize, offsets: &[f32], rng: &mut ChaCha8Rng) -> Outcome {
    let before = reading(offsets, rng);
    let Some((top, bottom)) = vertical_run(obj, u, v) else {
        let quiet = [before.clone(), reading(offsets, rng), reading(offsets, rng)];
        return Outcome {
            success: false,
            why: "missed: no object under the gripper".into(),
            readings: quiet,
            ft: noisy_ft([0.0; 6], rng),
        };
    };
    let width_mm = (bottom - top + 1) as f64 * MM_PER_PX;
    if width_mm > OPENING_MM {
        let quiet = [before.clone(), reading(offsets, rng), reading(offsets, rng)];
        return Outcome { success: false, why: format!("does not fit: {width_mm:.0} mm between the fingers, the gripper opens {OPENING_MM:.0} mm"), readings: quiet, ft: noisy_ft([0.0; 6], rng) };
    }
    let m = obj.mass();
    let (com_x, _) = obj.com_mm();
    let x = (u as f64 + 0.5) * MM_PER_PX;
    let torque = m * G * (com_x - x) / 1000.0;
    let limit = 2.0 * PAD_MU * GRIP_N * PAD_RADIUS_M;
    let holds = torque.abs() <= limit;
    // Taxels in contact: those over material along x at the contact rows (the pads face ±y).
    let contact = |row: usize| -> Vec<bool> {
        taxels().map(|(dx, _)| obj.covers(((x + dx) / MM_PER_PX) as usize, row)).collect()
    };
    let pads = [contact(top), contact(bottom)];
    let n_contact = pads.iter().flatten().filter(|&&c| c).count().max(1) as f64;
    let (mut gripped, mut lifted) = (reading(offsets, rng), reading(offsets, rng));
    let r2: f64 = taxels().map(|(dx, dz)| dx * dx + dz * dz).sum::<f64>() / 1e6;
    let resisted = torque.clamp(-limit, limit);
    for (p, pad) in pads.iter().enumerate() {
        // The two pads face each other: their x axes point opposite ways.
        let mirror = if p == 0 { 1.0 } else { -1.0 };
        for (t, ((dx, dz), &on)) in taxels().zip(pad).enumerate() {
            if !on {
                continue;
            }
            let normal = GRIP_N * 2.0 / n_contact;
            let weight_shear = m * G / n_contact;
            // The torque each pad resists, spread over its taxels as a rotation field.
            let (sx, sz) = (-dz / 1000.0 * resisted / 2.0 / r2, dx / 1000.0 * resisted / 2.0 / r2);
            let cap = PAD_MU * normal;
            let k = (p * 16 + t) * 3;
            gripped[k + 2] += normal as f32;
            lifted[k] += (mirror * sx.clamp(-cap, cap)) as f32;
            lifted[k + 1] += ((weight_shear + sz).clamp(-cap, cap)) as f32;
            lifted[k + 2] += normal as f32;
        }
    }
    let why = if holds {
        format!(
            "stable: gravity torque {:.4} N m within the pads' friction limit {limit:.4} N m",
            torque.abs()
        )
    } else {
        format!(
            "slipped: gravity torque {:.4} N m above the pads' friction limit {limit:.4} N m",
            torque.abs()
        )
    };
    Outcome {
        success: holds,
        why,
        readings: [before, gripped, lifted],
        ft: noisy_ft([0.0, 0.0, (m * G) as f32, 0.0, torque as f32, 0.0], rng),
    }
}

fn noisy_ft(ft: [f32; 6], rng: &mut ChaCha8Rng) -> [f32; 6] {
    let mut out = ft;
    for (i, v) in out.iter_mut().enumerate() {
        let s = if i < 3 { FT_FORCE_NOISE_N } else { FT_TORQUE_NOISE_NM };
        *v += (s * gauss(rng)) as f32;
    }
    out
}

/// The left face the pusher meets at row v: the first object pixel from the left.
pub fn push_contact(obj: &Object, v: usize) -> Option<usize> {
    (0..SIDE).find(|&u| obj.covers(u, v))
}

/// What a push along +x at row v does: the push type it turns out to be (none when it both turns
/// and travels), with the CoM travel (mm) and the turn (rad, positive clockwise as the camera
/// sees it) over the push length.
pub fn push_result(obj: &Object, v: usize) -> Option<(Option<ActionType>, f64, f64)> {
    let u = push_contact(obj, v)?;
    let (cx, cy) = obj.com_mm();
    let (x, y) = ((u as f64) * MM_PER_PX - cx, (v as f64 + 0.5) * MM_PER_PX - cy);
    let c = obj.friction_radius_mm();
    let d = c * c + x * x + y * y;
    let (vx, vy) = ((c * c + x * x) / d, x * y / d);
    // Image axes point right and down: a positive ω turns clockwise on the screen.
    let omega = (x * vy - y * vx) / (c * c);
    let (travel, turn) = ((vx * vx + vy * vy).sqrt() * PUSH_MM, omega * PUSH_MM);
    let kind = if turn.abs() < TRANSLATE_RAD {
        Some(ActionType::PushTranslate)
    } else if travel <= KAPPA * PUSH_MM {
        Some(if turn > 0.0 { ActionType::PushCw } else { ActionType::PushCcw })
    } else {
        None
    };
    Some((kind, travel, turn))
}

/// The push of type `tried` at row v: success when the push does what was tried.
pub fn push(
    obj: &Object,
    v: usize,
    tried: ActionType,
    offsets: &[f32],
    rng: &mut ChaCha8Rng,
) -> Outcome {
    let before = reading(offsets, rng);
    let Some((kind, travel, turn)) = push_result(obj, v) else {
        let quiet = [before.clone(), reading(offsets, rng), reading(offsets, rng)];
        return Outcome {
            success: false,
            why: "missed: nothing at this row to push".into(),
            readings: quiet,
            ft: noisy_ft([0.0; 6], rng),
        };
    };
    let m = obj.mass();
    let (_, cy) = obj.com_mm();
    let force = TABLE_MU * m * G;
    // The pad (taxel rows along the world's y) on the left face; pressure leans towards the CoM.
    let centre_y = (v as f64 + 0.5) * MM_PER_PX;
    let lean = ((cy - centre_y) / LEAN_SPAN_MM).clamp(-1.0, 1.0);
    let u = push_contact(obj, v).expect("push_result found it");
    let on: Vec<bool> =
        taxels().map(|(dy, _)| obj.covers(u, ((centre_y + dy) / MM_PER_PX) as usize)).collect();
    let n = on.iter().filter(|&&c| c).count().max(1) as f64;
    let (mut touching, mut pushing) = (reading(offsets, rng), reading(offsets, rng));
    let drag = turn.signum() * (turn.abs() / 0.5).min(1.0);
    for (t, ((dy, _), &c)) in taxels().zip(&on).enumerate() {
        if !c {
            continue;
        }
        let p = force / n * (1.0 + LEAN_GAIN * lean * dy / (1.5 * PITCH_MM));
        let k = t * 3;
        touching[k + 2] += (TOUCH_SHARE * force / n) as f32;
        pushing[k] += (PAD_MU * p * drag * 0.5) as f32;
        pushing[k + 2] += p as f32;
    }
    let success = kind == Some(tried);
    let what = match kind {
        Some(ActionType::PushTranslate) => "translated",
        Some(ActionType::PushCw) => "turned clockwise",
        Some(ActionType::PushCcw) => "turned counter-clockwise",
        _ => "turned and slid",
    };
    let why = format!(
        "{}: the object {what} (CoM moved {travel:.1} mm, turned {:.1}°) where a {} was tried",
        if success { "success" } else { "failure" },
        turn.to_degrees(),
        tried.name()
    );
    Outcome {
        success,
        why,
        readings: [before, touching, pushing],
        ft: noisy_ft([force as f32, (force * drag * 0.2) as f32, 0.0, 0.0, 0.0, 0.0], rng),
    }
}

/// Where an exploration's F/T and touch place the centre of mass, in image pixels (u, v), read
/// back through the sensor model above: a lifted grasp's lever (the torque about the grasp axis
/// over the weight) gives u, a push's pressure gradient across the pad (its lean towards the
/// centre of mass) gives v. `None` for what an exploration does not tell: a miss, a grasp that
/// does not fit, a push's u and a grasp's v.
pub fn mass_cues(x: &Exploration) -> [Option<f64>; 2] {
    match x.action {
        ActionType::Grasp => {
            let (weight, torque) = (x.ft[2] as f64, x.ft[4] as f64);
            // Lifted, the weight stands far above the F/T's noise; a gripper that did not lift
            // reads about zero.
            if weight < 4.0 * FT_FORCE_NOISE_N {
                return [None, None];
            }
            let lever_mm = 1000.0 * torque / weight;
            [Some(x.point[0] as f64 + lever_mm / MM_PER_PX), None]
        }
        _ => {
            // The pushing pad's normal force less what it felt on touching, averaged over each
            // column of taxels (one offset along y each).
            let acting = &x.tactile[..PADS];
            let mut columns = [(0.0f64, 0.0f64); 4];
            for (t, (dy, _)) in taxels().enumerate() {
                columns[t % 4].0 = dy;
                columns[t % 4].1 += acting[t * 3 + 2] as f64 / 4.0;
            }
            let strongest = columns.iter().map(|c| c.1).fold(0.0, f64::max);
            if strongest < 3.0 * TAXEL_NOISE_N {
                return [None, None];
            }
            // The columns off the object read noise only; the others follow z = a + b dy.
            let on: Vec<(f64, f64)> =
                columns.into_iter().filter(|c| c.1 > 0.25 * strongest).collect();
            if on.len() < 2 {
                return [None, None];
            }
            let k = on.len() as f64;
            let (mean_dy, mean_z) =
                (on.iter().map(|c| c.0).sum::<f64>() / k, on.iter().map(|c| c.1).sum::<f64>() / k);
            let b = on.iter().map(|c| (c.0 - mean_dy) * (c.1 - mean_z)).sum::<f64>()
                / on.iter().map(|c| (c.0 - mean_dy).powi(2)).sum::<f64>();
            let a = mean_z - b * mean_dy;
            let lean = b / a * (1.0 - TOUCH_SHARE) * 1.5 * PITCH_MM / LEAN_GAIN;
            [None, Some(x.point[1] as f64 + lean.clamp(-1.0, 1.0) * LEAN_SPAN_MM / MM_PER_PX)]
        }
    }
}

/// The ground-truth region of one affordance: the pixels where it succeeds (grasps anywhere on
/// the object; pushes on the left faces they meet).
pub fn region(obj: &Object, affordance: ActionType) -> Vec<bool> {
    let mut map = vec![false; SIDE * SIDE];
    match affordance {
        ActionType::Grasp => {
            let (com_x, _) = obj.com_mm();
            let limit_mm = 2.0 * PAD_MU * GRIP_N * PAD_RADIUS_M / (obj.mass() * G) * 1000.0;
            for v in 0..SIDE {
                for u in 0..SIDE {
                    let fits = vertical_run(obj, u, v)
                        .is_some_and(|(t, b)| (b - t + 1) as f64 * MM_PER_PX <= OPENING_MM);
                    map[v * SIDE + u] =
                        fits && (com_x - (u as f64 + 0.5) * MM_PER_PX).abs() <= limit_mm;
                }
            }
        }
        push => {
            for v in 0..SIDE {
                if let (Some(u), Some((kind, ..))) = (push_contact(obj, v), push_result(obj, v)) {
                    map[v * SIDE + u] = kind == Some(push);
                }
            }
        }
    }
    map
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::world::Shape;
    use rand::SeedableRng;

    /// A short stick lying along x with the extra mass in its middle cell: a grasp over the
    /// middle holds, one over an end slips, and one across its length does not fit when the
    /// stick stands along y.
    #[test]
    fn grasps_hold_near_the_centre_of_mass_only() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let obj = (0..100)
            .map(|_| Object::place(Shape::ShortStick, 1, &mut rng))
            .find(|o| o.cells[0].1 == o.cells[2].1)
            .unwrap();
        let offsets = vec![0.0; PADS];
        let (cx, cy) = obj.com_mm();
        let (u, v) = ((cx / MM_PER_PX) as usize, (cy / MM_PER_PX) as usize);
        assert!(grasp(&obj, u, v, &offsets, &mut rng).success);
        let left_end = obj.cells.iter().map(|c| c.0).min().unwrap() + 1;
        let end = grasp(&obj, left_end, v, &offsets, &mut rng);
        assert!(!end.success && end.why.starts_with("slipped"), "{}", end.why);
        // The slipping grasp's pads feel the torque as a rotational shear field (x shear growing
        // with the taxel's z offset); the stable one's hardly.
        let rotation = |o: &Outcome| {
            taxels()
                .zip(o.readings[2].chunks(3))
                .map(|((_, dz), t)| -dz as f32 * t[0])
                .sum::<f32>()
                .abs()
        };
        let stable = grasp(&obj, u, v, &offsets, &mut rng);
        assert!(
            rotation(&end) > 5.0 * rotation(&stable),
            "{} vs {}",
            rotation(&end),
            rotation(&stable)
        );
        let standing = (0..100)
            .map(|_| Object::place(Shape::ShortStick, 1, &mut rng))
            .find(|o| o.cells[0].0 == o.cells[2].0)
            .unwrap();
        let (x, y) = standing.cells[1];
        assert!(grasp(&standing, x + 5, y + 5, &offsets, &mut rng).why.starts_with("does not fit"));
    }

    /// Lynch's sticking push through the centre of mass translates; far off it, it turns about
    /// a point near the contact with little travel: clockwise above the centre and
    /// counter-clockwise below it, as the camera sees it (image y down).
    #[test]
    fn pushes_translate_through_the_centre_and_turn_off_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let obj = (0..200)
            .map(|_| Object::place(Shape::LongStick, 1, &mut rng))
            .find(|o| o.cells[0].0 == o.cells[4].0)
            .unwrap();
        let (_, cy) = obj.com_mm();
        let centre_row = (cy / MM_PER_PX) as usize;
        assert_eq!(push_result(&obj, centre_row).unwrap().0, Some(ActionType::PushTranslate));
        let (top, bottom) = (
            obj.cells.iter().map(|c| c.1).min().unwrap(),
            obj.cells.iter().map(|c| c.1).max().unwrap() + CELL_PX - 1,
        );
        let (kind_low, _, turn_low) = push_result(&obj, bottom).unwrap();
        let (kind_high, _, turn_high) = push_result(&obj, top).unwrap();
        assert!(turn_low < 0.0 && turn_high > 0.0, "{turn_low} {turn_high}");
        assert_eq!((kind_low, kind_high), (Some(ActionType::PushCcw), Some(ActionType::PushCw)));
        let r = region(&obj, ActionType::PushTranslate);
        assert!(r[centre_row * SIDE + push_contact(&obj, centre_row).unwrap()]);
    }

    /// Read back through the sensor model, lifted grasps place the centre of mass's u within a
    /// few pixels (the F/T torque's noise over the weight) and pushes its v within two or three,
    /// on every shape and configuration; misses tell nothing.
    #[test]
    fn touch_and_ft_tell_where_the_mass_is() {
        use crate::synth::world::SHAPES;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut du, mut dv) = (Vec::new(), Vec::new());
        for (k, &shape) in SHAPES.iter().cycle().take(40).enumerate() {
            let obj = Object::place(shape, k % 3, &mut rng);
            let offsets = sensor_offsets(&mut rng);
            let (cx, cy) = obj.com_mm();
            let (cu, cv) = (cx / MM_PER_PX - 0.5, cy / MM_PER_PX - 0.5);
            let cues = |point: [usize; 2], action, outcome: Outcome| {
                mass_cues(&Exploration {
                    image: Vec::new(),
                    point: point.map(|p| p as f32),
                    action,
                    tactile: outcome.readings[2]
                        .iter()
                        .zip(&outcome.readings[1])
                        .map(|(a, b)| a - b)
                        .chain(
                            outcome.readings[1]
                                .iter()
                                .zip(&outcome.readings[0])
                                .map(|(a, b)| a - b),
                        )
                        .collect(),
                    ft: outcome.ft,
                    success: outcome.success,
                    why: outcome.why,
                })
            };
            let (x, y) = obj.cells[rng.random_range(0..obj.cells.len())];
            let (u, v) = (x + rng.random_range(0..CELL_PX), y + rng.random_range(0..CELL_PX));
            let fits = vertical_run(&obj, u, v)
                .is_some_and(|(t, b)| (b - t + 1) as f64 * MM_PER_PX <= OPENING_MM);
            match cues([u, v], ActionType::Grasp, grasp(&obj, u, v, &offsets, &mut rng)) {
                [Some(u_est), None] => du.push(u_est - cu),
                other => assert!(!fits, "{shape:?} at ({u}, {v}) fits and told {other:?}"),
            }
            let row = y + rng.random_range(0..CELL_PX);
            let contact = push_contact(&obj, row).unwrap();
            let pushed = push(&obj, row, ActionType::PushTranslate, &offsets, &mut rng);
            if let [None, Some(v_est)] = cues([contact, row], ActionType::PushTranslate, pushed) {
                // A pad leans fully beyond its span: its cue says "this far or farther".
                if (cv - row as f64).abs() < 0.9 * LEAN_SPAN_MM / MM_PER_PX {
                    dv.push(v_est - cv);
                }
            }
            let missed = grasp(&obj, 0, 0, &offsets, &mut rng);
            assert_eq!(cues([0, 0], ActionType::Grasp, missed), [None, None]);
        }
        let rms = |d: &[f64]| (d.iter().map(|e| e * e).sum::<f64>() / d.len() as f64).sqrt();
        assert!(du.len() >= 15 && dv.len() >= 20, "{} grasps, {} pushes", du.len(), dv.len());
        assert!(rms(&du) < 6.0, "u off by {:.1} px rms", rms(&du));
        assert!(rms(&dv) < 3.0, "v off by {:.1} px rms", rms(&dv));
    }
}
