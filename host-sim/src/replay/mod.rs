//! `brail replay`: a capture of the servo bus, decoded, rebuilt into per-period servo
//! readings, and run through the firmware exactly as on the robot (the same `Firmware::period`
//! in f32); the commands it computes are compared with the ones logged in each SYNC_WRITE,
//! and the telemetry it computes with the records logged alongside ([`telemetry`]).

pub mod into_sim;
pub mod telemetry;

use crate::capture::frames::{self, Period};
use crate::capture::Capture;
use crate::hil::FirmwareOverBus;
use brail_firmware::io::{ServoFeedback, ServoReadings, TorqueRequest};
use brail_firmware::telemetry::TelemetryRecord;
use serde::Serialize;
use telemetry::TelemetryComparison;

/// The firmware's period, s (Section VI-B).
const PERIOD_S: f64 = 0.01;

/// One replayed period.
#[derive(Clone, Debug, Serialize)]
pub struct ReplayRow {
    pub index: usize,
    /// Time of the period's first READ, s.
    pub t: f64,
    pub phase: String,
    /// The same, as the trace's gait phase.
    #[serde(skip)]
    pub gait_phase: brail_firmware::gait::GaitPhase,
    pub servos_read: usize,
    pub logged: [Option<u16>; 6],
    pub recomputed: [u16; 6],
    /// The telemetry record logged in this period, if the capture has them.
    #[serde(skip)]
    pub logged_telemetry: Option<TelemetryRecord>,
    /// The record the replay computed, on the telemetry grid.
    #[serde(skip)]
    pub recomputed_telemetry: TelemetryRecord,
}

/// A divergence between the logged and the recomputed command.
#[derive(Clone, Debug, Serialize)]
pub struct Divergence {
    pub period: usize,
    pub id: u8,
    pub logged: u16,
    pub recomputed: u16,
    /// |Δ torque| of that servo, N·m, at the stall torque the firmware assumes.
    pub torque_nm: f64,
}

/// summary.json of a replay.
#[derive(Clone, Debug, Serialize)]
pub struct ReplaySummary {
    pub packets: usize,
    pub periods: usize,
    pub checksum_errors: usize,
    pub timeouts: usize,
    pub unexpected_replies: usize,
    /// Instructions that expected a reply and got none, plus replies nobody asked for.
    pub unpaired: usize,
    pub max_torque_divergence_nm: f64,
    pub divergences: usize,
    pub phases: Vec<String>,
    pub landing_prediction: Option<serde_json::Value>,
    /// The logged telemetry against the recomputed (None: the capture has no records).
    pub telemetry: Option<TelemetryComparison>,
    pub warnings: Vec<String>,
    pub issues: Vec<frames::BusIssue>,
}

pub struct Replay {
    /// The control loop's periods, from the first that read every servo (one per row).
    pub periods: Vec<Period>,
    pub rows: Vec<ReplayRow>,
    pub divergences: Vec<Divergence>,
    pub summary: ReplaySummary,
}

/// Replays `capture` through `fw` (configured as the robot was).
pub fn replay(capture: &Capture, mut fw: FirmwareOverBus) -> Replay {
    let decoded = frames::decode(capture);
    let periods = frames::periods(&decoded);
    // The control loop's periods: from the first one that read every servo (start-up
    // traffic before it carries no feedback).
    let first = periods.iter().position(|p| p.feedback.len() == 6);
    let (mut rows, mut divergences) = (Vec::new(), Vec::new());
    let mut phases: Vec<String> = Vec::new();
    let stall = rated_stall();
    let logged_tm = telemetry::logged(capture);
    let mut tm = (!logged_tm.is_empty()).then(|| TelemetryComparison::new(logged_tm.len()));
    if let Some(first) = first {
        let t0 = periods[first].t;
        let ps = &periods[first..];
        for (index, p) in ps.iter().enumerate() {
            let t = ((p.t - t0) / PERIOD_S).round() * PERIOD_S;
            let out = fw.period_from(t, readings(p));
            let recomputed = match out.actuator.torque {
                TorqueRequest::Disable => [0; 6],
                _ => out.actuator.moving_speed,
            };
            let logged: [Option<u16>; 6] = core::array::from_fn(|i| {
                p.commands
                    .iter()
                    .find(|(id, _)| *id as usize == i + 1)
                    .map(|c| c.1)
            });
            for (i, (l, r)) in logged.iter().zip(recomputed).enumerate() {
                if let Some(l) = *l {
                    if l != r {
                        let d = (fraction(l) - fraction(r)).abs() * stall;
                        divergences.push(Divergence {
                            period: index,
                            id: i as u8 + 1,
                            logged: l,
                            recomputed: r,
                            torque_nm: d,
                        });
                    }
                }
            }
            let phase = format!("{:?}", fw.firmware.phase());
            if phases.last() != Some(&phase) {
                phases.push(phase.clone());
            }
            let next_t = ps.get(index + 1).map_or(f64::INFINITY, |n| n.t);
            let logged_telemetry = telemetry::in_period(&logged_tm, p.t, next_t);
            let recomputed_telemetry = telemetry::on_grid(&out.telemetry);
            if let (Some(c), Some(l)) = (tm.as_mut(), &logged_telemetry) {
                c.add(index, l, &recomputed_telemetry);
            }
            rows.push(ReplayRow {
                index,
                t: p.t,
                phase,
                gait_phase: crate::sil::gait_phase(fw.firmware.phase()),
                servos_read: p.feedback.len(),
                logged,
                recomputed,
                logged_telemetry,
                recomputed_telemetry,
            });
        }
    }
    let summary = ReplaySummary {
        packets: decoded.packets.len(),
        periods: rows.len(),
        checksum_errors: decoded.count("checksum"),
        timeouts: decoded.count("timeout"),
        unexpected_replies: decoded.count("unexpected_reply"),
        unpaired: decoded.count("timeout") + decoded.count("unexpected_reply"),
        max_torque_divergence_nm: divergences.iter().map(|d| d.torque_nm).fold(0.0, f64::max),
        divergences: divergences.len(),
        phases,
        landing_prediction: fw.firmware.landing().map(|l| {
            serde_json::json!({
                "theta1_0": l.theta1, "sigma_0": l.sigma, "sigma_bound": l.sigma_bound,
                "stable": l.stable,
            })
        }),
        telemetry: tm,
        warnings: capture.warnings.clone(),
        issues: decoded.issues.iter().take(50).cloned().collect(),
    };
    Replay {
        periods: first.map_or(Vec::new(), |f| periods[f..].to_vec()),
        rows,
        divergences,
        summary,
    }
}

