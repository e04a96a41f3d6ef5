//! The `brail` command-line contracts: JSON keys, output files, and clear failures.

use std::process::Command;

/// A JSON file the command wrote.
fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Runs `brail jump ARGS --no-plots --out DIR` in a fresh temporary DIR named after `tag`,
/// asserts it succeeded, and returns DIR and its summary.json (the caller removes DIR).
fn jump_run(tag: &str, args: &[&str]) -> (std::path::PathBuf, serde_json::Value) {
    let dir = std::env::temp_dir().join(format!("brail-cli-{tag}-{}", std::process::id()));
    let mut all = vec!["jump"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--no-plots", "--out", dir.to_str().unwrap()]);
    let out = brail(&all);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = read_json(&dir.join("summary.json"));
    (dir, summary)
}

fn brail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_brail"))
        .args(args)
        .output()
        .expect("run brail")
}

#[test]
fn model_prints_the_documented_json() {
    let out = brail(&[
        "model",
        "--theta",
        "0.1063,2.0276,-0.9337,0.5272",
        "--theta-dot",
        "-1.9108,-2.4983,5.2413,-1.8405",
        "--cm-dot",
        "0.2275,-0.5",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "x_cm", "y_cm", "M_s", "V_s", "G_s", "sigma", "x_cm0", "y_cm0", "K1", "K2", "K3", "impact",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    let m = v["M_s"].as_array().unwrap();
    assert_eq!(m.len(), 4);
    assert!(m.iter().all(|r| r.as_array().unwrap().len() == 4));
    assert_eq!(v["impact"]["theta_dot"].as_array().unwrap().len(), 4);
    // M_s is symmetric in the output too.
    assert_eq!(m[0][3], m[3][0]);
}

#[test]
fn bad_arguments_fail_with_a_message_not_a_panic() {
    for args in [
        &["model", "--theta", "1,2,3"][..],
        &["model", "--theta", "a,b,c,d"],
        &["model", "--theta", "nan,0,0,0"],
        &["jump", "--dt", "-1"],
        &["jump", "--duration", "0"],
        &["jump", "--scenario", "nonsense"],
        &["jump", "--controller", "nonsense"],
        &["jump", "--actuator-lag", "-1"],
        &["jump", "--supply-voltage", "0"],
        &["jump", "--period", "0.5"],
        &["jump", "--tick-phases-us", "1,2,3"],
        &["jump", "--tick-phases-us", "0,0,0,0,0,1000"],
        &["jump", "--compute-trace", "/no/such/file"],
        &["jump", "--compute-us", "12000"],
        &["jump", "--post-write-us", "1000"],
        &["jump", "--compute-by-phase", "1,2,3"],
        &["jump", "--overrun-factor", "0.5"],
        &["no-such-command"],
    ] {
        let out = brail(args);
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !err.is_empty() && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn jump_writes_summary_and_trace() {
    let (dir, s) = jump_run(
        "jump",
        &["--scenario", "paper-takeoff-state", "--duration", "1.0"],
    );
    for key in [
        "controller",
        "plant_dt_s",
        "takeoff_time_s",
        "impact_time_s",
        "flight_time_s",
        "state_takeoff",
        "state_pre_impact",
        "state_post_impact",
        "state_final",
        "sigma_post_impact",
        "tau1_peak_nm",
        "max_height_m",
        "displacement_m",
        "landed_stable",
        "grf_violations",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    // The firmware (SIL) is the default controller.
    assert_eq!(s["controller"], "firmware");
    for key in [
        "controller_rate_hz",
        "observer_theta1_rms_rad",
        "observer_theta1_max_err_rad",
        "controller_details",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert!((s["controller_rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-3);
    assert!(s["observer_theta1_rms_rad"].as_f64().is_some());
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let header = trace.lines().next().unwrap();
    assert!(header.starts_with("t,phase,") && header.contains("grf_toe_y"));
    assert!(header.ends_with(",theta1_est"));
    // (the 100 Hz landing of this scenario falls, docs/firmware.md §SIL: the trace ends early)
    assert!(trace.lines().count() > 100);
    // The firmware's telemetry: 80-byte records, one per period, that decode.
    let bin = std::fs::read(dir.join("telemetry.bin")).unwrap();
    assert_eq!(bin.len() % brail_firmware::telemetry::RECORD_LEN, 0);
    let records = bin.len() / brail_firmware::telemetry::RECORD_LEN;
    assert!(records >= 10, "{records} records");
    for r in bin.chunks(brail_firmware::telemetry::RECORD_LEN) {
        assert!(brail_firmware::telemetry::decode(r).is_ok());
    }
    assert!(std::fs::read_to_string(dir.join("telemetry.csv"))
        .unwrap()
        .starts_with("seq,time_us,phase"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn jump_with_the_ideal_controller_reports_it() {
    let (dir, s) = jump_run(
        "ideal",
        &[
            "--controller",
            "ideal",
            "--scenario",
            "paper-takeoff-state",
            "--duration",
            "0.4",
        ],
    );
    assert_eq!(s["controller"], "ideal");
    assert!(s["observer_theta1_rms_rad"].is_null());
    assert!((s["controller_rate_hz"].as_f64().unwrap() - 1e4).abs() < 1e-3);
    assert!(!dir.join("telemetry.bin").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The main job: `brail jump` with its defaults (the firmware byte for byte over the emulated
/// bus at 100 Hz, default gait, geared servos) takes off, flies about 0.025 m and lands into
/// the standing posture. The observer's θ1 error over the 3 s (measured 0.021 rad rms, most of
/// it the heel-first contact, docs/firmware.md §8) is bounded as a regression guard.
#[test]
fn the_default_jump_lands() {
    let (dir, s) = jump_run("default", &["--duration", "3.0"]);
    assert_eq!(s["controller"], "firmware-bus");
    assert_eq!(s["landed_stable"], true, "{}", s["outcome"]);
    let h = s["max_height_m"].as_f64().unwrap();
    assert!((h - 0.025).abs() < 0.2 * 0.025, "height {h}");
    let rms = s["observer_theta1_rms_rad"].as_f64().unwrap();
    assert!(rms < 0.03, "observer θ1 rms {rms}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The firmware byte for byte: its bus master on the virtual RS-485 wire with six emulated
/// RX-64s closes the loop on the plant, jumps and lands; the bus keeps within 1.1× of the
/// pure byte time.
#[test]
fn the_firmware_over_the_bus_jumps_and_lands() {
    let (dir, s) = jump_run("fwbus", &["--controller", "firmware-bus"]);
    assert_eq!(s["controller"], "firmware-bus");
    assert_eq!(s["landed_stable"], true, "{}", s["outcome"]);
    let h = s["max_height_m"].as_f64().unwrap();
    assert!((h - 0.025).abs() < 0.2 * 0.025, "height {h}");
    let bus = &s["bus"];
    let ratio = bus["mean_bus_time_us"].as_f64().unwrap() / bus["wire_min_us"].as_f64().unwrap();
    assert!(ratio <= 1.1, "bus time {ratio}× the wire minimum");
    assert_eq!(bus["timeouts"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A chip-paced byte-level jump (`--chip-pacing`): with work that runs past the 10 ms tick
/// the periods stretch to it and the firmware latches OVERRUN; with the check raised
/// (`--overrun-factor`) it does not; with work inside the period the pacing changes nothing.
#[test]
fn a_chip_paced_jump_keeps_the_chips_periods() {
    let intervals = |dir: &std::path::Path| -> Vec<u64> {
        let csv = std::fs::read_to_string(dir.join("telemetry.csv")).unwrap();
        let t: Vec<u64> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
            .collect();
        t.windows(2).map(|w| w[1] - w[0]).collect()
    };
    let base = [
        "--controller",
        "firmware-bus",
        "--duration",
        "0.3",
        "--chip-pacing",
    ];
    let slow = [
        &base[..],
        &["--compute-us", "14000", "--post-write-us", "500"],
    ]
    .concat();
    let (dir, s) = jump_run("paced-slow", &slow);
    let gaps = intervals(&dir);
    // READs and SYNC_WRITE (≈ 1.7 ms) + 14 ms + 0.5 ms, every period: over 1.5 × 10 ms.
    assert!(
        gaps.iter().all(|&g| (16_000..16_500).contains(&g)),
        "{gaps:?}"
    );
    let overrun = 1 << 4; // FaultFlags::OVERRUN
    assert_eq!(s["controller_details"]["first_fault"]["flags"], overrun);
    let _ = std::fs::remove_dir_all(&dir);
    let tolerant = [&slow[..], &["--overrun-factor", "10"]].concat();
    let (dir, s) = jump_run("paced-tolerant", &tolerant);
    let flags = s["controller_details"]["first_fault"]["flags"]
        .as_u64()
        .unwrap_or(0);
    assert_eq!(flags & overrun, 0, "{s}");
    let _ = std::fs::remove_dir_all(&dir);
    let fast = [&base[..], &["--compute-us", "3000"]].concat();
    let (dir_a, paced) = jump_run("paced-fast", &fast);
    let fixed_args = [
        "--controller",
        "firmware-bus",
        "--duration",
        "0.3",
        "--compute-us",
        "3000",
    ];
    let (dir_b, fixed) = jump_run("fixed-fast", &fixed_args);
    assert!(intervals(&dir_a).iter().all(|&g| g == 10_000));
    for k in ["max_height_m", "outcome", "state_final"] {
        assert_eq!(paced[k], fixed[k], "{k}");
    }
    let _ = std::fs::remove_dir_all(&dir_a);
    let _ = std::fs::remove_dir_all(&dir_b);
}

#[test]
fn fixtures_replay_in_every_format() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/");
    let mut counts = Vec::new();
    for args in [
        vec!["jump-start.saleae1.csv"],
        vec!["jump-start.saleae2.csv"],
        vec![
            "jump-start.sigrok.txt",
            "--format",
            "sigrok",
            "--sample-rate",
            "24e6",
        ],
        vec!["jump-noise-1e-3.cap"],
    ] {
        let dir = std::env::temp_dir().join(format!(
            "brail-fixture-{}-{}",
            std::process::id(),
            counts.len()
        ));
        let file = format!("{root}{}", args[0]);
        let mut a = vec!["replay", file.as_str(), "--out", dir.to_str().unwrap()];
        a.extend(&args[1..]);
        let out = brail(&a);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = read_json(&dir.join("summary.json"));
        let s = &r["summary"];
        assert!(
            s["checksum_errors"].as_u64().unwrap() > 0,
            "{args:?}: the noise is reported"
        );
        counts.push((
            s["packets"].as_u64().unwrap(),
            s["periods"].as_u64().unwrap(),
        ));
        // A stale fixture (the firmware changed since) diverges: fixtures/regenerate.sh.
        if args[0].ends_with(".cap") {
            assert_eq!(s["periods"], 532, "30 ms preamble + 5.29 s at 100 Hz");
            let d = s["max_torque_divergence_nm"].as_f64().unwrap();
            assert!(d < 0.05, "{d} N·m: run fixtures/regenerate.sh?");
        } else {
            assert_eq!(s["divergences"], 0, "{args:?}: run fixtures/regenerate.sh?");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    // The three importers agree packet for packet.
    assert!(
        counts[0] == counts[1] && counts[1] == counts[2],
        "{counts:?}"
    );
}

/// Sweeps run the firmware too, over the servo lag: the default gait at the default lag
/// lands and flies about its design height; the ideal controller refuses a lag axis.
#[test]
fn sweep_runs_the_firmware_over_actuator_lag() {
    let dir = std::env::temp_dir().join(format!("brail-sweep-fw-{}", std::process::id()));
    let out = brail(&[
        "sweep",
        "--controller",
        "firmware",
        "--actuator-lag",
        "0.002,0.004",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 2);
    let default = rows
        .iter()
        .find(|r| r[col("actuator_lag")] == "0.004")
        .unwrap();
    assert_eq!(default[col("landed_stable")], "1");
    let h: f64 = default[col("max_height_m")].parse().unwrap();
    assert!((h - 0.025).abs() < 0.2 * 0.025, "height {h}");
    let out = brail(&[
        "sweep",
        "--actuator-lag",
        "0.004",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `brail … | head`: a reader that goes away ends brail quietly (status 141, as SIGPIPE
/// would), not with a panic.
#[test]
fn a_closed_stdout_ends_quietly() {
    use std::process::Stdio;
    let dir = std::env::temp_dir().join(format!("brail-cli-pipe-{}", std::process::id()));
    let mut child = Command::new(env!("CARGO_BIN_EXE_brail"))
        .args([
            "jump",
            "--controller",
            "firmware",
            "--duration",
            "0.5",
            "--no-plots",
        ])
        .args(["--out", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run brail");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
