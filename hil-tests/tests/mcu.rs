//! MCU-in-the-loop: the real firmware images inside emulated chips, their bus UART bridged to
//! `brail serve --pty --lockstep` (docs/firmware.md, *MCU-in-the-loop*).
//!
//! Each chip runs the whole jump. If the firmware keeps its 10 ms period, the landing must be
//! stable and the summary figures within 10 % of the host build's byte-level jump
//! (`brail jump --controller firmware-bus`). If it does not, the firmware must react safely:
//! a fault latched (an OVERRUN only for a period past the limit), torque off from then on —
//! and the test prints that the landing was not compared.
//!
//! The chips: the ATmega128 image under simavr, and the STM32F103 board's image built with
//! `qemu` on QEMU's stm32vldiscovery (the same USART code, its clock and pins replaced by
//! what QEMU runs in lockstep: boards/stm32f103/src/qemu.rs).
//!
//! The images and the simavr driver are built by `./scripts/test`, which sets
//! `BRAIL_MCU_REQUIRED=1`: then a missing piece fails the test. A plain `cargo test` without
//! them skips, saying what is missing.

use brail_firmware::supervisor::{FaultFlags, Phase};
use brail_firmware::telemetry::{decode, TelemetryRecord, RECORD_LEN};
use brail_hil_tests::{
    number_after, required, required_tools, run_synthetic, stack_margin, synthetic_atmega128,
    workspace_root as root,
};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The release `brail`, rebuilt if stale (a no-op when it is fresh).
fn brail() -> PathBuf {
    let ok = Command::new(env!("CARGO"))
        .args([
            "build",
            "--release",
            "-p",
            "brail-host-sim",
            "--bin",
            "brail",
        ])
        .status()
        .expect("cargo runs");
    assert!(ok.success(), "building brail");
    root().join("target/release/brail")
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .unwrap_or_else(|e| panic!("{}/summary.json: {e}", dir.display()));
    serde_json::from_str(&text).expect("summary.json is JSON")
}

/// Latencies the host build does not model, added to every period's compute time of the
/// chip (µs): the chip's bus master also spends instructions between the bytes and around
/// the turns. The jump's figures move by several per cent over these (the servos refresh
/// their registers every 1 ms, and the takeoff's contact limit can switch on a one-tick
/// difference), so the reference is their range, not one run (docs/firmware.md §11).
const UNMODELLED_LATENCY_US: [u32; 4] = [0, 50, 100, 200];

/// The host build's byte-level jump with the chip's compute time of each period (µs) between
/// the READs and the SYNC_WRITE, plus `extra_us`: the jump is sensitive to that latency, and
/// a chip's takeoff periods take several times its median.
fn host_jump(out: &Path, compute_us: &[u32], extra_us: u32) -> serde_json::Value {
    std::fs::create_dir_all(out).expect("the host run's directory");
    let trace = out.join("compute_us.txt");
    let text: String = compute_us
        .iter()
        .map(|us| format!("{}\n", (us + extra_us).min(8_000)))
        .collect();
    std::fs::write(&trace, text).expect("the compute trace");
    let st = Command::new(brail())
        .args([
            "jump",
            "--controller",
            "firmware-bus",
            "--no-plots",
            "--out",
        ])
        .arg(out)
        .arg("--compute-trace")
        .arg(&trace)
        .output()
        .expect("brail jump runs");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    summary(out)
}

/// The host build's jumps over [`UNMODELLED_LATENCY_US`] (`out`/host-0, host-50, …).
fn host_jumps(out: &Path, compute_us: &[u32]) -> Vec<serde_json::Value> {
    UNMODELLED_LATENCY_US
        .iter()
        .map(|&extra| host_jump(&out.join(format!("host-{extra}")), compute_us, extra))
        .collect()
}

