//! Puts the memory layout where cortex-m-rt's link.x finds it, as `memory.x` in OUT_DIR:
//! memory/chip.x, memory/opencm-bootloader.x with `opencm-bootloader`, or memory/qemu.x
//! with `qemu`. (No memory.x in the
//! crate root: the linker would find that one first, whatever the feature.) With `defmt`,
//! defmt's linker script too.
use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let layout = if env::var_os("CARGO_FEATURE_QEMU").is_some() {
        "memory/qemu.x"
    } else if env::var_os("CARGO_FEATURE_OPENCM_BOOTLOADER").is_some() {
        "memory/opencm-bootloader.x"
    } else {
        "memory/chip.x"
    };
    fs::copy(layout, out.join("memory.x")).expect("copy the memory layout");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory");
    if env::var_os("CARGO_FEATURE_DEFMT").is_some() {
        println!("cargo:rustc-link-arg=-Tdefmt.x");
    }
}
