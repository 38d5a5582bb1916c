//! Called from the build script of every crate whose binaries or tests link libtorch.
//!
//! torch-sys passes its rpath only to its own C++ compile, so without this the test executables
//! and `taxel` fail with "libtorch_cpu.so: cannot open shared object file". A link argument from a
//! build script reaches only its own package's binaries, so each such crate has a one-line
//! `build.rs` calling [`emit`] and lists `torch-sys` as a direct dependency, which is what makes
//! cargo hand its build script `DEP_TCH_LIBTORCH_LIB`.
//!
//! `scripts/setup.sh` writes `.libtorch/variant` (`cpu` or `cuda`). With the full CUDA wheel,
//! libtorch_cuda is linked with `--no-as-needed`: otherwise the linker drops it, since no symbol of
//! it is referenced, and CUDA is silently unavailable.

use std::path::Path;

/// Prints the cargo instructions: the rpath, `TAXEL_LIBTORCH_LIB` for `taxel doctor`, and the
/// CUDA libraries' forced linking when the CUDA wheel is installed, for every target of the crate.
pub fn emit() {
    emit_for("cargo:rustc-link-arg=");
}

/// [`emit`] for binary `bin`, the tests and the benchmarks only (the package must have both): the
/// package's other binaries do not load libtorch (the linker keeps a library only where its
/// symbols are used, except the forced CUDA libraries).
pub fn emit_for_bin(bin: &str) {
    for prefix in [
        format!("cargo:rustc-link-arg-bin={bin}="),
        "cargo:rustc-link-arg-tests=".to_owned(),
        "cargo:rustc-link-arg-benches=".to_owned(),
    ] {
        emit_for(&prefix);
    }
}

fn emit_for(link_arg: &str) {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    let Ok(lib_dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        println!(
            "cargo:warning=DEP_TCH_LIBTORCH_LIB is not set: does this crate depend on torch-sys?"
        );
        return;
    };
    println!("{link_arg}-Wl,-rpath,{lib_dir}");
    println!("cargo:rustc-env=TAXEL_LIBTORCH_LIB={lib_dir}");
    let variant_file = Path::new(&lib_dir).join("../../variant");
    println!("cargo:rerun-if-changed={}", variant_file.display());
    let variant = std::fs::read_to_string(&variant_file).unwrap_or_default();
    if variant.trim() == "cuda" {
        println!("{link_arg}-Wl,--no-as-needed");
        println!("{link_arg}-ltorch_cuda");
        println!("{link_arg}-ltorch");
        println!("{link_arg}-Wl,--as-needed");
    }
}

/// The MuJoCo library's folder (`MUJOCO_DYNAMIC_LINK_DIR`, set in `.cargo/config.toml`) on the
/// rpath, for the crates whose binaries link taxel-sim: mujoco-rs only links the library.
pub fn emit_mujoco() {
    println!("cargo:rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    match std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        Ok(dir) => println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}"),
        Err(_) => {
            println!("cargo:warning=MUJOCO_DYNAMIC_LINK_DIR is not set: run scripts/setup.sh")
        }
    }
}
