// libtorch and MuJoCo on the rpath of taxel-lab and the tests only: `taxel` itself links neither.
fn main() {
    taxel_libtorch_rpath::emit_for_bin("taxel-lab");
    taxel_libtorch_rpath::emit_mujoco();
}