/// The records of a telemetry stream, every one of which must decode, in sequence.
fn records(bytes: &[u8]) -> Vec<TelemetryRecord> {
    // The ATmega128 sends its record by interrupt after the period: the run can end while the
    // last one is going out. That one alone may be cut; it is left out, and said so.
    let cut = bytes.len() % RECORD_LEN;
    if cut != 0 {
        eprintln!(
            "the last record cut by the end of the run ({cut} of {RECORD_LEN} bytes), left out"
        );
    }
    let recs: Vec<TelemetryRecord> = bytes[..bytes.len() - cut]
        .chunks(RECORD_LEN)
        .map(|c| decode(c).expect("every telemetry record decodes"))
        .collect();
    for w in recs.windows(2) {
        assert_eq!(
            w[1].sequence,
            w[0].sequence.wrapping_add(1),
            "no record lost"
        );
    }
    recs
}

fn field(s: &serde_json::Value, k: &str) -> f64 {
    s[k].as_f64()
        .unwrap_or_else(|| panic!("summary has no number {k}"))
}

/// A period the host build cannot stand in for: longer than the nominal 10 ms by more than
/// the bus's jitter. The host loop keeps 10 ms whatever the compute time; a chip that does
/// not runs another (slower) controller.
const LATE_PERIOD_US: u32 = 10_500;

/// The chip's clock against its own compute times: each record's interval since the previous
/// one holds the previous period's compute part (`compute_us[k]` is record k's). Round 11
/// found the ATmega128's polled tick flag losing 10 ms whenever a period ran past two ticks,
/// so that an overrun read as a short period.
fn assert_clock_holds_compute(chip: &str, recs: &[TelemetryRecord], compute_us: &[u32]) {
    // The run may end between a period's compute part and its record.
    let n = recs.len().min(compute_us.len());
    assert!(
        recs.len().abs_diff(compute_us.len()) <= 1,
        "{chip}: a compute time per record: {} records, {} compute times",
        recs.len(),
        compute_us.len()
    );
    for k in 1..n {
        let gap = recs[k].time_us.wrapping_sub(recs[k - 1].time_us);
        assert!(
            gap >= compute_us[k - 1],
            "{chip}: record {k} is {gap} µs after the previous one, whose compute part alone \
             took {} µs: the chip's clock lost time",
            compute_us[k - 1]
        );
    }
}

/// The chip's jump against the host build's; or, where the chip did not keep its 10 ms
/// period, the safe reaction it must then show (a fault latched, the torque off for good).
fn judge(
    chip: &str,
    mcu: &serde_json::Value,
    host: &[serde_json::Value],
    recs: &[TelemetryRecord],
) {
    let gap = |k: usize| recs[k].time_us.wrapping_sub(recs[k - 1].time_us);
    let overrun = recs
        .iter()
        .position(|r| r.faults.contains(FaultFlags::OVERRUN));
    if let Some(k) = overrun {
        // Genuine: the record's period is longer than overrun_factor × 10 ms (1.5, the
        // supervisor's default).
        assert!(gap(k) > 15_000, "{chip}: OVERRUN at a {} µs period", gap(k));
    }
    let fault = recs.iter().position(|r| r.phase == Phase::Fault);
    // Up to and including the period the fault latched in (an OVERRUN's own is the late one).
    let last = fault.map_or(recs.len(), |k| k + 1);
    let longest = (1..last).map(gap).max().unwrap_or(0);
    if let Some(k) = fault.filter(|_| longest > LATE_PERIOD_US) {
        let periods: Vec<String> = (1..last)
            .map(|j| format!("{:.2}", gap(j) as f64 * 1e-3))
            .collect();
        eprintln!(
            "{chip}: period lengths up to the fault, ms: {}",
            periods.join(" ")
        );
        assert!(
            recs[k..]
                .iter()
                .all(|r| !r.torque_enabled && r.phase == Phase::Fault),
            "{chip}: torque off after the fault"
        );
        eprintln!(
            "{chip}: NOT LANDED — the firmware did not keep its 10 ms period (up to {longest} µs \
             up to period {k}) and latched faults {:#06x} at period {k} ({} µs), torque off; \
             the landing is not compared with the host build, whose loop keeps 10 ms",
            recs[k].faults.0,
            gap(k)
        );
        return;
    }
    assert!(
        overrun.is_none(),
        "{chip}: OVERRUN without a late period before it"
    );
    for k in ["max_height_m", "flight_time_s", "displacement_m"] {
        let m = field(mcu, k);
        let values: Vec<f64> = host.iter().map(|h| field(h, k)).collect();
        let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // Distance from the host's range, relative to its nearer end.
        let rel = if m < lo {
            (lo - m) / lo.abs().max(1e-9)
        } else if m > hi {
            (m - hi) / hi.abs().max(1e-9)
        } else {
            0.0
        };
        eprintln!(
            "{chip}: {k} {m:.5} vs host {lo:.5}–{hi:.5} over {UNMODELLED_LATENCY_US:?} µs \
             ({:+.2} % from the range)",
            100.0 * if m < lo { -rel } else { rel }
        );
        assert!(
            rel <= 0.10,
            "{chip}: {k} {m} is not within 10 % of the host's {lo}–{hi}"
        );
    }
    for h in host {
        assert_eq!(
            mcu["landed_stable"], h["landed_stable"],
            "{chip}: the same landing verdict as the host build: {} vs {}",
            mcu["outcome"], h["outcome"]
        );
    }
    if mcu["landed_stable"] != true {
        eprintln!(
            "{chip}: NOT LANDED — {} on the chip and {} on the host build with the same compute \
             time: the product jump does not land at this loop latency",
            mcu["outcome"], host[0]["outcome"]
        );
    }
}

