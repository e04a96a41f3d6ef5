extern crate std;

use super::*;
use crate::control::{
    limit_for_contact, pole_matched_gains, sampled_poles, toe_reaction, ContactLimits,
};
use crate::gait::Gait;
use crate::model::{linalg, Params};

/// Forward dynamics with the law's torques must give θ̈_b = a_b and the law's θ̈1:
/// checks eq. (20) against a full 4×4 solve, in stance and in flight.
#[test]
fn law_produces_the_commanded_shape_acceleration() {
    let model = Model::<f64>::new(&Params::table_i());
    let gait = Gait::<f64>::table_ii();
    let theta = [0.2646, 1.8314, -0.5049, 0.2492];
    let theta_dot = [0.9529, -11.2516, 21.6933, -15.7940];
    let cfg = Configuration::new(&theta);
    for (support, tau1) in [(Support::Stance, 3.0), (Support::Flight, 0.0)] {
        let phase = if support == Support::Stance {
            &gait.takeoff
        } else {
            &gait.flight
        };
        let r = phase.reference(0.12);
        let out = output_zeroing(&model, support, &cfg, &theta_dot, tau1, &r, &phase.gains);
        let (mass, bias) = match support {
            Support::Stance => {
                let d = model.stance_dynamics(&cfg, &theta_dot);
                (d.mass, d.bias())
            }
            Support::Flight => {
                let d = model.flight_dynamics(&cfg, &theta_dot);
                (d.mass, d.coriolis)
            }
        };
        let tau = [tau1, out.torques[0], out.torques[1], out.torques[2]];
        let rhs: [f64; 4] = core::array::from_fn(|i| tau[i] - bias[i]);
        let acc = linalg::solve_spd4(&mass, &rhs).unwrap();
        let a_b = shape_acceleration(&theta, &theta_dot, &r, &phase.gains);
        assert!((acc[0] - out.theta1_ddot).abs() < 1e-9, "{support:?}");
        for j in 0..3 {
            assert!(
                (acc[j + 1] - a_b[j]).abs() < 1e-9,
                "{support:?} joint {j}: {} vs {}",
                acc[j + 1],
                a_b[j]
            );
        }
    }
}

#[test]
fn on_the_reference_at_rest_the_law_holds_gravity() {
    // Standing still on the touchdown posture with the heel down: the torques are the
    // gravity torques of the shape joints (G_s rows 2–4), whatever the gains.
    let model = Model::<f64>::new(&Params::table_i());
    let gait = Gait::<f64>::table_ii();
    let p = gait.initial_posture;
    let theta = [0.0, p[0], p[1], p[2]];
    let cfg = Configuration::new(&theta);
    let r = gait.touchdown.reference(1.0);
    let g = model.stance_gravity(&cfg);
    let out = output_zeroing(
        &model,
        Support::Stance,
        &cfg,
        &[0.0; 4],
        g[0],
        &r,
        &gait.touchdown.gains,
    );
    for j in 0..3 {
        assert!((out.torques[j] - g[j + 1]).abs() < 1e-12);
    }
    assert!(out.theta1_ddot.abs() < 1e-12);
}

#[test]
fn the_papers_flight_gains_are_unstable_at_100_hz_and_the_matched_gains_are_not() {
    let t = 0.01f32;
    let paper = Gains {
        kp: 400.0f32,
        kd: 300.0,
    };
    let poles = sampled_poles(paper, t);
    // 0.987 and −2.007: the sign-alternating mode doubles each period.
    let mags: [f32; 2] = poles.map(|(re, im)| libm::sqrtf(re * re + im * im));
    assert!(mags.iter().any(|m| *m > 2.0), "{poles:?}");
    let g = pole_matched_gains(paper, t);
    assert!(
        (g.kp - 126.3).abs() < 0.2 && (g.kd - 95.65).abs() < 0.1,
        "{g:?}"
    );
    // The matched loop's poles are e^{sT} of the continuous ones.
    let disc = libm::sqrtf(300.0 * 300.0 - 4.0 * 400.0);
    let want = [
        libm::expf(0.5 * (-300.0 + disc) * t),
        libm::expf(0.5 * (-300.0 - disc) * t),
    ];
    let got = sampled_poles(g, t);
    assert!(
        (got[0].0 - want[0]).abs() < 1e-3 && (got[1].0 - want[1]).abs() < 1e-3,
        "{got:?}"
    );
    for (re, im) in got {
        assert!(libm::sqrtf(re * re + im * im) < 1.0);
    }
}

