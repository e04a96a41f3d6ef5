//! Cross-crate tests live in `tests/`; this library holds their shared fixtures.

use std::path::{Path, PathBuf};

/// The workspace's root directory (the chip images, tools and scripts live there).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("hil-tests sits in the workspace")
        .to_path_buf()
}

/// `path` if it exists; otherwise a skip (or, under `BRAIL_MCU_REQUIRED`, which
/// `./scripts/test` sets, a failure).
pub fn required(path: PathBuf, what: &str) -> Option<PathBuf> {
    if path.exists() {
        return Some(path);
    }
    let msg = format!(
        "{what} not found at {}: run ./scripts/test (it installs the toolchains and builds it)",
        path.display()
    );
    assert!(std::env::var_os("BRAIL_MCU_REQUIRED").is_none(), "{msg}");
    eprintln!("SKIPPED: {msg}");
    None
}

/// Whether all of `tools` are on PATH; otherwise a skip (or, under `BRAIL_MCU_REQUIRED`, a
/// failure), naming the missing ones.
pub fn required_tools(tools: &[&str]) -> bool {
    let on_path = |tool: &str| {
        std::env::var_os("PATH")
            .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
    };
    let missing: Vec<&str> = tools.iter().copied().filter(|t| !on_path(t)).collect();
    if missing.is_empty() {
        return true;
    }
    let msg = format!("{missing:?} not found: run ./scripts/test (it installs them)");
    assert!(std::env::var_os("BRAIL_MCU_REQUIRED").is_none(), "{msg}");
    eprintln!("SKIPPED: {msg}");
    false
}

/// The simavr cycle counter and the ATmega128 synthetic-feedback image it runs (as
/// `./scripts/cycles` does), both built by `./scripts/test`: (counter, image).
pub fn synthetic_atmega128() -> Option<(PathBuf, PathBuf)> {
    let cycles = required(
        workspace_root().join("target/simavr/cycles"),
        "the simavr cycle counter",
    )?;
    let elf = required(
        workspace_root()
            .join("boards/atmega128/target-synthetic/avr-none/release/brail-board-atmega128.elf"),
        "the synthetic-feedback ATmega128 image",
    )?;
    Some((cycles, elf))
}

/// The synthetic image's run under the cycle counter (tools/simavr/cycles.c): `periods`
/// periods, their records written to `telemetry`; the counter's standard output. Panics with
/// its standard error if it fails.
pub fn run_synthetic(cycles: &Path, elf: &Path, periods: u32, telemetry: &Path) -> String {
    let out = std::process::Command::new(cycles)
        .arg(elf)
        .arg(periods.to_string())
        .env("TELEMETRY", telemetry)
        .output()
        .expect("the cycle counter runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The stack margin (bytes) from an ATmega128 simavr driver's output: the "margin N" of its
/// "stack peak …" line (tools/simavr/cycles.c and mil.c both print one).
pub fn stack_margin(stdout: &str) -> Option<i64> {
    number_after(stdout, "stack peak ", "margin ")
}

/// The number after `key` on the driver's first line that starts with `line` (the bytes of
/// "period stack peak N bytes", "period entry N bytes below RAMEND", "static RAM N bytes"
/// on the "stack peak …" line; tools/simavr/cycles.c and mil.c).
pub fn number_after(stdout: &str, line: &str, key: &str) -> Option<i64> {
    let l = stdout.lines().find(|l| l.starts_with(line))?;
    let rest = l.split(key).nth(1)?;
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '-'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}