/// The ATmega128 run's stack margin (the driver's "stack peak … margin N" line) is at least
/// the 256 B that `./scripts/cycles` requires.
fn assert_stack_margin(stdout: &str) {
    let margin = stack_margin(stdout).expect("the driver prints the stack peak and its margin");
    assert!(
        margin >= 256,
        "atmega128: stack margin {margin} B over the periods run (below 0 it ran into static \
         RAM; 256 B are required)\n{stdout}"
    );
    eprintln!("atmega128: stack margin {margin} B");
}

/// The product image's stack past the takeoff. The in-loop jump above stops at its OVERRUN
/// in the takeoff; the `measure-paths` build (OVERRUN only past 10 periods, the joint
/// envelope open: not an image to fly) runs the product loop at the chip's own pace on the
/// same bus and plant, through the takeoff, the liftoff test and the flight. How far it gets
/// after that, and which paths it takes, moves with the code's timing (the jump at 14–20 ms
/// periods is not one that lands), so the synthetic image's whole jump (its periods: the
/// touchdown's paths, a held heel that lifts) is also taken to the product's depth: its
/// periods' stack peak moved by the difference of the depths from which the two images call
/// `Firmware::period` (the timing pin's first rise in each), against the product's static
/// RAM (docs/firmware.md §10, round 10: a fixed allowance for that difference had gone stale
/// and let a 189 B margin pass).
#[test]
fn atmega128_product_stack_through_the_flight() {
    let Some(driver) = mil_driver() else {
        return;
    };
    let Some(elf) = required(
        root().join("boards/atmega128/target-measure/avr-none/release/brail-board-atmega128.elf"),
        "the ATmega128 measure-paths image",
    ) else {
        return;
    };
    let Some((cycles, synthetic)) = synthetic_atmega128() else {
        return;
    };
    let (_, tele, stdout) = avr_run(&driver, &elf, &root().join("target/mcu/atmega128-paths"));
    let recs = records(&tele);
    for phase in [Phase::Takeoff, Phase::Flight] {
        assert!(
            recs.iter().any(|r| r.phase == phase),
            "the jump at the chip's pace reaches {phase:?}"
        );
    }
    assert_stack_margin(&stdout);
    let telemetry = root().join("target/mcu/atmega128-paths/synthetic-telemetry.bin");
    let synthetic_out = run_synthetic(&cycles, &synthetic, 700, &telemetry);
    let entry = |out: &str| number_after(out, "period entry ", "period entry ");
    let (Some(product_entry), Some(synthetic_entry)) = (entry(&stdout), entry(&synthetic_out))
    else {
        panic!("both drivers print the depth of the call into Firmware::period");
    };
    let peak = number_after(&synthetic_out, "period stack peak ", "period stack peak ")
        .expect("the counter prints the periods' stack peak");
    let product_static = number_after(&stdout, "stack peak ", "static RAM ")
        .expect("the driver prints the static RAM");
    let at_product_depth = peak + product_entry - synthetic_entry;
    // As the drivers count it: the lowest SP against the end of the static RAM.
    let margin = (ATMEGA128_RAMEND - at_product_depth) - (ATMEGA128_RAM_START + product_static);
    eprintln!(
        "atmega128: the synthetic jump's periods at the product's depth: {peak} B + \
         ({product_entry} − {synthetic_entry}) B, margin {margin} B over {product_static} B static"
    );
    assert!(
        margin >= 256,
        "atmega128: the synthetic jump's periods would leave the product {margin} B of stack \
         margin (256 B are required)"
    );
}

