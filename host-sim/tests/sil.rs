//! Firmware against the plant: the observer against the plant's truth, law (20) against the
//! ideal controller at matching states, the landing prediction against what the plant does,
//! and the 100 Hz closed loop (docs/firmware.md §SIL).

#![allow(clippy::needless_range_loop)] // joint loops mirror the equations

use brail_firmware::control::{shape_acceleration, PhaseDynamics, Support};
use brail_firmware::gait::Gait;
use brail_firmware::joints::{servo_ids, JOINT_COUNT};
use brail_firmware::model::{Configuration, Model, Params};
use brail_firmware::observer::{ContactMode, FlightSeed, Observer, ObserverConfig, StepInput};
use brail_firmware::supervisor::predict_landing;
use brail_firmware::{Firmware, FirmwareConfig};
use brail_host_sim::ideal::IdealController;
use brail_host_sim::jump::{run, RunOptions};
use brail_host_sim::plant::{Contact, Plant, PlantConfig, PlantState};
use brail_host_sim::scenario::{Scenario, ScenarioName};
use brail_host_sim::sil::{self, servos::ServoModel, FirmwareController};

fn model() -> Model<f64> {
    Model::new(&Params::table_i())
}

fn shape(s: &PlantState) -> ([f32; 3], [f32; 3]) {
    (
        [s.theta[1] as f32, s.theta[2] as f32, s.theta[3] as f32],
        [
            s.theta_dot[1] as f32,
            s.theta_dot[2] as f32,
            s.theta_dot[3] as f32,
        ],
    )
}

/// The observer fed the plant's exact shape at 100 Hz while the ideal controller flies the
/// paper's flight from Table III's takeoff row: θ1 against the plant's θ1.
#[test]
fn observer_tracks_the_plant_through_the_paper_flight_with_exact_shape() {
    let m = model();
    let sc = Scenario::build(ScenarioName::PaperTakeoffState, &m).unwrap();
    let mut plant = Plant::from_state(m, PlantConfig::default(), sc.initial);
    let ctl = IdealController {
        model: m,
        gait: sc.gait,
    };
    let mf = Model::<f32>::new(&Params::table_i());
    let s0 = *plant.state();
    let cfg = Configuration::new(&s0.theta.map(|v| v as f32));
    let row = mf.flight_mass_matrix(&cfg)[0];
    let w = s0.theta_dot.map(|v| v as f32);
    let mut o = Observer::at_rest(ObserverConfig::default(), &mf, &shape(&s0).0);
    o.seed_flight(&FlightSeed {
        theta1: s0.theta[0] as f32,
        angular_momentum: (0..4).map(|k| row[k] * w[k]).sum(),
        cm: mf.center_of_mass(&cfg),
        cm_velocity: [s0.cm_velocity[0] as f32, s0.cm_velocity[1] as f32],
    });
    let mut prev = s0;
    let mut errors = Vec::new();
    let mut touchdown_seen = None;
    for step in 1..=1500 {
        plant.step(ctl.torques(&plant).0);
        if step % 100 != 0 {
            continue;
        }
        let s = *plant.state();
        let (t0, w0) = shape(&prev);
        let (t1, w1) = shape(&s);
        let ev = o.step(
            &mf,
            &StepInput {
                h: 0.01,
                theta0: &t0,
                omega0: &w0,
                theta1: &t1,
                omega1: &w1,
                accel: &[0.0; 3],
                contact_hint: false,
                heel_load: 0.0,
            },
        );
        if touchdown_seen.is_none() && o.mode != ContactMode::Flight {
            touchdown_seen = Some((s.t, ev));
        }
        if s.contact == Contact::Flight && o.mode == ContactMode::Flight {
            errors.push((o.theta1 as f64 - s.theta[0]).abs());
        }
        prev = s;
    }
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let max = errors.iter().cloned().fold(0.0, f64::max);
    assert!(errors.len() >= 12, "{} flight samples", errors.len());
    assert!(
        rms < 0.002 && max < 0.005,
        "flight θ1 error rms {rms} max {max}"
    );
    // The observer's touchdown within a period of the plant's (0.2829 s).
    let (t, _) = touchdown_seen.expect("observer saw no touchdown");
    assert!((t - 0.2829).abs() <= 0.0101, "observer touchdown at {t}");
}

