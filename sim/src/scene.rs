//! The retrieval workspace as MJCF: a table, two walls forming the gap the object is pushed
//! through along +x, and the tool stick, a mocap body (the robot's position servo: the stick goes
//! where it is commanded, whatever it touches) carrying the pad at its tip, facing +x.

use crate::objects::Object;
use crate::pad;

/// The physics step (s).
pub const TIMESTEP_S: f64 = 0.002;
/// Width of the gap between the walls (m).
pub const GAP_M: f64 = 0.10;
/// Height of the pad's centre above the table (m).
pub const PAD_HEIGHT_M: f64 = 0.02;
/// The pad's contact face (the taxels' tops) lies this far ahead of the tool's origin along +x.
pub const PAD_FACE_M: f64 = pad::TAXEL_RADIUS_M;

/// The scene with `object` placed at (x, y) with yaw (rad), the tool at the origin.
pub fn mjcf(object: &Object, x: f64, y: f64, yaw: f64) -> String {
    let wall_y = GAP_M / 2.0 + 0.005;
    format!(
        r#"<mujoco model="taxel retrieval: Obj-{id} {name}">
  <compiler angle="degree"/>
  <option timestep="{TIMESTEP_S}" cone="elliptic" integrator="implicitfast"/>
  <default>{taxel}</default>
  <worldbody>
    <geom name="table" type="plane" size="0.5 0.3 0.01" friction="0.01 0.005 0.0001"/>
    <geom name="wall_left" type="box" pos="0.15 {wall_y} 0.025" size="0.3 0.005 0.025" friction="0.3 0.005 0.0001"/>
    <geom name="wall_right" type="box" pos="0.15 -{wall_y} 0.025" size="0.3 0.005 0.025" friction="0.3 0.005 0.0001"/>
    <body name="tool" mocap="true" pos="0 0 {PAD_HEIGHT_M}" xyaxes="0 1 0 0 0 1">
      <geom name="stick" type="capsule" fromto="0 0 -0.2 0 0 -0.003" size="0.004" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>
      <geom name="backing" type="box" pos="0 0 -0.0015" size="0.011 0.011 0.0015" contype="0" conaffinity="0" rgba="0.2 0.2 0.6 1"/>
{taxels}    </body>
    {object_body}
  </worldbody>
</mujoco>
"#,
        id = object.id,
        name = object.name,
        taxel = pad::TAXEL_DEFAULT,
        taxels = pad::taxel_geoms("taxel"),
        object_body = object.mjcf(x, y, yaw),
    )
}

#[cfg(test)]
mod tests {
    use mujoco_rs::prelude::*;

    use super::*;
    use crate::objects::CATALOGUE;

    /// Every object's scene compiles, and the object comes to rest on the table where it was put.
    #[test]
    fn every_scene_compiles_and_its_object_rests() {
        for object in CATALOGUE {
            let x = PAD_FACE_M + 0.02 + object.half_length();
            let model = MjModel::from_xml_string(&mjcf(&object, x, 0.0, 0.0))
                .unwrap_or_else(|e| panic!("Obj-{}: {e}", object.id));
            let mut data = MjData::new(&model);
            let q = model.jnt_qposadr()
                [model.name_to_id(MjtObjBase::mjOBJ_JOINT, "object").unwrap()]
                as usize;
            let z0 = data.qpos()[q + 2];
            for _ in 0..500 {
                data.step();
            }
            let (dx, dz) = (data.qpos()[q] - x, data.qpos()[q + 2] - z0);
            assert!(
                dx.abs() < 0.002 && dz.abs() < 0.002,
                "Obj-{} {} moved ({dx:.4}, {dz:.4}) m at rest",
                object.id,
                object.name
            );
        }
    }
}