/// The ATmega128's internal SRAM, 0x100 ..= 0x10FF (datasheet, data memory map): .data and
/// .bss from its start, the stack down from its end.
const ATMEGA128_RAM_START: i64 = 0x100;
const ATMEGA128_RAMEND: i64 = 0x10FF;

/// The simavr driver of the ATmega128 runs, built by `./scripts/test`.
fn mil_driver() -> Option<PathBuf> {
    required(
        root().join("target/mil"),
        "the simavr driver (tools/simavr/mil.c)",
    )
}

/// The simavr driver on `elf` (with `options` first) against `brail serve`, the telemetry
/// and the cycle counts into `out` (telemetry.bin, cycles.txt), serve's jump into out/jump.
fn mil_run(driver: &Path, elf: &Path, out: &Path, options: &[&str]) -> std::process::Output {
    std::fs::create_dir_all(out).expect("output directory");
    let serve = format!(
        "{} serve --pty --lockstep --out {}",
        brail().display(),
        out.join("jump").display()
    );
    Command::new(driver)
        .args(options)
        .arg("--telemetry")
        .arg(out.join("telemetry.bin"))
        .arg("--cycles")
        .arg(out.join("cycles.txt"))
        .arg(elf)
        .arg(serve)
        .output()
        .expect("the simavr driver runs")
}

/// One run of the ATmega128 image under simavr: (summary, telemetry, driver's stdout).
fn avr_run(driver: &Path, elf: &Path, out: &Path) -> (serde_json::Value, Vec<u8>, String) {
    let tele = out.join("telemetry.bin");
    let run = mil_run(driver, elf, out, &[]);
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "mil failed: {stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let tele = std::fs::read(&tele).expect("the telemetry tap");
    (summary(&out.join("jump")), tele, stdout)
}

