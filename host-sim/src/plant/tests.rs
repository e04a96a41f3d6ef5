//! Plant tests: conservation laws and step-size independence of events.

use super::*;
use brail_firmware::model::{DampingForm, Params};

fn model_with(k5: f64) -> Model<f64> {
    let mut p = Params::<f64>::table_i();
    p.contact.k5 = k5;
    p.contact.form = DampingForm::Momentum;
    Model::new(&p)
}

fn flight_state(theta: Vec4<f64>, theta_dot: Vec4<f64>) -> PlantState {
    PlantState {
        t: 0.0,
        theta,
        theta_dot,
        contact: Contact::Flight,
        cm: [0.0, 0.5],
        cm_velocity: [0.3, 1.0],
    }
}

#[test]
fn torque_free_flight_conserves_energy_and_momentum_about_cm() {
    let model = model_with(800.0);
    let s0 = flight_state([0.3, 1.9, -0.6, 0.3], [1.0, -8.0, 12.0, -9.0]);
    let mut plant = Plant::from_state(model, PlantConfig::default(), s0);
    let (e0, l0) = (
        s0.energy(&model).total(),
        s0.angular_momentum_about_cm(&model),
    );
    for _ in 0..2000 {
        plant.step([0.0; 3]);
    }
    let s = plant.state();
    assert_eq!(s.contact, Contact::Flight);
    let e = s.energy(&model).total();
    assert!(
        (e - e0).abs() < 1e-9 * e0.abs().max(1.0),
        "energy {e0} → {e}"
    );
    assert!((s.angular_momentum_about_cm(&model) - l0).abs() < 1e-10);
    // The CM is ballistic.
    let t = s.t;
    assert!((s.cm[1] - (0.5 + t - 0.5 * 9.81 * t * t)).abs() < 1e-9);
}

#[test]
fn undamped_stance_conserves_energy() {
    // Heel on a spring without damper, torque-free joints: the stance equations and the
    // spring energy must balance across the θ1 = 0 switching.
    let model = model_with(0.0);
    let theta = [0.02, 2.3638, -1.5217, 1.5286];
    let mut plant = Plant::from_state(
        model,
        PlantConfig::default(),
        PlantState {
            t: 0.0,
            theta,
            theta_dot: [0.0; 4],
            contact: Contact::Stance { toe_x: 0.0 },
            cm: [0.0; 2],
            cm_velocity: [0.0; 2],
        },
    );
    let e0 = plant.state().energy(&model).total();
    let mut spring_seen = false;
    for _ in 0..1500 {
        plant.step([0.0; 3]);
        spring_seen |= plant.state().energy(&model).spring > 0.0;
    }
    assert!(spring_seen, "the heel never reached the ground");
    let e = plant.state().energy(&model).total();
    // The kink of the spring at θ1 = 0 limits RK4 to a small error per crossing.
    assert!((e - e0).abs() < 1e-5 * e0.abs(), "energy {e0} → {e}");
}

fn touchdown_time(dt: f64) -> f64 {
    let model = model_with(800.0);
    let mut s0 = flight_state([0.1, 2.0, -0.9, 0.5], [-1.0, -2.0, 5.0, -2.0]);
    let r = model.center_of_mass(&Configuration::new(&s0.theta));
    s0.cm = [r[0], r[1] + 0.02];
    s0.cm_velocity = [0.0, 0.2];
    let mut plant = Plant::from_state(
        model,
        PlantConfig {
            dt,
            ..Default::default()
        },
        s0,
    );
    for _ in 0..(1.0 / dt) as usize {
        plant.step([0.0; 3]);
        if let Some(PlantEvent::Touchdown { t, .. }) = plant
            .events()
            .iter()
            .find(|e| matches!(e, PlantEvent::Touchdown { .. }))
        {
            return *t;
        }
    }
    panic!("no touchdown");
}

#[test]
fn touchdown_time_is_independent_of_step_size() {
    let (a, b, c) = (
        touchdown_time(1e-4),
        touchdown_time(3.7e-4),
        touchdown_time(1e-3),
    );
    assert!((a - b).abs() < 1e-7 && (a - c).abs() < 1e-7, "{a} {b} {c}");
}