#[test]
fn matched_gains_of_the_takeoff_and_touchdown_designs() {
    let t = 0.01f32;
    let takeoff = pole_matched_gains(Gains { kp: 60.0, kd: 80.0 }, t);
    assert!(
        (takeoff.kp - 41.3).abs() < 0.2 && (takeoff.kd - 55.3).abs() < 0.1,
        "{takeoff:?}"
    );
    // Touchdown: K_P = 9, K_D = 6, ε = 0.1 → 900, 60: a double pole at −30 (e^{−0.3}).
    let td = pole_matched_gains(Gains::singular_perturbation(9.0f32, 6.0, 0.1), t);
    assert!(
        (td.kp - 671.8).abs() < 1.0 && (td.kd - 48.48).abs() < 0.05,
        "{td:?}"
    );
    let p = sampled_poles(td, t);
    for (re, im) in p {
        assert!(
            (re - libm::expf(-0.3)).abs() < 2e-3 && im.abs() < 0.02,
            "{p:?}"
        );
    }
    // Complex continuous poles map too: 400 ± with K_d = 10 (ω ≈ 19.4 rad/s).
    let c = pole_matched_gains(
        Gains {
            kp: 400.0,
            kd: 10.0,
        },
        t,
    );
    let p = sampled_poles(c, t);
    let r = libm::expf(-5.0 * t);
    assert!((libm::sqrtf(p[0].0 * p[0].0 + p[0].1 * p[0].1) - r).abs() < 1e-3);
    // Nonsense in, the same out.
    let bad = Gains {
        kp: f32::NAN,
        kd: 1.0,
    };
    assert!(pole_matched_gains(bad, t).kp.is_nan());
}

#[test]
fn heel_down_law_supplies_the_flat_foot_torque_and_matches_20_given_that_torque() {
    let model = Model::<f64>::new(&Params::table_i());
    let gait = Gait::<f64>::table_ii();
    let theta = [0.0, 2.3, -1.4, 1.4];
    let theta_dot = [0.0, -2.0, 4.0, -3.0];
    let cfg = Configuration::new(&theta);
    let r = gait.takeoff.reference(0.05);
    let a_b = shape_acceleration(&theta, &theta_dot, &r, &gait.takeoff.gains);
    let d = PhaseDynamics::new(&model, Support::Stance, &cfg, &theta_dot);
    let (out, tau1) = d.law_heel_down(&a_b);
    assert!(tau1 >= 0.0);
    if tau1 > 0.0 {
        assert!(out.theta1_ddot.abs() < 1e-9, "foot held flat");
        let same = output_zeroing(
            &model,
            Support::Stance,
            &cfg,
            &theta_dot,
            tau1,
            &r,
            &gait.takeoff.gains,
        );
        for j in 0..3 {
            assert!((same.torques[j] - out.torques[j]).abs() < 1e-9);
        }
    }
    // Forward dynamics of the law's torques with the heel held gives back a_b.
    let (acc, load) = d.shape_acceleration(&out.torques, true, 0.0).unwrap();
    for j in 0..3 {
        assert!((acc[j] - a_b[j]).abs() < 1e-6, "{acc:?} {a_b:?}");
    }
    assert!((load - tau1).abs() < 1e-6);
}