/// Law (20) of the firmware (f32, the phase's dynamics) against the ideal controller (f64)
/// at the same exact states of an ideal run: the same torques in flight and, with τ1 set to
/// the held-heel torque, in stance.
#[test]
fn the_law_matches_the_ideal_controller_at_matching_states() {
    let m = model();
    let sc = Scenario::build(ScenarioName::PaperTakeoffState, &m).unwrap();
    let mut plant = Plant::from_state(m, PlantConfig::default(), sc.initial);
    let ctl = IdealController {
        model: m,
        gait: sc.gait,
    };
    let mf = Model::<f32>::new(&Params::table_i());
    let gait32: Gait<f32> = sc.gait.convert();
    let mut checked = 0;
    for step in 0..3000 {
        let (u, phase) = ctl.torques(&plant);
        if step % 50 == 0 && plant.state().contact == Contact::Flight {
            let s = *plant.state();
            let th = s.theta.map(|v| v as f32);
            let w = s.theta_dot.map(|v| v as f32);
            let g = gait32.phase(phase);
            let r = g.reference((s.t - ctl.phase_start(phase)) as f32);
            let cfg = Configuration::new(&th);
            let support = match phase {
                brail_firmware::gait::GaitPhase::Flight => Support::Flight,
                _ => Support::Stance,
            };
            let d = PhaseDynamics::new(&mf, support, &cfg, &w);
            let out = d.law(
                plant.contact_torque() as f32,
                &shape_acceleration(&th, &w, &r, &g.gains),
            );
            for j in 0..JOINT_COUNT {
                let tol = 1e-3 * u[j].abs().max(1.0);
                assert!(
                    (out.torques[j] as f64 - u[j]).abs() < tol,
                    "t {}: joint {j}: {} vs {}",
                    s.t,
                    out.torques[j],
                    u[j]
                );
            }
            checked += 1;
        }
        plant.step(u);
    }
    assert!(checked > 10);
}

/// A stance state at the touchdown posture with θ1(0) and σ0 (θ̇_b = 0).
fn landing_state(theta1: f64, sigma: f64) -> PlantState {
    let m = model();
    let p = [2.3638, -1.5217, 1.5286];
    let theta = [theta1, p[0], p[1], p[2]];
    let ms = m.stance_mass_matrix(&Configuration::new(&theta));
    PlantState {
        t: 0.3,
        theta,
        theta_dot: [sigma / ms[0][0], 0.0, 0.0, 0.0],
        contact: Contact::Stance { toe_x: 0.0 },
        cm: [0.0; 2],
        cm_velocity: [0.0; 2],
    }
}

/// Runs the touchdown law (ideal, exact) from a landing state for 1.5 s; true if the robot
/// stands on the touchdown posture at the end.
fn lands(theta1: f64, sigma: f64) -> bool {
    let m = model();
    let gait = Gait::<f64>::table_ii();
    let mut plant = Plant::from_state(m, PlantConfig::default(), landing_state(theta1, sigma));
    let ctl = IdealController { model: m, gait };
    // Touchdown phase from the start: a flight already happened.
    for _ in 0..15000 {
        if plant.stopped() {
            return false;
        }
        let s = *plant.state();
        let cfg = Configuration::new(&s.theta);
        let r = gait.touchdown.reference(0.0);
        let u = brail_firmware::control::output_zeroing(
            &m,
            Support::Stance,
            &cfg,
            &s.theta_dot,
            plant.contact_torque(),
            &r,
            &gait.touchdown.gains,
        );
        let _ = &ctl;
        plant.step(u.torques);
    }
    let s = plant.state();
    !plant.stopped() && s.theta[0].abs() < 0.01 && matches!(s.contact, Contact::Stance { .. })
}

#[test]
fn a_landing_that_violates_szd2_is_predicted_unstable_and_falls_one_inside_holds() {
    let m32 = Model::<f32>::new(&Params::table_i());
    let k = m32.landing_constants([2.3638, -1.5217, 1.5286]);
    // Heel up 0.05 rad, rising fast: |σ0| = 0.2 > the SZD2 bound (≈ 0.12): over the toe.
    let bad = predict_landing(&k, 0.05, 0.2);
    assert!(bad.szd1 && !bad.szd2 && !bad.stable, "{bad:?}");
    assert!(!lands(0.05, 0.2), "the plant should fall");
    // Heel up 0.05 rad, coming down gently: inside SZD1 and SZD2, and it lands.
    let good = predict_landing(&k, 0.05, -0.05);
    assert!(good.stable, "{good:?}");
    assert!(lands(0.05, -0.05), "the plant should land");
}