#[test]
fn atmega128_image_jumps_under_simavr_in_lockstep() {
    let Some(driver) = mil_driver() else {
        return;
    };
    let Some(elf) = required(
        root().join("boards/atmega128/target/avr-none/release/brail-board-atmega128.elf"),
        "the ATmega128 image",
    ) else {
        return;
    };
    let out = root().join("target/mcu/atmega128");
    let (mcu, tele, stdout) = avr_run(&driver, &elf, &out.join("a"));
    let recs = records(&tele);
    assert!(
        recs.len() > 10,
        "the firmware ran its periods: {}",
        recs.len()
    );
    eprintln!("atmega128: {} periods; {}", recs.len(), stdout.trim());
    assert!(
        stdout.contains("compute cycles: periods"),
        "cycle figures printed"
    );
    // The stack must stay out of .data/.bss (tools/simavr/atmega128.h): below 0 it corrupts
    // them, and below 256 B (the `scripts/cycles` limit) a deeper path or a larger frame would.
    // The driver's `peak path` line names the call sites (avr-addr2line -f -e IMAGE ADDR).
    assert_stack_margin(&stdout);
    // The chip's receiver holds 2 bytes and a third in the shift register; simavr's FIFO
    // holds 64, so the driver counts the replies that would have overrun the chip.
    let overran: u32 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("bus receive: "))
        .and_then(|l| l.split("; ").nth(1))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .expect("the driver counts the replies past the chip's receive buffer");
    assert_eq!(
        overran, 0,
        "atmega128: replies that would overrun the chip's USART0 receiver\n{stdout}"
    );
    // Lockstep: the same bytes at the same emulated times, whatever the host did meanwhile.
    let (mcu2, tele2, _) = avr_run(&driver, &elf, &out.join("b"));
    assert!(
        tele == tele2,
        "two runs give the same telemetry, byte for byte"
    );
    assert_eq!(mcu["max_height_m"], mcu2["max_height_m"]);
    let cycles = std::fs::read_to_string(out.join("a/cycles.txt")).expect("the cycle counts");
    let cycles: Vec<u32> = cycles
        .lines()
        .map(|l| l.parse().expect("a count"))
        .collect();
    // 16 cycles per µs at 16 MHz.
    let per_period: Vec<u32> = cycles.iter().map(|c| (c + 8) / 16).collect();
    assert_clock_holds_compute("atmega128", &recs, &per_period);
    let host = host_jumps(&out, &per_period);
    judge("atmega128", &mcu, &host, &recs);
}

/// The product loop standing (the `stand` image: StandUp, then no jump) for 1 s of emulated
/// time: it must stand up and hold Ready, torque on, without a fault, every record's interval
/// holding the previous compute part; and it prints how long its periods are, the chip's
/// figure for the 10 ms it should keep while standing.
#[test]
fn atmega128_stands_under_simavr_in_lockstep() {
    let Some(driver) = mil_driver() else {
        return;
    };
    let Some(elf) = required(
        root().join("boards/atmega128/target-stand/avr-none/release/brail-board-atmega128.elf"),
        "the ATmega128 standing image",
    ) else {
        return;
    };
    let out = root().join("target/mcu/atmega128-stand");
    let run = mil_run(&driver, &elf, &out, &["--max-seconds", "1.0"]);
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    // Standing has no end of its own: the run stops at the emulated-time limit.
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("(emulated time limit)"),
        "mil stopped otherwise: {stdout}\n{stderr}"
    );
    let recs = records(&std::fs::read(out.join("telemetry.bin")).expect("the telemetry tap"));
    assert!(recs.len() > 50, "a second of periods: {}", recs.len());
    let standing = &recs[recs.len() / 4..];
    assert!(
        standing
            .iter()
            .all(|r| r.phase == Phase::Ready && r.torque_enabled && r.faults.is_empty()),
        "atmega128: the standing robot holds Ready, torque on, no fault"
    );
    let cycles = std::fs::read_to_string(out.join("cycles.txt")).expect("the cycle counts");
    let per_period: Vec<u32> = cycles
        .lines()
        .map(|l| (l.parse::<u32>().expect("a count") + 8) / 16)
        .collect();
    assert_clock_holds_compute("atmega128", &recs, &per_period);
    let lengths: Vec<u32> = standing
        .windows(2)
        .map(|w| w[1].time_us.wrapping_sub(w[0].time_us))
        .collect();
    let late = lengths.iter().filter(|&&l| l > LATE_PERIOD_US).count();
    let (lo, med, hi) = spread(lengths.clone());
    let n = lengths.len();
    let (clo, cmed, chi) = spread(
        cycles
            .lines()
            .map(|l| l.parse().expect("a count"))
            .collect(),
    );
    eprintln!(
        "atmega128 standing: {n} periods of min {lo} median {med} max {hi} µs ({late} over \
         {LATE_PERIOD_US} µs); compute cycles min {clo} median {cmed} max {chi}"
    );
    if let Some(bus) = stdout.lines().find(|l| l.starts_with("bus timing")) {
        eprintln!("atmega128 standing: {bus}");
    }
    // Standing, the chip keeps its 100 Hz: every period's work fits inside the 10 ms tick
    // (round 14; before it, 10.18–10.32 ms), so the periods are the tick's, to its jitter.
    assert!(
        late == 0 && med.abs_diff(10_000) <= STANDING_JITTER_US,
        "atmega128: the standing robot keeps 10 ms periods: min {lo} median {med} max {hi} µs"
    );
}