#[test]
fn the_contact_limit_scales_a_command_that_would_unload_the_toe() {
    let model = Model::<f32>::new(&Params::table_i());
    let theta = [0.0f32, 2.3638, -1.5217, 1.5286];
    let theta_dot = [0.0f32; 4];
    let cfg = Configuration::new(&theta);
    let d = PhaseDynamics::new(&model, Support::Stance, &cfg, &theta_dot);
    let limits = ContactLimits::default();
    // Standing still: the toe carries its share, nothing to limit.
    let (a0, alpha0) = limit_for_contact(&model, &d, &cfg, &theta_dot, &[0.0; 3], true, &limits);
    assert_eq!((a0, alpha0), ([0.0; 3], 1.0));
    let f_rest = toe_reaction(&model, &d, &cfg, &theta_dot, &[0.0; 3], true);
    assert!(f_rest[1] > 0.0 && f_rest[1] < model.mass * 9.81);
    // A violent command (some direction of ±2000 rad/s²) unloads the toe or makes it slip:
    // scaled back until the toe keeps 5 % of the weight and the friction cone.
    let weight = model.mass * 9.81;
    let violates = |f: [f32; 2]| {
        f[1] < limits.min_normal_fraction * weight || f[0].abs() > limits.friction * f[1]
    };
    let mut found = None;
    for dir in 0..27 {
        let c = [
            (dir % 3) as f32 - 1.0,
            ((dir / 3) % 3) as f32 - 1.0,
            (dir / 9) as f32 - 1.0,
        ];
        let a = c.map(|v| 2000.0 * v);
        if violates(toe_reaction(&model, &d, &cfg, &theta_dot, &a, true)) {
            found = Some(a);
            break;
        }
    }
    let drop = found.unwrap_or([0.0; 3]);
    let f_drop = toe_reaction(&model, &d, &cfg, &theta_dot, &drop, true);
    if violates(f_drop) {
        let (a, alpha) = limit_for_contact(&model, &d, &cfg, &theta_dot, &drop, true, &limits);
        assert!((0.0..1.0).contains(&alpha));
        let f = toe_reaction(&model, &d, &cfg, &theta_dot, &a, true);
        assert!(f[1] >= limits.min_normal_fraction * weight - 1e-3, "{f:?}");
        assert!(f[0].abs() <= limits.friction * f[1] + 1e-3, "{f:?}");
    } else {
        panic!("no test command violates the contact: {f_drop:?}");
    }
}

/// The toe reaction from its definition (the law's passive row, then a_CM = J θ̈ + J̇ θ̇):
/// the reference for the affine form `toe_reaction` uses.
fn toe_reaction_direct(
    model: &Model<f32>,
    d: &PhaseDynamics<f32>,
    cfg: &Configuration<f32>,
    theta_dot: &Vec4<f32>,
    a_b: &[f32; 3],
    heel_held: bool,
) -> [f32; 2] {
    let (out, tau1) = if heel_held {
        d.law_heel_down(a_b)
    } else {
        (d.law(0.0, a_b), 0.0)
    };
    let theta1_ddot = if heel_held && tau1 > 0.0 {
        0.0
    } else {
        out.theta1_ddot
    };
    let a = model.cm_acceleration(cfg, theta_dot, &[theta1_ddot, a_b[0], a_b[1], a_b[2]]);
    let c1 = cfg.cos_q[0];
    let heel = if c1 > 0.0 {
        tau1 / (model.params.links[0].length * c1)
    } else {
        0.0
    };
    [
        model.mass * a[0],
        model.mass * (a[1] + model.params.gravity) - heel,
    ]
}

/// State k of a fixed pseudo-random set around the stance posture, with rates and commanded
/// shape accelerations of a jump's size (the takeoff reaches ~15 rad/s and ~1000 rad/s²):
/// (θ, θ̇, a_b).
fn jump_sized_state(k: u32) -> ([f64; 4], [f64; 4], [f64; 3]) {
    let u = |i: u32| ((k.wrapping_mul(2654435761).rotate_left(i * 7) % 2001) as f64 / 1000.0) - 1.0;
    (
        [
            0.3 * u(1),
            2.36 + 0.5 * u(2),
            -1.52 + 0.5 * u(3),
            1.53 + 0.5 * u(4),
        ],
        [5.0 * u(5), 15.0 * u(6), 15.0 * u(7), 15.0 * u(8)],
        [1000.0 * u(9), 1000.0 * u(10), 1000.0 * u(11)],
    )
}

