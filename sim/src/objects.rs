//! The objects of seed 000's experiments (Fig. 5, Table II) as MuJoCo bodies. The paper gives
//! their kinds, not their numbers (those are in its video), so sizes, masses and frictions here
//! are chosen to span what it describes: cuboids that slide (Obj-1..4, two of them heavy or
//! grippy enough to need more than f_n^h on a taxel), cylinders lying on their side that roll
//! and lose contact (Obj-5..8, Obj-5 empty and light, Obj-8 stuffed and heavy), and twelve unseen
//! objects (Obj-9..20) of other shapes and materials. Each is one MJCF body with a free joint;
//! `mjcf` writes it, and `taxel sim objects` lists them.

use std::fmt::Write;

/// The shape of an object, sizes in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Full sizes along x (push direction), y (across the gap) and z.
    Cuboid {
        x: f64,
        y: f64,
        z: f64,
    },
    /// Lying on its side, its axis across the gap (y): it rolls when pushed.
    LyingCylinder {
        radius: f64,
        length: f64,
    },
    /// Standing on its base: it slides and turns.
    UprightCylinder {
        radius: f64,
        height: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A standing cylinder with a handle towards +y: the handle catches the wall and turns it.
    Mug {
        radius: f64,
        height: f64,
        handle: f64,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Object {
    /// 1…20 as in the paper.
    pub id: u8,
    pub name: &'static str,
    pub shape: Shape,
    pub mass_kg: f64,
    /// Sliding friction against the table and the pad (MuJoCo takes the larger of two geoms').
    pub friction: f64,
    /// Rolling friction (m): how hard it is to roll.
    pub rolling: f64,
    /// Contact time constant (s): 0.002 is rigid, larger is softer (a sponge).
    pub softness: f64,
}

const fn object(id: u8, name: &'static str, shape: Shape, mass_kg: f64, friction: f64) -> Object {
    Object { id, name, shape, mass_kg, friction, rolling: 0.0001, softness: 0.002 }
}

/// Obj-1 … Obj-20. Training: 1–4 cuboids, 5–8 cylinders; test: 9–20.
pub const CATALOGUE: [Object; 20] = [
    object(1, "light wooden block", Shape::Cuboid { x: 0.06, y: 0.06, z: 0.04 }, 0.15, 0.3),
    object(2, "cardboard box", Shape::Cuboid { x: 0.05, y: 0.08, z: 0.05 }, 0.25, 0.4),
    object(3, "heavy steel block", Shape::Cuboid { x: 0.06, y: 0.06, z: 0.06 }, 1.2, 0.5),
    object(4, "rubber block", Shape::Cuboid { x: 0.04, y: 0.07, z: 0.04 }, 0.6, 0.9),
    object(5, "empty tube", Shape::LyingCylinder { radius: 0.025, length: 0.07 }, 0.04, 0.3),
    object(6, "wooden roller", Shape::LyingCylinder { radius: 0.03, length: 0.06 }, 0.2, 0.4),
    object(7, "thin rod", Shape::LyingCylinder { radius: 0.02, length: 0.08 }, 0.12, 0.4),
    Object {
        rolling: 0.004,
        ..object(8, "stuffed tube", Shape::LyingCylinder { radius: 0.03, length: 0.07 }, 0.9, 0.6)
    },
    object(9, "small light box", Shape::Cuboid { x: 0.045, y: 0.045, z: 0.045 }, 0.08, 0.25),
    object(10, "book", Shape::Cuboid { x: 0.07, y: 0.09, z: 0.03 }, 0.9, 0.55),
    object(11, "bottle", Shape::UprightCylinder { radius: 0.03, height: 0.1 }, 0.3, 0.35),
    object(12, "ice-smooth tin", Shape::Cuboid { x: 0.05, y: 0.05, z: 0.05 }, 0.3, 0.05),
    Object {
        softness: 0.03,
        ..object(13, "sponge", Shape::Cuboid { x: 0.06, y: 0.08, z: 0.04 }, 0.05, 0.7)
    },
    object(14, "soda can", Shape::LyingCylinder { radius: 0.033, length: 0.065 }, 0.1, 0.35),
    object(15, "tennis ball", Shape::Sphere { radius: 0.033 }, 0.06, 0.6),
    object(16, "paper cup", Shape::UprightCylinder { radius: 0.035, height: 0.09 }, 0.03, 0.4),
    object(17, "glue stick", Shape::LyingCylinder { radius: 0.015, length: 0.08 }, 0.04, 0.3),
    object(18, "mug", Shape::Mug { radius: 0.035, height: 0.09, handle: 0.02 }, 0.35, 0.45),
    object(19, "cast-iron weight", Shape::Cuboid { x: 0.05, y: 0.05, z: 0.035 }, 1.5, 0.4),
    object(20, "box on corrugated paper", Shape::Cuboid { x: 0.06, y: 0.06, z: 0.05 }, 0.3, 1.0),
];

/// The object with paper id `id`.
pub fn by_id(id: u8) -> Option<&'static Object> {
    CATALOGUE.iter().find(|o| o.id == id)
}

impl Object {
    /// Half its extent along x: where its back face is relative to its centre.
    pub fn half_length(&self) -> f64 {
        match self.shape {
            Shape::Cuboid { x, .. } => x / 2.0,
            Shape::LyingCylinder { radius, .. }
            | Shape::UprightCylinder { radius, .. }
            | Shape::Sphere { radius }
            | Shape::Mug { radius, .. } => radius,
        }
    }

    /// Its width across the gap (y).
    pub fn width(&self) -> f64 {
        match self.shape {
            Shape::Cuboid { y, .. } => y,
            Shape::LyingCylinder { length, .. } => length,
            Shape::UprightCylinder { radius, .. } | Shape::Sphere { radius } => 2.0 * radius,
            Shape::Mug { radius, handle, .. } => 2.0 * radius + handle,
        }
    }

    /// Height of its centre above the table when it rests.
    fn rest_height(&self) -> f64 {
        match self.shape {
            Shape::Cuboid { z, .. } => z / 2.0,
            Shape::LyingCylinder { radius, .. } | Shape::Sphere { radius } => radius,
            Shape::UprightCylinder { height, .. } | Shape::Mug { height, .. } => height / 2.0,
        }
    }

    /// What kind of object it is, in a word (`cuboid`, `cylinder`, ...): the task of its episodes.
    pub fn kind(&self) -> &'static str {
        match self.shape {
            Shape::Cuboid { .. } => "cuboid",
            Shape::LyingCylinder { .. } | Shape::UprightCylinder { .. } => "cylinder",
            Shape::Sphere { .. } => "sphere",
            Shape::Mug { .. } => "mug",
        }
    }

    /// The body `object` at (x, y) with yaw `yaw` (rad), resting on the table.
    pub fn mjcf(&self, x: f64, y: f64, yaw: f64) -> String {
        let z = self.rest_height() + 0.0005;
        let (half_yaw_sin, half_yaw_cos) = (yaw / 2.0).sin_cos();
        let contact = |mass: f64| {
            format!(
                "mass=\"{mass}\" friction=\"{f} 0.005 {r}\" solref=\"{s} 1\" condim=\"6\"",
                f = self.friction,
                r = self.rolling,
                s = self.softness
            )
        };
        let m = self.mass_kg;
        let mut xml = format!("<body name=\"object\" pos=\"{x:.6} {y:.6} {z:.6}\" quat=\"{half_yaw_cos:.9} 0 0 {half_yaw_sin:.9}\"><freejoint name=\"object\"/>");
        let geom = match self.shape {
            Shape::Cuboid { x, y, z } => format!("<geom type=\"box\" size=\"{} {} {}\" {}/>", x / 2.0, y / 2.0, z / 2.0, contact(m)),
            Shape::LyingCylinder { radius, length } => format!("<geom type=\"cylinder\" size=\"{radius} {}\" euler=\"90 0 0\" {}/>", length / 2.0, contact(m)),
            Shape::UprightCylinder { radius, height } => format!("<geom type=\"cylinder\" size=\"{radius} {}\" {}/>", height / 2.0, contact(m)),
            Shape::Sphere { radius } => format!("<geom type=\"sphere\" size=\"{radius}\" {}/>", contact(m)),
            // The handle is a thin box on the +y side with a tenth of the mass.
            Shape::Mug { radius, height, handle } => format!(
                "<geom type=\"cylinder\" size=\"{radius} {}\" {}/><geom type=\"box\" pos=\"0 {} 0\" size=\"0.004 {} {}\" {}/>",
                height / 2.0,
                contact(0.9 * m),
                radius + handle / 2.0,
                handle / 2.0,
                height / 4.0,
                contact(0.1 * m)
            ),
        };
        let _ = write!(xml, "{geom}</body>");
        xml
    }
}

/// Object ids from a list such as `1-4`, `5,6,8` or `9-20`.
pub fn parse_ids(text: &str) -> Option<Vec<u8>> {
    let mut ids = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (a.trim().parse::<u8>().ok()?, b.trim().parse::<u8>().ok()?),
            None => {
                let v = part.parse::<u8>().ok()?;
                (v, v)
            }
        };
        if lo > hi || by_id(lo).is_none() || by_id(hi).is_none() {
            return None;
        }
        ids.extend(lo..=hi);
    }
    (!ids.is_empty()).then_some(ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_parse_as_ranges_and_lists() {
        assert_eq!(parse_ids("1-4"), Some(vec![1, 2, 3, 4]));
        assert_eq!(parse_ids("5, 7,9-10"), Some(vec![5, 7, 9, 10]));
        assert_eq!(parse_ids("0-3"), None);
        assert_eq!(parse_ids("4-1"), None);
        assert_eq!(parse_ids("21"), None);
        assert_eq!(parse_ids(""), None);
        assert!(CATALOGUE.iter().enumerate().all(|(i, o)| o.id as usize == i + 1));
    }
}