#[test]
fn impact_conserves_angular_momentum_about_the_contact_point() {
    let model = model_with(800.0);
    let mut s0 = flight_state([0.1, 2.0, -0.9, 0.5], [-1.0, -2.0, 5.0, -2.0]);
    let r = model.center_of_mass(&Configuration::new(&s0.theta));
    s0.cm = [r[0], r[1] + 1e-3];
    s0.cm_velocity = [0.1, -0.5];
    let mut plant = Plant::from_state(model, PlantConfig::default(), s0);
    for _ in 0..100 {
        plant.step([0.0; 3]);
    }
    let Some(PlantEvent::Touchdown {
        pre,
        sigma_post,
        cm_velocity_pre,
        ..
    }) = plant.events().first().cloned()
    else {
        panic!("no touchdown: {:?}", plant.events())
    };
    // Angular momentum about the toe point just before impact, from its definition.
    let cfg = Configuration::new(&pre.theta);
    let mf = model.flight_mass_matrix(&cfg);
    let spin: f64 = (0..4).map(|c| mf[0][c] * pre.theta_dot[c]).sum();
    let rc = model.center_of_mass(&cfg);
    let l_toe = spin + model.mass * (rc[0] * cm_velocity_pre[1] - rc[1] * cm_velocity_pre[0]);
    assert!((sigma_post - l_toe).abs() < 1e-12);
    // And the stance state right after carries exactly that σ.
    let post = plant.events().first().map(|e| match e {
        PlantEvent::Touchdown { post, .. } => *post,
        _ => unreachable!(),
    });
    let post = post.unwrap();
    assert!((model.angular_momentum(&cfg, &post.theta_dot) - l_toe).abs() < 1e-10);
}

#[test]
fn standing_robot_rests_on_the_heel_spring() {
    let model = model_with(800.0);
    let mut plant = Plant::standing(
        model,
        PlantConfig::default(),
        [0.0, 2.3638, -1.5217, 1.5286],
    );
    // Gravity compensation plus a stiff joint PD holds the shape.
    let hold = |s: &PlantState| -> [f64; 3] {
        let g = model.stance_gravity(&Configuration::new(&s.theta));
        let p = [2.3638, -1.5217, 1.5286];
        core::array::from_fn(|j| {
            g[j + 1] - 50.0 * (s.theta[j + 1] - p[j]) - 2.0 * s.theta_dot[j + 1]
        })
    };
    let mut last = plant.step(hold(plant.state()));
    for _ in 0..10000 {
        last = plant.step(hold(plant.state()));
    }
    let s = plant.state();
    assert!(matches!(s.contact, Contact::Stance { .. }));
    // Equilibrium of the SZD (31): θ1 = −K2 sin K3 / K4 (paper: −2.1e-5 with its K2, K3).
    let lc = model.landing_constants([2.3638, -1.5217, 1.5286]);
    let eq = -lc.k2 * lc.k3.sin() / model.params.contact.k4;
    assert!((s.theta[0] - eq).abs() < 1e-7, "θ1 {} vs {eq}", s.theta[0]);
    // Toe + ankle carry the weight.
    let total = last.grf.toe[1] + last.grf.ankle[1];
    assert!((total - model.mass * 9.81).abs() < 1e-6, "{total}");
}