#[test]
fn the_toe_reaction_equals_the_direct_one() {
    let model = Model::<f32>::new(&Params::table_i());
    let weight = model.weight();
    let mut worst = 0.0f32;
    let mut cases = 0;
    // Both heel modes and both sides of the heel switch.
    for k in 0..400u32 {
        let (theta, theta_dot, a_b) = jump_sized_state(k);
        let (theta, theta_dot) = (theta.map(|v| v as f32), theta_dot.map(|v| v as f32));
        let a_b = a_b.map(|v| v as f32);
        let cfg = Configuration::new(&theta);
        let d = PhaseDynamics::new(&model, Support::Stance, &cfg, &theta_dot);
        for held in [true, false] {
            let want = toe_reaction_direct(&model, &d, &cfg, &theta_dot, &a_b, held);
            let got = toe_reaction(&model, &d, &cfg, &theta_dot, &a_b, held);
            for r in 0..2 {
                // Relative to the larger of the reaction and the weight (a reaction near 0
                // is a sum of terms of the weight's size).
                let scale = want[r].abs().max(weight);
                worst = worst.max((got[r] - want[r]).abs() / scale);
            }
            cases += 1;
        }
    }
    std::eprintln!("toe reaction: worst relative difference {worst:e} over {cases} cases");
    assert_eq!(cases, 800);
    assert!(worst < 1e-5, "worst relative difference {worst:e}");
}

/// The contact limit's α is the largest that meets the limits: at α a_b the reaction (from
/// its definition) meets them, and a little past α it does not, over states and commands of
/// a jump's size, with the heel held (both sides of its switch) and free.
#[test]
fn the_contact_limit_takes_the_largest_alpha_that_meets_the_limits() {
    let model = Model::<f32>::new(&Params::table_i());
    let limits = ContactLimits::default();
    let weight = model.weight();
    let margins = |f: [f32; 2]| {
        let (f_min, mu) = (limits.min_normal_fraction * weight, limits.friction);
        [f[1] - f_min, mu * f[1] - f[0], mu * f[1] + f[0]]
    };
    let (mut scaled, mut bent, mut infeasible) = (0, 0, 0);
    for k in 0..2000u32 {
        let (theta, theta_dot, a_b) = jump_sized_state(k);
        let (theta, theta_dot) = (theta.map(|v| v as f32), theta_dot.map(|v| v as f32));
        let a_b = a_b.map(|v| 3.0 * v as f32);
        let cfg = Configuration::new(&theta);
        let d = PhaseDynamics::new(&model, Support::Stance, &cfg, &theta_dot);
        for held in [true, false] {
            let (a, alpha) = limit_for_contact(&model, &d, &cfg, &theta_dot, &a_b, held, &limits);
            assert!((0.0..=1.0).contains(&alpha), "α = {alpha}");
            for j in 0..3 {
                assert_eq!(a[j], alpha * a_b[j]);
            }
            let at = |x: f32| {
                let p = a_b.map(|v| x * v);
                margins(toe_reaction_direct(&model, &d, &cfg, &theta_dot, &p, held))
            };
            // A tolerance of 1e-4 of the weight: the reaction's rounding in f32.
            let tol = 1e-4 * weight;
            if alpha == 1.0 {
                assert!(at(1.0).iter().all(|c| *c >= -tol), "k {k}: {:?}", at(1.0));
                continue;
            }
            scaled += 1;
            if at(0.0).iter().any(|c| *c <= tol) {
                // The state fails the limits with no shape acceleration at all: no α meets
                // them (each constraint is scaled to where it binds, if it does).
                infeasible += 1;
                continue;
            }
            assert!(
                at(alpha).iter().all(|c| *c >= -tol),
                "k {k} α {alpha}: {:?}",
                at(alpha)
            );
            let past = (alpha + 1e-3).min(1.0);
            assert!(
                at(past).iter().any(|c| *c < tol),
                "k {k} α {alpha}: {:?}",
                at(past)
            );
            let tau1 = |x: f32| {
                let mut t = d.bias[0];
                for j in 0..3 {
                    t += d.mass[0][j + 1] * x * a_b[j];
                }
                t
            };
            if held && (tau1(0.0) > 0.0) != (tau1(1.0) > 0.0) {
                bent += 1;
            }
        }
    }
    std::eprintln!("contact limit: {scaled} commands scaled, {bent} across the heel's switch, {infeasible} infeasible at rest");
    assert!(
        scaled > 100 && bent > 20,
        "{scaled} scaled, {bent} across the switch"
    );
}