/// The firmware's first period in a seeded flight: its law at (quantised) registers of the
/// plant state against the ideal controller at the exact state.
#[test]
fn seeded_firmware_commands_the_ideal_torques_within_the_sensing_error() {
    let m = model();
    let sc = Scenario::build(ScenarioName::PaperTakeoffState, &m).unwrap();
    let plant = Plant::from_state(m, PlantConfig::default(), sc.initial);
    let ctl = IdealController {
        model: m,
        gait: sc.gait,
    };
    let (ideal, _) = ctl.torques(&plant);
    let cfg = FirmwareConfig {
        gain_mapping: brail_firmware::control::GainMapping::Continuous,
        ..Default::default()
    };
    let fw = sil::firmware_for(cfg, &Params::table_i(), &sc.gait);
    let mut c = FirmwareController::new(fw, ServoModel::default(), 1e-4, &sc.initial);
    use brail_host_sim::jump::Controller;
    c.control(&plant);
    let rec = brail_firmware::telemetry::decode(c.log.telemetry.last().unwrap()).unwrap();
    // Sensing: ±½ tick on θ_b (×K_p = 400), the knee and hip registers saturated at 11.9
    // (seeded rates used at the first sample), 1e-2 N·m telemetry steps; feed-forward as the
    // mean over the period. The torques the ideal asks here are 112/83/42 N·m.
    for j in 0..3 {
        let rel = (rec.torque_requested[j] as f64 - ideal[j]).abs() / ideal[j].abs().max(1.0);
        assert!(
            rel < 0.15,
            "joint {j}: {} vs {}",
            rec.torque_requested[j],
            ideal[j]
        );
    }
    assert_eq!(
        servo_ids(&c.firmware.config.calibration),
        [1, 2, 3, 4, 5, 6]
    );
}

fn sil_run(
    name: ScenarioName,
    rotor: f64,
    duration: f64,
) -> (brail_host_sim::jump::Summary, FirmwareController) {
    let mut params = Params::<f64>::table_i();
    params.rotor_inertia = [rotor; 3];
    let m = Model::new(&params);
    let sc = Scenario::build(name, &m).unwrap();
    let start = match sc.initial.contact {
        Contact::Flight => sc.initial,
        _ => FirmwareController::preamble_start(&sc.initial),
    };
    let plant = Plant::from_state(m, PlantConfig::default(), start);
    let fw: Firmware = sil::firmware_for(FirmwareConfig::default(), &params, &sc.gait);
    let mut c = FirmwareController::new(fw, ServoModel::default(), 1e-4, &start);
    let r = run(
        plant,
        &mut c,
        "sil-test",
        RunOptions {
            duration,
            trace_every: 100,
        },
    );
    (r.summary, c)
}

/// The 100 Hz loop in the paper-takeoff-state flight: the firmware's θ1 follows the plant
/// while airborne (the landing of this scenario is the known failure, docs/firmware.md §SIL).
#[test]
fn sil_paper_flight_observer_error_is_small_while_airborne() {
    let (s, c) = sil_run(ScenarioName::PaperTakeoffState, 0.0, 0.3);
    assert_eq!(s.controller, "firmware");
    assert!((s.controller_rate_hz - 100.0).abs() < 1e-3);
    let airborne: Vec<f64> = c
        .log
        .samples
        .iter()
        .filter(|x| x.airborne && x.t < 0.29)
        .map(|x| (x.estimate - x.truth).abs())
        .collect();
    assert!(airborne.len() >= 13);
    let rms = (airborne.iter().map(|e| e * e).sum::<f64>() / airborne.len() as f64).sqrt();
    assert!(rms < 0.005, "airborne θ1 rms {rms}");
    // Higher than the ideal's 0.0234 m: the flight gait with the torque limit and the
    // pole-matched gains (docs/firmware.md §SIL).
    assert!(
        s.max_height_m > 0.02 && s.max_height_m < 0.04,
        "{}",
        s.max_height_m
    );
}

/// With the servos' reflected rotor inertia in the model (docs/firmware.md §SIL), the default
/// gait at 100 Hz jumps 0.025 m ± 20 %, lands and stands.
#[test]
fn sil_default_gait_lands_with_geared_servos() {
    let (s, c) = sil_run(ScenarioName::Default, 0.004, 5.2867 + sil::PREAMBLE_S);
    assert!(s.landed_stable, "{}: {:?}", s.outcome, c.firmware.faults());
    assert!(
        (s.max_height_m - 0.025).abs() < 0.2 * 0.025,
        "{}",
        s.max_height_m
    );
    assert!(c.firmware.faults().is_empty());
    let rms = s.observer_theta1_rms_rad.unwrap();
    assert!(rms < 0.01, "{rms}");
}
