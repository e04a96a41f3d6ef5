//! `brail replay` on the byte-level jump's own capture: the telemetry logged alongside, the
//! plant driven by the logged commands (`--into-sim`), the figure, and bad input.

use brail_host_sim::capture::{text, Capture, Direction};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn brail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_brail"))
        .args(args)
        .output()
        .expect("run brail")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("brail-replay-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// One `brail jump --controller firmware-bus --capture` for every test: (capture, the
/// jump's summary.json).
fn hil_capture() -> &'static (PathBuf, serde_json::Value) {
    static RUN: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    RUN.get_or_init(|| {
        let d = dir("hil");
        let cap = d.join("jump.cap");
        ok(brail(&[
            "jump",
            "--controller",
            "firmware-bus",
            "--no-plots",
            "--capture",
            cap.to_str().unwrap(),
            "--out",
            d.join("jump").to_str().unwrap(),
        ]));
        (cap, read_json(&d.join("jump/summary.json")))
    })
}

/// `brail replay FILE ARGS --out DIR`: summary.json.
fn replay(file: &Path, args: &[&str], out: &Path) -> serde_json::Value {
    let mut a = vec![
        "replay",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(args);
    ok(brail(&a));
    read_json(&out.join("summary.json"))
}

/// Index of the first replayed period in the firmware's touchdown phase (replay.csv).
fn touchdown_period(out: &Path) -> u64 {
    let csv = std::fs::read_to_string(out.join("replay.csv")).unwrap();
    let row = csv
        .lines()
        .skip(1)
        .find(|l| l.split(',').nth(2) == Some("Touchdown"));
    row.unwrap().split(',').next().unwrap().parse().unwrap()
}

fn rewrite(cap: &Capture, path: &Path) {
    std::fs::write(path, text::write(cap, "brail capture v2\ntest")).unwrap();
}

fn load(path: &Path) -> Capture {
    text::read(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The jump's capture replayed through the firmware: every period comes back and the
/// recomputed commands equal the logged ones (same code, same inputs); a missing file, a
/// file with nothing decodable and a wrong or unknown format flag fail without a panic.
#[test]
fn capture_and_replay_round_trip() {
    let (cap, jump) = hil_capture();
    let out = dir("round-trip");
    let r = replay(cap, &[], &out);
    let s = &r["summary"];
    assert_eq!(s["periods"], jump["bus"]["periods"]);
    assert_eq!(s["divergences"], 0);
    assert_eq!(s["checksum_errors"], 0);
    assert!(s["phases"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p == "Flight"));
    let csv = std::fs::read_to_string(out.join("replay.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + s["periods"].as_u64().unwrap() as usize
    );
    let garbage = out.join("garbage.cap");
    std::fs::write(&garbage, "not a capture\n").unwrap();
    for args in [
        vec!["replay", "/nonexistent/capture.cap"],
        vec!["replay", garbage.to_str().unwrap()],
        vec!["replay", cap.to_str().unwrap(), "--format", "sigrok"],
        vec!["replay", cap.to_str().unwrap(), "--format", "nonsense"],
    ] {
        let o = brail(&args);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The logged telemetry is what the replay recomputes, record for record; a record altered
/// in the file (θ1 estimate +0.01 rad, phase Fault, CRC redone) is seen in that period.
#[test]
fn logged_telemetry_is_compared_with_the_recomputed() {
    use brail_firmware::supervisor::Phase;
    use brail_firmware::telemetry::decode;
    let (cap, jump) = hil_capture();
    let out = dir("tm");
    let s = replay(cap, &["--no-plots"], &out);
    let t = &s["summary"]["telemetry"];
    assert_eq!(t["telemetry_records"], jump["bus"]["periods"]);
    assert_eq!(t["periods_compared"], jump["bus"]["periods"]);
    assert_eq!(t["phase_mismatches"], 0);
    assert_eq!(t["max_theta1_estimate_divergence_rad"], 0.0);
    assert_eq!(t["max_commanded_torque_divergence_nm"], 0.0);
    let mut c = load(cap);
    let run = c
        .runs
        .iter_mut()
        .filter(|r| r.direction == Direction::Telemetry)
        .nth(100)
        .unwrap();
    let mut rec = decode(&run.bytes).unwrap();
    rec.theta1 += 0.01;
    rec.phase = Phase::Fault;
    run.bytes = rec.to_bytes().to_vec();
    let altered = out.join("altered.cap");
    rewrite(&c, &altered);
    let s = replay(&altered, &["--no-plots"], &out);
    let t = &s["summary"]["telemetry"];
    assert_eq!(t["phase_mismatches"], 1);
    assert_eq!(t["first_phase_mismatch_period"], 100);
    let d = t["max_theta1_estimate_divergence_rad"].as_f64().unwrap();
    // 1e-4 rad: the record's θ1 resolution (docs/firmware.md §7).
    assert!((d - 0.01).abs() <= 1.5e-4, "{d}");
    let _ = std::fs::remove_dir_all(&out);
}

/// The plant driven by the jump's own logged commands follows the logged motion: from the
/// gait's posture (the state the HIL jump started in) within 0.03 rad over the whole capture
/// (measured 0.019 rad max, 0.0023 rms; the peak is the takeoff, where the servos' 1 ms
/// register refresh alone is worth 0.02 rad); from the posture read in the first period
/// through the landing and 0.2 s on, with the impact within 1 ms of the HIL jump's
/// (measured 0.2 ms; it passes 0.05 rad 0.52 s after the touchdown, then falls: open loop,
/// standing on the foot is unstable).
#[test]
fn into_sim_reproduces_the_logged_jump() {
    let (cap, jump) = hil_capture();
    let out = dir("sim");
    let s = replay(cap, &["--into-sim", "--start", "posture"], &out);
    let sim = &s["into_sim"];
    assert_eq!(sim["periods_compared"], jump["bus"]["periods"]);
    let max = sim["max_joint_angle_divergence_rad"].as_f64().unwrap();
    let rms = sim["rms_joint_angle_divergence_rad"].as_f64().unwrap();
    assert!(max < 0.03 && rms < 0.005, "max {max}, rms {rms}");
    assert!(sim["first_period_over_0_05_rad"].is_null());
    assert_eq!(sim["landed_stable"], true);
    let touchdown = touchdown_period(&out);
    let csv = std::fs::read_to_string(out.join("into_sim.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + sim["periods"].as_u64().unwrap() as usize
    );
    let t0: f64 = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    // Same plant, same torques: the same impact, to within a plant step (measured 1e-9 s).
    let impact = sim["impact_time_s"].as_f64().unwrap() - t0;
    // The HIL jump's clock starts the stand-up preamble before its first period.
    let logged = jump["impact_time_s"].as_f64().unwrap() + brail_host_sim::sil::PREAMBLE_S;
    assert!((impact - logged).abs() < 1e-4, "{impact} vs {logged}");
    let s = replay(cap, &["--into-sim", "--no-plots"], &out);
    let sim = &s["into_sim"];
    let over = sim["first_period_over_0_05_rad"]
        .as_u64()
        .unwrap_or(u64::MAX);
    assert!(
        over > touchdown + 20,
        "over at {over}, touchdown at {touchdown}"
    );
    let impact = sim["impact_time_s"].as_f64().unwrap() - t0;
    // The HIL jump's clock starts the stand-up preamble before its first period.
    let logged = jump["impact_time_s"].as_f64().unwrap() + brail_host_sim::sil::PREAMBLE_S;
    assert!((impact - logged).abs() < 1e-3, "{impact} vs {logged}");
    let _ = std::fs::remove_dir_all(&out);
}

/// The same capture with each SYNC_WRITE's values moved two servos on (the ankles get the
/// knees' commands, and so on), checksums redone: the plant goes elsewhere before the jump
/// lands.
#[test]
fn into_sim_with_scrambled_commands_diverges() {
    let (cap, _) = hil_capture();
    let out = dir("scrambled");
    let touchdown = touchdown_period(&{
        replay(cap, &["--no-plots"], &out);
        out.clone()
    });
    let mut c = load(cap);
    for r in c.runs.iter_mut().filter(|r| r.direction == Direction::Tx) {
        scramble_sync_write(&mut r.bytes);
    }
    let scrambled = out.join("scrambled.cap");
    rewrite(&c, &scrambled);
    let s = replay(&scrambled, &["--into-sim", "--start", "posture"], &out);
    let sim = &s["into_sim"];
    let over = sim["first_period_over_0_05_rad"].as_u64().unwrap();
    assert!(over < touchdown, "over at {over}, touchdown at {touchdown}");
    assert!(sim["max_joint_angle_divergence_rad"].as_f64().unwrap() > 0.2);
    let _ = std::fs::remove_dir_all(&out);
}

/// A SYNC_WRITE of Moving Speed to six servos (FF FF FE LEN 83 20 02, six ID/lo/hi, CHK):
/// the values rotated by two entries, the checksum recomputed.
fn scramble_sync_write(b: &mut [u8]) {
    if b.len() != 26 || b[2..7] != [0xFE, 22, 0x83, 0x20, 0x02] {
        return;
    }
    let values: Vec<[u8; 2]> = (0..6).map(|k| [b[8 + 3 * k], b[9 + 3 * k]]).collect();
    for k in 0..6 {
        let v = values[(k + 2) % 6];
        b[8 + 3 * k] = v[0];
        b[9 + 3 * k] = v[1];
    }
    let sum: u32 = b[2..25].iter().map(|&x| x as u32).sum();
    b[25] = !(sum as u8);
}

/// replay.png is a PNG of the figure's size: three torque panels, six with --into-sim.
#[test]
fn replay_png_is_written_with_its_panels() {
    let (cap, _) = hil_capture();
    let out = dir("png");
    for (args, panels) in [(vec![], 3), (vec!["--into-sim"], 6)] {
        replay(cap, &args, &out);
        let png = std::fs::read(out.join("replay.png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&png[12..16], b"IHDR");
        let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
        let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
        assert_eq!(
            (w, h),
            brail_host_sim::plots::replay::replay_figure_size(panels)
        );
        assert!(
            png.len() > 20_000,
            "a figure, not a blank: {} bytes",
            png.len()
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// --into-sim on a capture without a control period, or without commands, fails with a
/// message; a truncated telemetry line is skipped with its line number; none panics.
#[test]
fn bad_input_for_into_sim_and_telemetry() {
    let out = dir("bad");
    let ping = out.join("ping.cap");
    std::fs::write(&ping, "(0.1) TX FFFF010201FB\n(0.1006) RX FFFF010200FC\n").unwrap();
    let no_commands = out.join("reads.cap");
    std::fs::write(
        &no_commands,
        (1..=6)
            .map(|id| {
                let read = [0xFF, 0xFF, id, 4, 2, 36, 6];
                let chk = !(read[2..].iter().map(|&x| x as u32).sum::<u32>() as u8);
                let reply = [0xFF, 0xFF, id, 8, 0, 0, 2, 0, 0, 0, 0];
                let rchk = !(reply[2..].iter().map(|&x| x as u32).sum::<u32>() as u8);
                let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02X}")).collect::<String>();
                format!(
                    "({t:.6}) TX {}{chk:02X}\n({t2:.6}) RX {}{rchk:02X}\n",
                    hex(&read),
                    hex(&reply),
                    t = 0.1 + id as f64 * 1e-3,
                    t2 = 0.1 + id as f64 * 1e-3 + 1e-4
                )
            })
            .collect::<String>(),
    )
    .unwrap();
    for (file, says) in [
        (&ping, "no control period"),
        (&no_commands, "no SYNC_WRITE"),
    ] {
        let o = brail(&[
            "replay",
            file.to_str().unwrap(),
            "--into-sim",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{file:?}");
        assert!(err.contains(says) && !err.contains("panicked"), "{err}");
    }
    let (cap, _) = hil_capture();
    let mut lines: Vec<String> = std::fs::read_to_string(cap)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    let n = lines.iter().position(|l| l.contains(") TM ")).unwrap();
    let keep = lines[n].len() - 6;
    lines[n].truncate(keep);
    let cut = out.join("cut.cap");
    std::fs::write(&cut, lines.join("\n")).unwrap();
    let o = ok(brail(&[
        "replay",
        cut.to_str().unwrap(),
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("line {}: telemetry record of 77 bytes", n + 1)),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