/// A heel strike from the air with the toe up: the padded heel takes the impact and stays
/// down (a damped, not an elastic contact), whichever damper form the stance uses. With the
/// momentum form's term −K5 σ_P/(d1 cos θ1) at the strike the heel was thrown off the ground
/// again within a few ms (docs/model.md, heel contact).
#[test]
fn a_heel_strike_from_the_air_does_not_bounce() {
    for form in [DampingForm::AnkleVelocity, DampingForm::Momentum] {
        let mut p = Params::<f64>::table_i();
        p.contact.form = form;
        let model = Model::new(&p);
        let theta = [-0.15, 2.4913, -1.6148, 1.2515];
        let d1 = p.links[0].length;
        let r = model.center_of_mass(&Configuration::new(&theta));
        // Ankle 1 mm above the ground, the CM falling at 0.5 m/s.
        let toe_height = 0.001 - d1 * theta[0].sin();
        let s0 = PlantState {
            t: 0.0,
            theta,
            theta_dot: [0.0; 4],
            contact: Contact::Flight,
            cm: [0.0, r[1] + toe_height],
            cm_velocity: [0.0, -0.5],
        };
        let mut plant = Plant::from_state(model, PlantConfig::default(), s0);
        let (mut struck, mut left) = (None, None);
        for _ in 0..300 {
            let f = plant.step([0.0; 3]).grf.ankle[1];
            let s = *plant.state();
            if s.contact != Contact::Flight {
                break; // the toe came down
            }
            if f > 0.0 && struck.is_none() {
                struck = Some(s.t);
            }
            if f == 0.0 && struck.is_some() && left.is_none() {
                left = Some(s.t);
            }
        }
        let struck = struck.expect("the heel reaches the ground");
        assert!(
            left.is_none(),
            "{form:?}: the heel struck at {struck:.4} s and left the ground at {left:?}"
        );
    }
}

/// A heel-first landing whose toe then comes down: the toe strike with the heel already on
/// the ground is the flat-foot impact (θ̇1⁺ = 0, the heel not driven into the ground), and
/// the heel's damper keeps the point form it had since its strike, so the heel force does
/// not jump at the toe strike and the toe stays down. With the toe impulse alone θ̇1⁺ was
/// < 0 and, with (32), τ1 jumped to K5·|σ⁺|: a heel force of ~200 N that threw the body up
/// and let the barely loaded toe slip for 13 ms in the default jump (docs/model.md).
#[test]
fn a_toe_strike_on_a_heel_already_down_is_flat_and_does_not_kick() {
    for form in [DampingForm::AnkleVelocity, DampingForm::Momentum] {
        let mut p = Params::<f64>::table_i();
        p.contact.form = form;
        let model = Model::new(&p);
        // Heel first: the ankle 1 mm above the ground with the toe 4 mm higher, the CM
        // falling at 0.3 m/s; the CM is ahead of the heel, so the foot then turns toe-down.
        let theta = [-0.04, 2.3959, -1.4549, 1.0927];
        let theta_dot = [0.0; 4];
        let d1 = p.links[0].length;
        let cfg = Configuration::new(&theta);
        let r = model.center_of_mass(&cfg);
        let toe_height = 1e-3 - d1 * theta[0].sin();
        let s0 = PlantState {
            t: 0.0,
            theta,
            theta_dot,
            contact: Contact::Flight,
            cm: [0.0, r[1] + toe_height],
            cm_velocity: [0.0, -0.3],
        };
        let mut plant = Plant::from_state(model, PlantConfig::default(), s0);
        let mut heel_before = 0.0;
        let mut strike = None;
        for _ in 0..2000 {
            let report = plant.step([0.0; 3]);
            if plant.state().contact != Contact::Flight {
                strike = Some(plant.state().t);
                break;
            }
            heel_before = report.grf.ankle[1];
        }
        let strike = strike.expect("the toe comes down");
        assert!(
            heel_before > 0.0,
            "{form:?}: the heel is on the ground at the toe strike"
        );
        let post = plant
            .events()
            .iter()
            .find_map(|e| match e {
                PlantEvent::Touchdown { post, .. } => Some(*post),
                _ => None,
            })
            .unwrap();
        assert_eq!(post.theta_dot[0], 0.0, "{form:?}: the foot stops flat");
        let mut heel_max: f64 = 0.0;
        for _ in 0..100 {
            let report = plant.step([0.0; 3]);
            assert!(
                plant.state().contact != Contact::Flight,
                "{form:?}: the toe left the ground {:.4} s after its strike",
                plant.state().t - strike
            );
            heel_max = heel_max.max(report.grf.ankle[1]);
        }
        let weight = model.weight();
        assert!(
            heel_max < heel_before + weight,
            "{form:?}: heel force {heel_max:.1} N after the toe strike, {heel_before:.1} N before"
        );
    }
}
