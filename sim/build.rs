fn main() {
    taxel_libtorch_rpath::emit_mujoco();
}