/// How far a standing period that fits the 10 ms tick may be from it: the tick's edge is
/// seen by a poll of the timer flag between the bus's bytes (a few µs).
const STANDING_JITTER_US: u32 = 20;

/// min / median / max.
fn spread(mut v: Vec<u32>) -> (u32, u32, u32) {
    v.sort_unstable();
    (v[0], v[v.len() / 2], v[v.len() - 1])
}

/// Prints a chip's compute figures by the phase its records report (the records and the
/// compute reports come one each per period, in order; a last compute without its record is
/// dropped).
fn print_by_phase(chip: &str, unit: &str, recs: &[TelemetryRecord], compute: &[u32]) {
    let mut by: Vec<(Phase, Vec<u32>)> = Vec::new();
    for (r, &c) in recs.iter().zip(compute) {
        match by.iter_mut().find(|(p, _)| *p == r.phase) {
            Some((_, v)) => v.push(c),
            None => by.push((r.phase, vec![c])),
        }
    }
    for (phase, v) in by {
        let n = v.len();
        let (lo, med, hi) = spread(v);
        eprintln!("{chip}: {phase:?} {n} periods, {unit} min {lo} median {med} max {hi}");
    }
}

/// What the QEMU run gave: summary, telemetry, compute instructions per period.
struct QemuRun {
    summary: serde_json::Value,
    telemetry: Vec<u8>,
    instructions: Vec<u32>,
    /// The prediction's instructions after each period's SYNC_WRITE.
    prediction: Vec<u32>,
    /// The stack's high-water mark over the run, bytes below the initial SP (the board paints
    /// its 8 KB below the SP at start-up and reports the lowest word no longer painted).
    stack_peak: u32,
}

/// An event's little-endian u32 (boards/stm32f103/src/qemu.rs, `event`).
fn event_u32(events: &mut impl std::io::Read, what: &str) -> u32 {
    let mut n = [0u8; 4];
    events.read_exact(&mut n).expect(what);
    u32::from_le_bytes(n)
}

