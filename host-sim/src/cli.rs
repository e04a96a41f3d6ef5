//! Command-line interface of `brail`. Bad arguments give a message and a non-zero exit.

use crate::ideal::IdealController;
use crate::jump::{self, run_ideal, RunOptions};
use crate::plant::{Plant, PlantConfig};
use crate::report;
use crate::scenario::{Scenario, ScenarioName};
use crate::sil::{self, servos::ServoModel, FirmwareController};
use anyhow::{bail, Context, Result};
use brail_firmware::control::GainMapping;
use brail_firmware::joints::RateSource;
use brail_firmware::model::{Configuration, DampingForm, Model, Params};
use brail_firmware::supervisor::PhaseSwitching;
use brail_firmware::FirmwareConfig;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "brail", version, about = "BRAIL 2.0 simulator and tools")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate the model at one state and print it as JSON.
    Model(ModelArgs),
    /// Simulate a whole jump and write summary.json, trace.csv and figures.
    Jump(JumpArgs),
    /// Design a jump gait by the method of Section IV and write it as a gait file.
    Gait(Box<crate::gait_cli::GaitArgs>),
    /// Landing stability analysis of a touchdown state (Section V; docs/stability.md).
    Analyze(Box<crate::analysis::cli::AnalyzeArgs>),
    /// Parameter sweeps of whole jumps, run in parallel (docs/stability.md §Sweeps).
    Sweep(Box<crate::sweep::cli::SweepArgs>),
    /// Replay a capture of the servo bus through the firmware (docs/capture.md).
    Replay(ReplayArgs),
    /// Serve six emulated RX-64 servos on a pseudo-terminal (--pty) or a serial port.
    Serve(crate::serve::ServeArgs),
}

