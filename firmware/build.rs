//! A board image may carry another gait than gaits/default.toml: `BRAIL_GAIT_RS` names the
//! tables `gaits/to_rust.py --gait FILE --out PATH` wrote for it (docs/gait.md §4), which
//! `gait/default_gait.rs` then includes in place of its own.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(brail_gait)");
    println!("cargo::rerun-if-env-changed=BRAIL_GAIT_RS");
    if let Ok(path) = std::env::var("BRAIL_GAIT_RS") {
        println!("cargo::rerun-if-changed={path}");
        println!("cargo::rustc-cfg=brail_gait");
    }
}