/// The bridge between QEMU and `brail serve --pty --lockstep`: QEMU's USART1 is serve's pty,
/// USART2 the telemetry; each burst event on USART3 (bytes sent, emulated µs at the
/// direction line's drop) becomes a `burst` line, and serve's answer releases the firmware
/// (boards/stm32f103/src/qemu.rs).
fn qemu_run(elf: &Path, out: &Path) -> QemuRun {
    use std::io::{BufRead, BufReader, Read, Write};
    use std::os::unix::net::UnixListener;
    use std::process::Stdio;
    std::fs::create_dir_all(out).expect("output directory");
    let mut serve = Command::new(brail())
        .args(["serve", "--pty", "--lockstep", "--out"])
        .arg(out.join("jump"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("brail serve starts");
    let mut to_serve = serve.stdin.take().expect("piped");
    let mut from_serve = BufReader::new(serve.stdout.take().expect("piped"));
    let mut pty = String::new();
    from_serve.read_line(&mut pty).expect("the pty path");
    let listen = |name: &str| {
        let p = out.join(name);
        let _ = std::fs::remove_file(&p);
        (UnixListener::bind(&p).expect("a unix socket"), p)
    };
    let (tele_l, tele_p) = listen("telemetry.sock");
    let (event_l, event_p) = listen("events.sock");
    let mut qemu = Command::new("qemu-system-arm")
        .args([
            "-cpu",
            "cortex-m3",
            "-machine",
            "stm32vldiscovery",
            "-display",
            "none",
        ])
        // One instruction per ns of virtual time; sleep=off: the WFI until the next tick
        // jumps the virtual clock instead of waiting in host time.
        .args(["-monitor", "none", "-icount", "shift=0,sleep=off"])
        .args(["-serial", pty.trim()])
        .arg("-serial")
        .arg(format!("unix:{}", tele_p.display()))
        .arg("-serial")
        .arg(format!("unix:{}", event_p.display()))
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::null())
        .spawn()
        .expect("qemu-system-arm starts");
    let (mut tele, _) = tele_l.accept().expect("QEMU connects USART2");
    let (mut events, _) = event_l.accept().expect("QEMU connects USART3");
    let tele_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = tele.read_to_end(&mut v);
        v
    });
    events
        .set_read_timeout(Some(std::time::Duration::from_secs(60)))
        .expect("a timeout");
    let mut instructions = Vec::new();
    let mut prediction = Vec::new();
    // Every burst line given to serve, kept in `out`/bursts.txt: two runs' lockstep compared.
    let mut bursts: Vec<String> = Vec::new();
    let mut stack_peak = 0u32;
    let mut ended = false;
    let mut kind = [0u8; 1];
    while events.read_exact(&mut kind).is_ok() {
        match kind[0] {
            0xC0 => instructions.push(event_u32(&mut events, "a compute event")),
            0xC1 => prediction.push(event_u32(&mut events, "a prediction event")),
            0x5C => stack_peak = stack_peak.max(event_u32(&mut events, "a stack event")),
            0xDE => {
                let mut e = [0u8; 5];
                events.read_exact(&mut e).expect("a burst event");
                let n = e[0] as u64;
                let de_ns = u32::from_le_bytes([e[1], e[2], e[3], e[4]]) as u64 * 1000;
                // The board drops the pin 10 µs per byte (1 Mbit/s) after raising it: the bytes
                // were on the wire back to back before.
                let mut line = format!("burst {n} {de_ns}");
                for k in 0..n {
                    line += &format!(" {}", de_ns.saturating_sub((n - k) * 10_000));
                }
                writeln!(to_serve, "{line}").expect("serve takes the burst");
                bursts.push(line.clone());
                to_serve.flush().expect("flush");
                let mut answer = String::new();
                from_serve.read_line(&mut answer).expect("serve answers");
                let Some(reply) = answer.strip_prefix("reply ") else {
                    ended = answer.starts_with("end");
                    break;
                };
                // The go-ahead: when the answer is complete (its last byte's time), µs.
                let times: Vec<u64> = reply
                    .split_ascii_whitespace()
                    .skip(1)
                    .map(|t| t.parse().expect("reply times are numbers"))
                    .collect();
                let done_us = times.last().copied().unwrap_or(de_ns).div_ceil(1000) as u32;
                let mut go = vec![b'G'];
                go.extend_from_slice(&done_us.to_le_bytes());
                go.push(times.len() as u8);
                events.write_all(&go).expect("the go-ahead");
            }
            other => panic!("unknown event {other:#04x} on USART3"),
        }
    }
    std::fs::write(out.join("bursts.txt"), bursts.join("\n")).expect("the burst log");
    let _ = qemu.kill();
    let _ = qemu.wait();
    drop(to_serve);
    assert!(serve.wait().expect("serve exits").success(), "serve failed");
    assert!(ended, "the jump ended (serve said `end`)");
    QemuRun {
        summary: summary(&out.join("jump")),
        telemetry: tele_thread.join().expect("the telemetry tap"),
        instructions,
        prediction,
        stack_peak,
    }
}