#[derive(Args)]
struct ModelArgs {
    /// θ1,θ2,θ3,θ4 in rad.
    #[arg(long, value_parser = parse_vec4, allow_hyphen_values = true)]
    theta: [f64; 4],
    /// θ̇1..θ̇4 in rad/s.
    #[arg(long, value_parser = parse_vec4, allow_hyphen_values = true, default_value = "0,0,0,0")]
    theta_dot: [f64; 4],
    /// Flight-phase CM velocity (vx, vy) in m/s: adds the impact map (15)/(17).
    #[arg(long, value_parser = parse_vec2, allow_hyphen_values = true)]
    cm_dot: Option<[f64; 2]>,
    /// Print JSON (the only format; kept for the documented contract).
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerKind {
    /// The firmware at 100 Hz behind simulated RX-64 servos (SIL; docs/firmware.md).
    Firmware,
    /// Law (20) at every plant step with the exact state (the paper's simulation).
    Ideal,
    /// Law (20) with the exact state, sampled at --period, clipped at --torque-limit, through
    /// --actuator-lag (what 100 Hz and the servos cost, without the firmware's estimation).
    IdealSampled,
    /// Byte level: the firmware's bus master, the virtual RS-485 wire and six emulated
    /// RX-64s close the loop at 100 Hz; law (20) on the true state stands in for the
    /// firmware controller (docs/bus.md).
    IdealBus,
    /// Byte level: the firmware itself (host build) ↔ its bus master ↔ the virtual RS-485
    /// wire ↔ six emulated RX-64s ↔ the plant, at 100 Hz (docs/bus.md).
    FirmwareBus,
    /// Byte level, no jump: hold the initial posture with a PD + gravity controller that
    /// uses only the servo feedback read over the bus (tests the feedback path).
    HoldBus,
}

#[derive(Clone, Copy, ValueEnum)]
enum Switching {
    /// Touchdown phase at the gait's touchdown_start (the paper's experiment).
    Schedule,
    /// Touchdown phase at the observed toe touchdown.
    Events,
}

#[derive(Clone, Copy, ValueEnum)]
enum GainsArg {
    /// Sampled gains with the continuous design's poles (z = e^{sT}).
    PoleMatched,
    /// The gait's gains as given.
    Continuous,
}

#[derive(Clone, Copy, ValueEnum)]
enum RatesArg {
    /// Present Speed unless saturated or inconsistent, else the position difference.
    Fused,
    /// Position differences only.
    Position,
    /// Present Speed only.
    Register,
}

#[derive(Clone, Copy, ValueEnum)]
enum Damping {
    /// τ1 = −K4 θ1 − K5 σ, eq. (32).
    Momentum,
    /// τ1 = −k d1² θ1 − D d1² θ̇1, eq. (7).
    AnkleVelocity,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum CaptureFormat {
    /// brail text capture, `(t) TX HEX` (docs/capture.md).
    Text,
    /// brail binary capture (`BRAILCAP`).
    Binary,
    /// Saleae Logic 1.x async serial CSV.
    Saleae1,
    /// Saleae Logic 2 data table CSV.
    Saleae2,
    /// sigrok-cli UART annotations (needs --sample-rate).
    Sigrok,
}

#[derive(Clone, Copy, ValueEnum)]
enum StartArg {
    Feedback,
    Posture,
}

#[derive(Args)]
struct ReplayArgs {
    /// The capture file.
    file: PathBuf,
    /// Its format (default: from the content).
    #[arg(long, value_enum)]
    format: Option<CaptureFormat>,
    /// Sample rate of a sigrok capture, Hz.
    #[arg(long)]
    sample_rate: Option<f64>,
    /// Output directory (replay.csv, summary.json, replay.png).
    #[arg(long, default_value = "out/replay")]
    out: PathBuf,
    /// Also drive the plant with the logged commands and compare its joint angles with the
    /// logged ones (into_sim.csv, summary.json `into_sim`).
    #[arg(long)]
    into_sim: bool,
    /// --into-sim: start on the posture read in the first period, or on the default gait's
    /// initial posture (as `brail jump`).
    #[arg(long, value_enum, default_value = "feedback")]
    start: StartArg,
    /// Skip the PNG figure.
    #[arg(long)]
    no_plots: bool,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FootCmFrom {
    /// 0.085 m from the toe (docs/model.md: the reading of the paper's text and x_CM(0)).
    Toe,
    /// 0.085 m from the ankle (the reading the paper's K1, K2 agree with).
    Ankle,
}

#[derive(Args)]
struct JumpArgs {
    /// Default: firmware-bus (the firmware byte for byte over the emulated bus) from rest,
    /// firmware (in memory, seeded in flight) for a scenario that starts in the air.
    #[arg(long, value_enum)]
    controller: Option<ControllerKind>,
    #[arg(long, value_enum, default_value = "default")]
    scenario: ScenarioName,
    /// Run this gait file (docs/gait.md) from rest instead of the scenario's gait.
    #[arg(long, conflicts_with = "scenario")]
    gait: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/jump")]
    out: PathBuf,
    /// Plant RK4 step, s.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Simulated time, s.
    #[arg(long, default_value_t = RunOptions::default().duration)]
    duration: f64,
    /// Toe friction coefficient for the slip report.
    #[arg(long, default_value_t = PlantConfig::default().friction)]
    friction: f64,
    /// Ankle damper form.
    #[arg(long, value_enum, default_value = "momentum")]
    damping: Damping,
    /// Which end of the foot Table I's foot CM distance is measured from.
    #[arg(long, value_enum, default_value = "toe")]
    foot_cm_from: FootCmFrom,
    /// Byte-level controllers: record every byte on the wire to FILE (text format; `.bin`:
    /// binary; docs/capture.md).
    #[arg(long)]
    capture: Option<PathBuf>,
    /// Skip the PNG figures.
    #[arg(long)]
    no_plots: bool,
    /// Firmware: servo torque time constant, s (Section VI-C: 0.002–0.006).
    #[arg(long, default_value_t = 0.004)]
    actuator_lag: f64,
    /// Firmware: the voltage the firmware assumes before a servo reports one, V.
    #[arg(long, default_value_t = 18.0)]
    nominal_voltage: f64,
    /// Firmware: flight → touchdown switch.
    #[arg(long, value_enum, default_value = "events")]
    switching: Switching,
    /// Firmware: how the gait's gains are used at 100 Hz.
    #[arg(long, value_enum, default_value = "pole-matched")]
    gains: GainsArg,
    /// Firmware: where joint rates come from.
    #[arg(long, value_enum, default_value = "fused")]
    rates: RatesArg,
    /// Firmware: joint torque limit, N·m (two RX-64: 12.8).
    #[arg(long, default_value_t = 12.8)]
    torque_limit: f64,
    /// Firmware: limit the servo torque by its back-EMF (no-load speed 63.7 rpm at 18 V).
    #[arg(long)]
    back_emf: bool,
    /// Firmware: control period, s (Section VI-B: 0.01; a multiple of --dt).
    #[arg(long, default_value_t = 0.01)]
    period: f64,
    /// Firmware: no contact (toe-load / friction) limit on the stance commands.
    #[arg(long)]
    no_contact_limit: bool,
    /// Firmware: a period longer than this many nominal periods latches OVERRUN (torque
    /// off). Raise it to see what a slow chip's control would do (with `--chip-pacing`).
    #[arg(long, default_value_t = 1.5)]
    overrun_factor: f64,
    /// ideal-sampled: the held-heel law in stance instead of the plant's τ1.
    #[arg(long)]
    rigid_heel: bool,
    /// Reflected rotor inertia per joint (both servos), kg·m², in the plant and the
    /// firmware's model. Not in the paper's model: default 0 for the ideal controllers (the
    /// paper's simulation) and GEARED_ROTOR_INERTIA for the firmware (the robot as built;
    /// docs/firmware.md §8).
    #[arg(long)]
    rotor_inertia: Option<f64>,
    #[command(flatten)]
    bus: crate::serve::BusArgs,
}

impl JumpArgs {
    fn controller(&self) -> ControllerKind {
        self.controller.unwrap_or(
            if self.gait.is_none() && self.scenario == ScenarioName::PaperTakeoffState {
                ControllerKind::Firmware
            } else {
                ControllerKind::FirmwareBus
            },
        )
    }
}

/// Reflected gearbox inertia per joint that the firmware SIL gives the robot by default (the
/// robot as built, `Params::as_built`).
pub const GEARED_ROTOR_INERTIA: f64 = brail_firmware::model::params::GEARED_ROTOR_INERTIA;

pub fn run() -> Result<()> {
    let cli = Cli::try_parse().map_err(|e| {
        let _ = e.print();
        if e.use_stderr() {
            anyhow::anyhow!("invalid arguments")
        } else {
            std::process::exit(0)
        }
    })?;
    match cli.command {
        Some(Command::Model(a)) => model_cmd(a),
        Some(Command::Jump(a)) => jump_cmd(a),
        Some(Command::Gait(a)) => crate::gait_cli::gait_cmd(*a),
        Some(Command::Analyze(a)) => crate::analysis::cli::analyze_cmd(*a),
        Some(Command::Sweep(a)) => crate::sweep::cli::sweep_cmd(*a),
        Some(Command::Serve(a)) => crate::serve::serve_cmd(a),
        Some(Command::Replay(a)) => replay_cmd(a),
        None => jump_cmd(JumpArgs::parse_default()),
    }
}

impl FootCmFrom {
    /// Table I with the foot CM read from this end.
    pub fn params(self) -> Params<f64> {
        match self {
            FootCmFrom::Toe => Params::<f64>::table_i(),
            FootCmFrom::Ankle => Params::<f64>::table_i_foot_cm_from_ankle(),
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            FootCmFrom::Toe => "toe",
            FootCmFrom::Ankle => "ankle",
        }
    }
}

impl JumpArgs {
    fn parse_default() -> Self {
        #[derive(Parser)]
        struct Only {
            #[command(flatten)]
            a: JumpArgs,
        }
        Only::parse_from(["brail"]).a
    }
}

fn model_cmd(a: ModelArgs) -> Result<()> {
    let _ = a.json;
    let model = Model::new(&Params::<f64>::table_i());
    let cfg = Configuration::new(&a.theta);
    let d = model.stance_dynamics(&cfg, &a.theta_dot);
    let cm = model.center_of_mass(&cfg);
    let lc = model.landing_constants([a.theta[1], a.theta[2], a.theta[3]]);
    let mut out = serde_json::json!({
        "x_cm": cm[0], "y_cm": cm[1],
        "M_s": d.mass, "V_s": d.coriolis, "G_s": d.gravity,
        "sigma": model.angular_momentum(&cfg, &a.theta_dot),
        "x_cm0": lc.x_cm0, "y_cm0": lc.y_cm0, "K1": lc.k1, "K2": lc.k2, "K3": lc.k3,
    });
    if let Some(v) = a.cm_dot {
        let imp = model
            .impact(&cfg, &a.theta_dot, v)
            .context("impact map: M_s is not positive definite here")?;
        out["impact"] = serde_json::json!({ "theta_dot": imp.theta_dot, "sigma": imp.sigma });
    }
    crate::say!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

fn jump_cmd(a: JumpArgs) -> Result<()> {
    if !(a.dt > 0.0 && a.dt <= 1e-2) {
        bail!("--dt must be in (0, 0.01] s, got {}", a.dt);
    }
    if !(a.duration > 0.0 && a.duration <= 600.0) {
        bail!("--duration must be in (0, 600] s, got {}", a.duration);
    }
    if a.friction.is_nan() || a.friction <= 0.0 {
        bail!("--friction must be positive, got {}", a.friction);
    }
    let params = plant_params(&a)?;
    let model = Model::new(&params);
    let (scenario, label) = match &a.gait {
        Some(path) => {
            let gait = crate::gait_file::load_gait(path)?;
            let initial = crate::scenario::rest(&gait);
            (
                Scenario { gait, initial },
                format!("gait-file:{}", path.display()),
            )
        }
        None => (
            Scenario::build(a.scenario, &model)?,
            a.scenario.label().to_string(),
        ),
    };
    let config = plant_config(&a);
    let result = match a.controller() {
        ControllerKind::Ideal => {
            let plant = Plant::from_state(model, config, scenario.initial);
            let ctl = IdealController {
                model,
                gait: scenario.gait,
            };
            let opts = RunOptions {
                duration: a.duration - scenario.initial.t,
                ..Default::default()
            };
            let result = run_ideal(plant, &ctl, &label, opts);
            for w in report::write(&a.out, &result, &model, !a.no_plots)? {
                eprintln!("warning: {w}");
            }
            result
        }
        ControllerKind::IdealSampled => {
            let plant = Plant::from_state(model, config, scenario.initial);
            let ideal = IdealController {
                model,
                gait: scenario.gait,
            };
            let steps = ((a.period / a.dt).round() as usize).max(1);
            let mut ctl =
                crate::ideal::SampledIdeal::new(ideal, steps, a.torque_limit, a.actuator_lag);
            ctl.rigid_heel = a.rigid_heel;
            let opts = RunOptions {
                duration: a.duration - scenario.initial.t,
                ..Default::default()
            };
            let result = jump::run(plant, &mut ctl, &label, opts);
            for w in report::write(&a.out, &result, &model, !a.no_plots)? {
                eprintln!("warning: {w}");
            }
            result
        }
        ControllerKind::Firmware => {
            let fw = firmware_config(&a)?;
            let servo_model = sil_servo_model(&a)?;
            let start = match scenario.initial.contact {
                crate::plant::Contact::Flight => scenario.initial,
                _ => FirmwareController::preamble_start(&scenario.initial),
            };
            let plant = Plant::from_state(model, config, start);
            let firmware = sil::firmware_for(fw, &params, &scenario.gait);
            let mut ctl = FirmwareController::new(firmware, servo_model, a.dt, &start);
            let opts = RunOptions {
                duration: a.duration - start.t,
                ..Default::default()
            };
            let result = jump::run(plant, &mut ctl, &label, opts);
            for w in report::write(&a.out, &result, &model, !a.no_plots)? {
                eprintln!("warning: {w}");
            }
            sil::write_telemetry(&a.out, &ctl.log.telemetry)?;
            result
        }
        ControllerKind::IdealBus | ControllerKind::HoldBus | ControllerKind::FirmwareBus => {
            let from_rest = scenario.initial.contact != crate::plant::Contact::Flight;
            let firmware_bus = a.controller() == ControllerKind::FirmwareBus;
            if firmware_bus && !from_rest {
                bail!("--controller firmware-bus runs from rest; a scenario that starts in the air needs --controller firmware (the in-memory loop seeds the firmware in flight)");
            }
            // The firmware from rest: the same stand-up preamble as the in-memory loop, so the
            // jump is commanded at t = 0 in both.
            let start = if firmware_bus {
                FirmwareController::preamble_start(&scenario.initial)
            } else {
                scenario.initial
            };
            let plant = Plant::from_state(model, config, start);
            let ctl = IdealController {
                model,
                gait: scenario.gait,
            };
            let duration = a.duration - start.t;
            let mut hil = a.bus.hil_config(duration)?;
            // One servo model for the in-memory and the byte-level jump: saturation at the
            // stall torque, the torque–speed line only with --back-emf (docs/firmware.md §8).
            hil.actuator.ideal |= !a.back_emf;
            hil.capture = a.capture.is_some();
            let mut ideal;
            let mut hold;
            let mut firmware = None;
            let stand_in: &mut dyn crate::hil::Controller =
                match a.controller() {
                    ControllerKind::FirmwareBus => {
                        let fw = firmware_config(&a)?;
                        let f = firmware.insert(crate::hil::FirmwareOverBus::new(
                            sil::firmware_for(fw, &params, &scenario.gait),
                        ));
                        f.jump_at = Some(scenario.initial.t);
                        f
                    }
                    ControllerKind::HoldBus => {
                        hold = crate::hil::HoldOverBus::new(
                            model,
                            scenario.gait.initial_posture,
                            hil.actuator.rating,
                        );
                        &mut hold
                    }
                    _ => {
                        ideal = crate::hil::IdealOverBus::new(ctl, hil.actuator.rating);
                        &mut ideal
                    }
                };
            let wall = std::time::Instant::now();
            let mut r = crate::hil::run(&hil, &scenario, plant, stand_in)?;
            let secs = wall.elapsed().as_secs_f64();
            r.jump.summary.scenario = label.clone();
            if let Some(b) = r.jump.summary.bus.as_mut() {
                b.wall_time_s = secs;
            }
            let simulated = r.jump.summary.duration_s - scenario.initial.t;
            crate::serve::print_bus_summary(&r.bus, secs, simulated);
            if let (Some(path), Some(cap)) = (&a.capture, &r.capture) {
                let what = "brail jump, virtual RS-485 at 1 Mbit/s";
                crate::say!("{}", crate::capture::save(path, cap, what)?);
            }
            for w in report::write(&a.out, &r.jump, &model, !a.no_plots)? {
                eprintln!("warning: {w}");
            }
            if let Some(f) = &firmware {
                sil::write_telemetry(&a.out, &f.log.telemetry)?;
            }
            r.jump
        }
    };
    report::print_summary(&result.summary);
    crate::say!("wrote {}", a.out.display());
    Ok(())
}

/// The plant's parameters for `a`: Table I, the damper form, the rotor inertia.
fn plant_params(a: &JumpArgs) -> Result<Params<f64>> {
    let mut params = a.foot_cm_from.params();
    params.contact.form = match a.damping {
        Damping::Momentum => DampingForm::Momentum,
        Damping::AnkleVelocity => DampingForm::AnkleVelocity,
    };
    let rotor_inertia = a.rotor_inertia.unwrap_or(match a.controller() {
        ControllerKind::Firmware | ControllerKind::FirmwareBus => GEARED_ROTOR_INERTIA,
        _ => 0.0,
    });
    if !(0.0..=1.0).contains(&rotor_inertia) {
        bail!("--rotor-inertia must be in [0, 1] kg·m², got {rotor_inertia}");
    }
    params.rotor_inertia = [rotor_inertia; 3];
    Ok(params)
}

fn plant_config(a: &JumpArgs) -> PlantConfig {
    PlantConfig {
        dt: a.dt,
        friction: a.friction,
        ..Default::default()
    }
}

/// The SIL's servos for `a`: supply, torque lag, optional back-EMF.
fn sil_servo_model(a: &JumpArgs) -> Result<ServoModel> {
    Ok(ServoModel {
        supply_voltage: a.bus.supply_voltage,
        time_constant: a.actuator_lag,
        no_load_speed_per_volt: a
            .back_emf
            .then_some(63.7 * std::f64::consts::TAU / 60.0 / 18.0),
        ..Default::default()
    }
    .with_tick_phases(a.bus.tick_phases_s()?))
}

fn replay_cmd(a: ReplayArgs) -> Result<()> {
    use crate::capture::{binary, import, text};
    let data = std::fs::read(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    let as_text = || String::from_utf8_lossy(&data).into_owned();
    let format = a.format.unwrap_or_else(|| {
        if data.starts_with(b"BRAILCAP") {
            CaptureFormat::Binary
        } else {
            match import::detect(&as_text()) {
                Some(import::Format::Saleae1) => CaptureFormat::Saleae1,
                Some(import::Format::Saleae2) => CaptureFormat::Saleae2,
                _ => CaptureFormat::Text,
            }
        }
    });
    let capture = match format {
        CaptureFormat::Text => text::read(&as_text()),
        CaptureFormat::Binary => binary::read(&data),
        CaptureFormat::Saleae1 => import::import(&as_text(), import::Format::Saleae1),
        CaptureFormat::Saleae2 => import::import(&as_text(), import::Format::Saleae2),
        CaptureFormat::Sigrok => {
            let Some(sample_rate) = a.sample_rate else {
                bail!("--format sigrok needs --sample-rate HZ");
            };
            import::import(&as_text(), import::Format::Sigrok { sample_rate })
        }
    }
    .map_err(|e| anyhow::anyhow!("{}: {e}", a.file.display()))?;
    for w in &capture.warnings {
        eprintln!("warning: {w}");
    }
    // The firmware and the plant as `brail jump --controller firmware-bus` runs them by
    // default.
    let jump = JumpArgs::parse_default();
    let params = plant_params(&jump)?;
    let model = Model::new(&params);
    let scenario = Scenario::build(ScenarioName::Default, &model)?;
    let fw = sil::firmware_for(default_firmware_config()?, &params, &scenario.gait);
    let r = crate::replay::replay(&capture, crate::hil::FirmwareOverBus::new(fw));
    if r.summary.packets == 0 {
        bail!("{}: no packet could be decoded", a.file.display());
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    std::fs::write(a.out.join("replay.csv"), crate::replay::csv(&r))?;
    let into_sim = if a.into_sim {
        let setup = crate::replay::into_sim::SimSetup {
            model,
            plant: plant_config(&jump),
            servos: sil_servo_model(&jump)?,
            landing_posture: scenario.gait.touchdown.reference(0.0).theta,
            start: match a.start {
                StartArg::Feedback => crate::replay::into_sim::Start::Feedback,
                StartArg::Posture => {
                    crate::replay::into_sim::Start::Posture(scenario.gait.initial_posture)
                }
            },
        };
        let phases: Vec<_> = r.rows.iter().map(|row| row.gait_phase).collect();
        let sim = crate::replay::into_sim::run(&r.periods, &phases, &setup)
            .map_err(|e| anyhow::anyhow!("{}: {e}", a.file.display()))?;
        std::fs::write(
            a.out.join("into_sim.csv"),
            crate::replay::into_sim::csv(&sim.rows),
        )?;
        Some(sim)
    } else {
        None
    };
    let mut json = serde_json::json!({ "summary": &r.summary, "divergences": r.divergences.iter().take(200).collect::<Vec<_>>() });
    if let Some(sim) = &into_sim {
        json["into_sim"] = serde_json::to_value(&sim.summary)?;
    }
    if !a.no_plots {
        let png = a.out.join("replay.png");
        let angles = into_sim.as_ref().map(|s| s.rows.as_slice());
        if let Err(e) = crate::plots::replay::replay_figure(&png, &r.rows, angles) {
            let _ = std::fs::remove_file(&png);
            eprintln!("warning: replay.png not drawn: {e:#}");
        }
    }
    std::fs::write(
        a.out.join("summary.json"),
        serde_json::to_string_pretty(&json)? + "\n",
    )?;
    let s = &r.summary;
    crate::say!(
        "{} packets, {} periods; checksum errors {}, timeouts {}, unexpected replies {}",
        s.packets,
        s.periods,
        s.checksum_errors,
        s.timeouts,
        s.unexpected_replies
    );
    crate::say!(
        "recomputed commands: {} divergences, max {:.4} N·m; phases {:?}",
        s.divergences,
        s.max_torque_divergence_nm,
        s.phases
    );
    if let Some(t) = &s.telemetry {
        crate::say!(
            "telemetry: {} records, {} periods compared; phase mismatches {}, max |Δθ1 estimate| \
             {:.4} rad, max |Δ momentum| {:.4}, max |Δ commanded torque| {:.3} N·m",
            t.telemetry_records,
            t.periods_compared,
            t.phase_mismatches,
            t.max_theta1_estimate_divergence_rad,
            t.max_momentum_estimate_divergence,
            t.max_commanded_torque_divergence_nm
        );
    }
    if let Some(sim) = &into_sim {
        let s = &sim.summary;
        crate::say!(
            "into the plant: {} periods, joint angles max |Δ| {:.4} rad, rms {:.4} rad, \
             first over {} rad at period {:?}; {}",
            s.periods_compared,
            s.max_joint_angle_divergence_rad,
            s.rms_joint_angle_divergence_rad,
            crate::replay::into_sim::DIVERGENCE_REPORT_RAD,
            s.first_period_over_0_05_rad,
            s.outcome
        );
    }
    crate::say!("wrote {}", a.out.display());
    Ok(())
}

/// The firmware configuration `brail jump` uses with its defaults (sweeps, replay).
pub(crate) fn default_firmware_config() -> Result<FirmwareConfig> {
    firmware_config(&JumpArgs::parse_default())
}

fn firmware_config(a: &JumpArgs) -> Result<FirmwareConfig> {
    if !(a.actuator_lag >= 0.0 && a.actuator_lag <= 0.05) {
        bail!(
            "--actuator-lag must be in [0, 0.05] s, got {}",
            a.actuator_lag
        );
    }
    if !(a.bus.supply_voltage > 0.0 && a.bus.supply_voltage <= 30.0) {
        bail!(
            "--supply-voltage must be in (0, 30] V, got {}",
            a.bus.supply_voltage
        );
    }
    if !(a.nominal_voltage > 0.0 && a.nominal_voltage <= 30.0) {
        bail!(
            "--nominal-voltage must be in (0, 30] V, got {}",
            a.nominal_voltage
        );
    }
    if !(a.torque_limit > 0.0 && a.torque_limit <= 1000.0) {
        bail!(
            "--torque-limit must be in (0, 1000] N·m, got {}",
            a.torque_limit
        );
    }
    if !(a.period >= a.dt && a.period <= 0.05) {
        bail!("--period must be in [--dt, 0.05] s, got {}", a.period);
    }
    let mut c = FirmwareConfig {
        period: a.period as f32,
        ..Default::default()
    };
    if a.no_contact_limit {
        c.contact_limits = None;
    }
    if !(a.overrun_factor > 1.0 && a.overrun_factor <= 100.0) {
        bail!(
            "--overrun-factor must be in (1, 100], got {}",
            a.overrun_factor
        );
    }
    c.supervisor.overrun_factor = a.overrun_factor as f32;
    c.actuator_time_constant = a.actuator_lag as f32;
    c.actuation.nominal_voltage = a.nominal_voltage as f32;
    c.actuation.joint_torque_limit = a.torque_limit as f32;
    c.supervisor.switching = match a.switching {
        Switching::Schedule => PhaseSwitching::Schedule,
        Switching::Events => PhaseSwitching::Events,
    };
    c.gain_mapping = match a.gains {
        GainsArg::PoleMatched => GainMapping::PoleMatched,
        GainsArg::Continuous => GainMapping::Continuous,
    };
    c.sensing.rate_source = match a.rates {
        RatesArg::Fused => RateSource::Fused,
        RatesArg::Position => RateSource::PositionDifference,
        RatesArg::Register => RateSource::Register,
    };
    Ok(c)
}

fn parse_list<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    let arr: [f64; N] = v
        .try_into()
        .map_err(|v: Vec<f64>| format!("expected {N} comma-separated numbers, got {}", v.len()))?;
    if arr.iter().any(|x| !x.is_finite()) {
        return Err("values must be finite".into());
    }
    Ok(arr)
}

pub(crate) fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    parse_list::<3>(s)
}

pub(crate) fn parse_vec2_pub(s: &str) -> Result<[f64; 2], String> {
    parse_list::<2>(s)
}

pub(crate) fn parse_vec4(s: &str) -> Result<[f64; 4], String> {
    parse_list::<4>(s)
}

fn parse_vec2(s: &str) -> Result<[f64; 2], String> {
    parse_list::<2>(s)
}