/// The stall torque commands are turned into torque at: the default rating, 6.4 N·m at
/// 18 V (`joints::StallTorque::PAPER`, the firmware's nominal voltage).
fn rated_stall() -> f64 {
    brail_firmware::joints::StallTorque::PAPER.at(18.0) as f64
}

/// The joint torques (θ2, θ3, θ4) six Moving Speed values give at [`rated_stall`]: each
/// servo's fraction of it, into the joint frame by the calibration, summed per joint; NaN
/// for a joint with a servo missing. `commands` is indexed by ID − 1, as [`ReplayRow`].
pub fn joint_torques(commands: &[Option<u16>; 6]) -> [f64; 3] {
    use brail_firmware::joints::CALIBRATION;
    let mut tau = [0.0; 3];
    for cal in &CALIBRATION {
        let c = commands.get(cal.id as usize - 1).copied().flatten();
        let servo = c.map_or(f64::NAN, |c| fraction(c) * rated_stall());
        tau[cal.joint.index()] += cal.to_joint(1.0) as f64 * servo;
    }
    tau
}

/// A wheel-mode command as a signed fraction of the available torque.
fn fraction(raw: u16) -> f64 {
    brail_protocol::units::wheel_command_to_fraction(raw) as f64
}

/// The period's readings in ID order 1..=6 (the calibration table's order).
fn readings(p: &Period) -> ServoReadings {
    let mut r = ServoReadings::default();
    for i in 0..6 {
        // The last reply of the period: a retried READ supersedes the first.
        let id = i as u8 + 1;
        if let Some((_, f)) = p.feedback.iter().rev().find(|(fid, _)| *fid == id) {
            r.feedback[i] = Some(ServoFeedback {
                present_position: f.present_position,
                present_speed: f.present_speed,
                present_load: f.present_load,
            });
            // As the master counts it, whole µs from the period's first byte: rounded, so that
            // a logic analyser's sample grid (41.7 ns at 24 MHz) gives the master's value.
            // Where the capture does not tell, the nominal schedule stays.
            if let Some(end) = f.request_end {
                let us = ((end - p.t) * 1e6).round().clamp(0.0, u16::MAX as f64);
                r.request_us[i] = us as u16;
            }
        }
        r.voltage[i] = p
            .voltage
            .iter()
            .rev()
            .find(|(vid, _)| *vid == id)
            .map(|v| v.1);
    }
    r
}

/// replay.csv: one row per period.
pub fn csv(r: &Replay) -> String {
    use std::fmt::Write as _;
    let mut s = String::from("index,t,phase,servos_read");
    for id in 1..=6 {
        let _ = write!(s, ",logged_{id},recomputed_{id}");
    }
    s.push_str(",logged_phase,logged_theta1,recomputed_theta1\n");
    for row in &r.rows {
        let _ = write!(
            s,
            "{},{:.6},{},{}",
            row.index, row.t, row.phase, row.servos_read
        );
        for (l, c) in row.logged.iter().zip(row.recomputed) {
            let _ = write!(s, ",{},{c}", l.map_or(String::new(), |v| v.to_string()));
        }
        let (phase, theta1) = row
            .logged_telemetry
            .map_or((String::new(), String::new()), |l| {
                (format!("{:?}", l.phase), l.theta1.to_string())
            });
        let _ = writeln!(s, ",{phase},{theta1},{}", row.recomputed_telemetry.theta1);
    }
    s
}