/// The STM32F103 board's image built with `qemu` (boards/stm32f103/src/qemu.rs): its USART
/// code, the loop and the firmware on QEMU's stm32vldiscovery, in lockstep with the robot.
#[test]
fn stm32f103_image_jumps_under_qemu_in_lockstep() {
    if !required_tools(&["qemu-system-arm"]) {
        return;
    }
    let Some(elf) = required(
        root()
            .join("boards/stm32f103/target-qemu/thumbv7m-none-eabi/release/brail-board-stm32f103"),
        "the STM32F103 image built with `--features qemu`",
    ) else {
        return;
    };
    let out = root().join("target/mcu/stm32f103");
    let run = qemu_run(&elf, &out.join("a"));
    // The clock is held while the host works, the same way whatever the host's timing
    // (qemu.rs), so the runs agree byte for byte over the whole run. (Before the hold was
    // made unconditional, two runs drifted apart by microseconds, sooner on a loaded machine.)
    let again = qemu_run(&elf, &out.join("b"));
    // Both kept (a beside the host build's telemetry.bin, to compare them record by record).
    std::fs::write(out.join("a/telemetry.bin"), &run.telemetry).expect("the chip's telemetry");
    std::fs::write(out.join("b/telemetry.bin"), &again.telemetry).expect("the chip's telemetry");
    let first_diff = run
        .telemetry
        .iter()
        .zip(&again.telemetry)
        .position(|(x, y)| x != y);
    eprintln!("stm32f103: two runs' telemetry first differs at byte {first_diff:?}");
    assert!(
        first_diff.is_none()
            && run.telemetry.len() == again.telemetry.len()
            && run.instructions == again.instructions,
        "two runs give the same telemetry and instruction counts"
    );
    for k in ["max_height_m", "flight_time_s", "displacement_m", "outcome"] {
        assert_eq!(
            run.summary[k], again.summary[k],
            "stm32f103: {k} in both runs"
        );
    }
    let recs = records(&run.telemetry);
    assert!(
        recs.len() > 10,
        "the firmware ran its periods: {}",
        recs.len()
    );
    assert!(!run.instructions.is_empty(), "compute reported");
    let (lo, med, hi) = spread(run.instructions.clone());
    eprintln!(
        "stm32f103: {} periods; compute instructions per period min {lo} median {med} max {hi}",
        run.instructions.len()
    );
    print_by_phase("stm32f103", "instructions", &recs, &run.instructions);
    // After each SYNC_WRITE: the prediction for the next period (one per compute part, the
    // last one perhaps cut by the end of the run).
    assert!(
        run.prediction.len().abs_diff(run.instructions.len()) <= 1,
        "a prediction per period: {} predictions, {} compute parts",
        run.prediction.len(),
        run.instructions.len()
    );
    let whole: Vec<u32> = run
        .instructions
        .iter()
        .zip(&run.prediction)
        .map(|(c, p)| c + p)
        .collect();
    let (plo, pmed, phi) = spread(run.prediction.clone());
    eprintln!("stm32f103: prediction instructions per period min {plo} median {pmed} max {phi}");
    print_by_phase(
        "stm32f103 compute + prediction",
        "instructions",
        &recs,
        &whole,
    );
    // The painted window is 7 KB of the machine's 8 (boards/stm32f103/src/qemu.rs,
    // STACK_WINDOW): a peak of 7 KB means the paint is all gone (or never went on), not a
    // measurement. The STM32F103CB of the OpenCM9.04 has 20 KB of RAM and the image no statics.
    eprintln!(
        "stm32f103: stack peak {} bytes below the initial SP (measured: painted window 7168 B)",
        run.stack_peak
    );
    assert!(
        run.stack_peak > 0 && run.stack_peak < 7 * 1024,
        "the stack's high-water mark is measured inside the painted window: {}",
        run.stack_peak
    );
    // -icount shift=0: one instruction per ns of virtual time.
    let per_period: Vec<u32> = run.instructions.iter().map(|n| (n + 500) / 1000).collect();
    assert_clock_holds_compute("stm32f103", &recs, &per_period);
    let host = host_jumps(&out, &per_period);
    judge("stm32f103", &run.summary, &host, &recs);
}
