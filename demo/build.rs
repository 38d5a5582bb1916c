fn main() {
    taxel_libtorch_rpath::emit();
    taxel_libtorch_rpath::emit_mujoco();
}
