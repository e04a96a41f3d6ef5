//! The ATmega128 image's own f32 multiply, add and subtract (boards/atmega128/src/fmul.s,
//! fadd.s) and compares (fcmp.s) against avr-libc's, bit for bit, and its memcpy and memset
//! (mem.s) against byte loops, on the emulated chip: `tools/simavr/routines_check.c` is built with avr-gcc beside the
//! board's assembly (renamed `fast_*`, so that avr-libc's routines are the reference) and run
//! under `simavr -m atmega128`.
//!
//! `./scripts/test` installs avr-gcc, avr-libc and simavr and sets `BRAIL_MCU_REQUIRED=1`:
//! then a missing tool fails the test. A plain `cargo test` without them skips, saying so.

use brail_hil_tests::{required_tools, workspace_root as root};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Pairs per class and routine: 8 classes × 3 routines and 8 of the compares (each pair through
/// all eight entries), ≈ 40 s of emulated time.
const PAIRS_PER_CLASS: u32 = 20_000;

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Assembles `source` and renames its routines to `fast_*`.
fn board_object(dir: &Path, source: &str, routines: &[&str]) -> PathBuf {
    let src = root().join("boards/atmega128/src").join(source);
    let raw = dir.join(format!("{source}.raw.o"));
    let renamed = dir.join(format!("{source}.o"));
    run(Command::new("avr-gcc")
        .args(["-mmcu=atmega128", "-c"])
        .arg(&src)
        .arg("-o")
        .arg(&raw));
    let mut objcopy = Command::new("avr-objcopy");
    for r in routines {
        let symbol = if r.starts_with("mem") {
            r.to_string()
        } else {
            format!("__{r}")
        };
        objcopy.arg(format!("--redefine-sym={symbol}=fast_{r}"));
    }
    run(objcopy.arg(&raw).arg(&renamed));
    renamed
}

/// The report's class lines: (name, tested, mismatches).
fn classes(report: &str) -> Vec<(String, u32, u32)> {
    report
        .lines()
        .filter_map(|line| {
            let line = line.trim_end_matches('.');
            let rest = line.split("class ").nth(1)?;
            let words: Vec<&str> = rest.split_whitespace().collect();
            match words.as_slice() {
                [name, "tested", n, "mismatches", m] => {
                    Some((name.to_string(), n.parse().ok()?, m.parse().ok()?))
                }
                _ => None,
            }
        })
        .collect()
}

#[test]
fn the_boards_assembly_routines_give_avr_libcs_results_bit_for_bit() {
    if !required_tools(&["avr-gcc", "avr-objcopy", "simavr"]) {
        return;
    }
    let dir = root().join("target/avr-float-check");
    std::fs::create_dir_all(&dir).expect("the check's directory");
    let mul = board_object(&dir, "fmul.s", &["mulsf3"]);
    let add = board_object(&dir, "fadd.s", &["addsf3", "subsf3"]);
    let cmp = board_object(
        &dir,
        "fcmp.s",
        &[
            "cmpsf2", "lesf2", "ltsf2", "eqsf2", "nesf2", "gesf2", "gtsf2", "unordsf2",
        ],
    );
    let mem = board_object(&dir, "mem.s", &["memcpy", "memset"]);
    let imul = board_object(&dir, "imul.s", &["mulsi3"]);
    let elf = dir.join("routines_check.elf");
    run(Command::new("avr-gcc")
        .args(["-mmcu=atmega128", "-Os"])
        .arg(format!("-DCOUNT={PAIRS_PER_CLASS}UL"))
        .arg(root().join("tools/simavr/routines_check.c"))
        .arg(&mul)
        .arg(&add)
        .arg(&cmp)
        .arg(&mem)
        .arg(&imul)
        .arg("-o")
        .arg(&elf)
        .arg("-lm"));
    let out = Command::new("simavr")
        .args(["-m", "atmega128", "-f", "16000000"])
        .arg(&elf)
        .output()
        .expect("simavr runs");
    let report =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    println!("{report}");
    assert!(
        report.contains("done"),
        "the check did not finish:\n{report}"
    );
    let found = classes(&report);
    assert_eq!(
        found.len(),
        38,
        "8 classes × mul, add, sub; 8 of the compares; memcpy, memset; 4 of the integer \
         multiply:\n{report}"
    );
    for (name, tested, mismatches) in &found {
        // The memory routines: counts 0 ... 260 at three alignments.
        let expected = if name.starts_with("mem-") {
            261 * 3
        } else {
            PAIRS_PER_CLASS
        };
        assert_eq!(*tested, expected, "{name}");
        assert_eq!(*mismatches, 0, "{name}: see the mismatch lines\n{report}");
    }
}