/// The accuracy bound for the chips' arithmetic (f32 with fixed-point sin/cos):
/// eq. (20)'s torques within 1e-3 of the f64 model's, relative to the largest joint torque,
/// over postures, rates and commands of a jump's size, in stance (heel up and held) and flight.
#[test]
fn f32_law_torques_are_within_1e_3_of_the_f64_model() {
    let m64 = Model::<f64>::new(&Params::table_i());
    let m32 = Model::<f32>::new(&Params::table_i());
    let mut worst = 0.0f64;
    for k in 0..400u32 {
        let (theta, theta_dot, a_b) = jump_sized_state(k);
        for support in [Support::Stance, Support::Flight] {
            let d64 = PhaseDynamics::new(&m64, support, &Configuration::new(&theta), &theta_dot);
            let d32 = PhaseDynamics::new(
                &m32,
                support,
                &Configuration::new(&theta.map(|v| v as f32)),
                &theta_dot.map(|v| v as f32),
            );
            let a32 = a_b.map(|v| v as f32);
            let pairs = [
                (d64.law(0.0, &a_b).torques, d32.law(0.0, &a32).torques),
                (
                    d64.law_heel_down(&a_b).0.torques,
                    d32.law_heel_down(&a32).0.torques,
                ),
            ];
            for (t64, t32) in pairs {
                let scale = t64.iter().fold(0.0f64, |m, t| m.max(t.abs()));
                for j in 0..3 {
                    worst = worst.max((t32[j] as f64 - t64[j]).abs() / scale);
                }
            }
        }
    }
    std::eprintln!("f32 law torques against f64: worst relative difference {worst:e}");
    assert!(worst < 1e-3, "worst relative difference {worst:e}");
}

/// The one-solve predictions from the law's own command equal the two solves of
/// `shape_accelerations` (up to rounding), in stance with the heel held or free and in
/// flight; a held heel that would pull for the blend's torques is solved in full as there.
#[test]
fn blended_accelerations_equal_the_two_solves() {
    let model = Model::<f32>::new(&Params::table_i());
    let (mut worst, mut cases, mut lifted) = (0.0f32, 0, 0);
    for k in 0..300u32 {
        let (theta, theta_dot, a_b) = jump_sized_state(k);
        let (theta, theta_dot) = (theta.map(|v| v as f32), theta_dot.map(|v| v as f32));
        let a_b = a_b.map(|v| v as f32);
        let act: [f32; 3] = core::array::from_fn(|j| 3.0 * (((k + j as u32) % 7) as f32 - 3.0));
        let cfg = Configuration::new(&theta);
        for (support, held) in [
            (Support::Stance, true),
            (Support::Stance, false),
            (Support::Flight, false),
        ] {
            let d = PhaseDynamics::new(&model, support, &cfg, &theta_dot);
            let (out, tau1) = if held {
                d.law_heel_down(&a_b)
            } else {
                (d.law(0.0, &a_b), 0.0)
            };
            let lag = 0.37;
            let Some(got) = d.blend_accelerations((&a_b, &out.torques, tau1), &act, lag, held)
            else {
                assert!(held && tau1 <= 0.0, "case {k}");
                continue;
            };
            let applied: [f32; 3] =
                core::array::from_fn(|j| out.torques[j] + (act[j] - out.torques[j]) * lag);
            let want = d.shape_accelerations([&applied, &act], held, 0.0);
            for (g, w) in got.iter().zip(&want) {
                let ((ga, gt), (wa, wt)) = (g.unwrap(), w.unwrap());
                let scale = wa.iter().fold(1000.0f32, |m, v| m.max(v.abs()));
                for j in 0..3 {
                    worst = worst.max((ga[j] - wa[j]).abs() / scale);
                }
                assert!(
                    (gt - wt).abs() <= 1e-3 * (1.0 + wt.abs()),
                    "case {k}: {gt} {wt}"
                );
                if held && wt == 0.0 {
                    lifted += 1;
                }
            }
            cases += 1;
        }
    }
    std::eprintln!("blended accelerations: worst relative difference {worst:e} over {cases} cases, {lifted} lifted heels");
    assert!(cases > 600);
    assert!(worst < 1e-4, "worst relative difference {worst:e}");
}
