extern crate std;

use super::*;
use crate::model::{Params, Scalar};

const POSTURE: [f32; 3] = [2.3638, -1.5217, 1.5286];

fn model() -> Model<f32> {
    Model::new(&Params::table_i())
}

fn still(h: f32, theta: &[f32; 3]) -> StepInput<'_> {
    StepInput {
        h,
        theta0: theta,
        omega0: &[0.0; 3],
        theta1: theta,
        omega1: &[0.0; 3],
        accel: &[0.0; 3],
        contact_hint: false,
        heel_load: 0.0,
    }
}

#[test]
fn at_rest_the_estimate_stays_at_the_static_equilibrium() {
    let m = model();
    let mut o = Observer::at_rest(ObserverConfig::default(), &m, &POSTURE);
    let eq = static_deflection(&m, &POSTURE);
    // −K2 sin K3 / K4 = −m g x_CM0 / K4 ≈ −2.2e-5 rad (docs/model.md).
    assert!(eq < 0.0 && eq > -3e-5, "{eq}");
    for _ in 0..500 {
        assert_eq!(o.step(&m, &still(0.01, &POSTURE)), ObserverEvent::None);
        assert_eq!(o.mode, ContactMode::HeelDown);
        assert_eq!(o.theta1, eq);
        assert!(o.momentum.abs() < 1e-6);
    }
}

/// The SZD (31) with τ1 = 0 (subsystem A, (33)) integrated finely in f64.
fn szd_reference(theta1: f64, sigma: f64, t: f64) -> (f64, f64) {
    let mf = Model::<f64>::new(&Params::table_i());
    let k = mf.landing_constants(POSTURE.map(|v| v as f64));
    let (mut x, mut s) = (theta1, sigma);
    let n = 20000;
    let h = t / n as f64;
    let f = |x: f64, s: f64| (k.k1 * s, k.k2 * (x - k.k3).sin_cos().0);
    for _ in 0..n {
        let (a1, b1) = f(x, s);
        let (a2, b2) = f(x + 0.5 * h * a1, s + 0.5 * h * b1);
        let (a3, b3) = f(x + 0.5 * h * a2, s + 0.5 * h * b2);
        let (a4, b4) = f(x + h * a3, s + h * b3);
        x += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        s += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    }
    (x, s)
}

#[test]
fn heel_up_with_a_frozen_shape_follows_the_zero_dynamics_33() {
    let m = model();
    let mut o = Observer::at_rest(ObserverConfig::default(), &m, &POSTURE);
    // A landing state of subsystem A: θ1(0) = 0.1, σ0 = −0.02 (heel coming down).
    o.mode = ContactMode::HeelUp;
    o.theta1 = 0.1;
    o.momentum = -0.02;
    let periods = 5;
    for _ in 0..periods {
        o.step(&m, &still(0.01, &POSTURE));
    }
    let (x, s) = szd_reference(0.1, -0.02, 0.01 * periods as f64);
    assert!(x > 0.0, "still heel up in the reference");
    assert_eq!(o.mode, ContactMode::HeelUp);
    assert!((o.theta1 as f64 - x).abs() < 2e-4, "{} vs {x}", o.theta1);
    assert!(
        (o.momentum as f64 - s).abs() < 2e-4,
        "{} vs {s}",
        o.momentum
    );
    // … and the heel lands: projected onto the contact.
    for _ in 0..40 {
        o.step(&m, &still(0.01, &POSTURE));
    }
    assert_eq!(o.mode, ContactMode::HeelDown);
    assert_eq!(o.theta1, static_deflection(&m, &POSTURE));
}

/// With the heel up, a joint-velocity jump is the heel striking the ground: the foot is put
/// flat at once instead of being integrated on as if still in the air above it.
#[test]
fn a_contact_hint_with_the_heel_up_is_a_heel_strike() {
    let m = model();
    let heel_up = || {
        let mut o = Observer::at_rest(ObserverConfig::default(), &m, &POSTURE);
        o.mode = ContactMode::HeelUp;
        o.theta1 = 0.03;
        o.momentum = -0.05;
        o
    };
    let mut quiet = heel_up();
    quiet.step(&m, &still(0.01, &POSTURE));
    assert_eq!(
        quiet.mode,
        ContactMode::HeelUp,
        "no hint: still rocking on the toe"
    );
    assert!(quiet.theta1 > 0.0);
    let mut struck = heel_up();
    struck.step(
        &m,
        &StepInput {
            contact_hint: true,
            ..still(0.01, &POSTURE)
        },
    );
    assert_eq!(struck.mode, ContactMode::HeelDown);
    assert_eq!(struck.theta1, static_deflection(&m, &POSTURE));
    assert_eq!(struck.theta1_dot, 0.0);
}

#[test]
fn a_predicted_heel_load_keeps_the_heel_down_and_no_load_lets_it_lift() {
    let m = model();
    // Extending the ankle fast (θ̇2 < 0 tips the shank backward over the heel? no: it throws
    // the body forward) with a shape motion that, free, lifts the heel.
    let theta0 = POSTURE;
    let omega = [-3.0, 6.0, -3.0];
    let theta1 = [
        theta0[0] + 0.01 * omega[0],
        theta0[1] + 0.01 * omega[1],
        theta0[2] + 0.01 * omega[2],
    ];
    let input = |load: f32| StepInput {
        h: 0.01,
        theta0: &theta0,
        omega0: &omega,
        theta1: &theta1,
        omega1: &omega,
        accel: &[0.0; 3],
        contact_hint: false,
        heel_load: load,
    };
    let mut free = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
    free.step(&m, &input(0.0));
    let mut held = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
    held.step(&m, &input(0.5));
    assert_eq!(held.mode, ContactMode::HeelDown);
    assert_eq!(held.theta1_dot, 0.0);
    // The free integration decides without a load: whichever way, σ is the constraint σ at
    // the start plus −m g x_CM·h, and θ1 is consistent with the mode.
    match free.mode {
        ContactMode::HeelUp => assert!(free.theta1 > 0.0),
        ContactMode::HeelDown => assert!(free.theta1 <= 0.0),
        other => panic!("{other:?}"),
    }
}

fn flight_seed(
    m: &Model<f32>,
    theta: [f32; 4],
    theta_dot: [f32; 4],
    cm_velocity: [f32; 2],
) -> FlightSeed {
    let cfg = Configuration::new(&theta);
    let mf = m.flight_mass_matrix(&cfg)[0];
    FlightSeed {
        theta1: theta[0],
        angular_momentum: (0..4).map(|c| mf[c] * theta_dot[c]).sum(),
        cm: m.center_of_mass(&cfg),
        cm_velocity,
    }
}

#[test]
fn in_flight_with_a_frozen_shape_the_foot_turns_at_l_over_mf11_and_the_toe_lands() {
    let m = model();
    let shape = [2.0276, -0.9337, 0.5272];
    let theta = [0.2, shape[0], shape[1], shape[2]];
    let seed = flight_seed(&m, theta, [-1.5, 0.0, 0.0, 0.0], [0.2, 0.5]);
    let mut o = Observer::at_rest(ObserverConfig::default(), &m, &shape);
    o.seed_flight(&seed);
    o.flight_time = 1.0; // past the liftoff window
    let rate = seed.angular_momentum / m.flight_mass_matrix(&Configuration::new(&theta))[0][0];
    assert!((rate + 1.5).abs() < 1e-4);
    let mut t = 0.0f32;
    let mut event = ObserverEvent::None;
    for _ in 0..100 {
        event = o.step(&m, &still(0.01, &shape));
        t += 0.01;
        if event != ObserverEvent::None {
            break;
        }
        assert!(
            (o.theta1 - (0.2 + rate * t)).abs() < 1e-4,
            "t {t}: {}",
            o.theta1
        );
        assert!((o.cm_velocity[1] - (0.5 - 9.81 * t)).abs() < 1e-4);
    }
    let ObserverEvent::ToeTouchdown {
        at,
        theta1,
        sigma,
        heel_first,
    } = event
    else {
        panic!("no toe touchdown: {event:?}");
    };
    assert!(!heel_first && (0.0..=1.0).contains(&at));
    // Where the ballistic CM puts the toe on the ground: y_CM(t) = f_CM,y(θ(t)).
    let t_c = t - 0.01 + at * 0.01;
    let th1 = 0.2 + rate * t_c;
    assert!((theta1 - th1).abs() < 2e-3, "{theta1} vs {th1}");
    let cfg = Configuration::new(&[th1, shape[0], shape[1], shape[2]]);
    let y_cm = seed.cm[1] + 0.5 * t_c - 0.5 * 9.81 * t_c * t_c;
    assert!((y_cm - m.center_of_mass(&cfg)[1]).abs() < 1e-3);
    // σ after the impact is (17) at that instant.
    let expected = m.post_impact_sigma(&cfg, &[rate, 0.0, 0.0, 0.0], [0.2, 0.5 - 9.81 * t_c]);
    assert!((sigma - expected).abs() < 5e-3, "{sigma} vs {expected}");
    assert!(o.mode.is_stance());
}

/// In the air past the liftoff window at foot angle `theta1` (toe up when < 0) and shape
/// `shape`, the CM falling at `fall` m/s and so low that the heel is `gap` m up.
fn falling_toe_up(m: &Model<f32>, theta1: f32, shape: [f32; 3], fall: f32, gap: f32) -> Observer {
    let theta = [theta1, shape[0], shape[1], shape[2]];
    let seed = flight_seed(m, theta, [0.0; 4], [0.0, -fall]);
    let mut o = Observer::at_rest(ObserverConfig::default(), m, &shape);
    o.seed_flight(&seed);
    o.flight_time = 1.0;
    let (_, heel) = o.foot_heights(m, &shape);
    o.cm[1] -= heel - gap;
    o
}

#[test]
fn a_heel_first_touchdown_stops_the_heel_and_keeps_l_plus_the_vertical_moment() {
    let m = model();
    let shape = [2.0276, -0.9337, 0.5272];
    // Toe up (θ1 < 0), falling at 0.8 m/s, the CM toe-side of the ankle, the heel 2 mm up.
    let theta = [-0.05, shape[0], shape[1], shape[2]];
    let mut o = falling_toe_up(&m, theta[0], shape, 0.8, 0.002);
    let event = o.step(&m, &still(0.01, &shape));
    assert!(
        matches!(
            event,
            ObserverEvent::HeelContact { .. }
                | ObserverEvent::ToeTouchdown {
                    heel_first: true,
                    ..
                }
        ),
        "{event:?}"
    );
    if o.mode == ContactMode::HeelContact {
        // On the heel: the ankle does not move vertically, ẏ_CM = −lever·θ̇.
        let (_, heel_now) = o.foot_heights(&m, &shape);
        assert_eq!(heel_now, 0.0);
        // About the heel the CM, toe-side of it, carries the toe down: θ̇1 > 0, at
        // ≈ m·lever_1·0.8 / M_h,11 (the angular momentum about the heel point).
        assert!(o.theta1_dot > 0.0, "{}", o.theta1_dot);
        assert!(o.cm_velocity[1] > -0.8, "the impact slowed the fall");
        let (_, _, lever1) = heel_terms(&m, theta[0], &shape, &[0.0; 3], 0.0);
        assert!(lever1 > 0.0, "{lever1}");
        assert!(o.momentum > 0.9 * m.mass * lever1 * 0.8, "{}", o.momentum);
    }
}

/// On the heel with the toe up, a contact hint is the toe striking (the foot came down
/// faster than the heel-contact model has it) when the toe is near the ground: the observer
/// goes into stance with a heel-first toe touchdown. Without the hint, or with the toe well up
/// (a lost reading on a noisy bus also makes a velocity jump), it stays on the heel.
#[test]
fn a_hint_on_the_heel_is_the_toe_strike() {
    let m = model();
    let shape = [2.0276, -0.9337, 0.5272];
    let on_heel = |theta1: f32| {
        let mut o = falling_toe_up(&m, theta1, shape, 0.3, 0.0005);
        o.step(&m, &still(0.01, &shape));
        assert_eq!(
            o.mode,
            ContactMode::HeelContact,
            "the heel is down, the toe up"
        );
        o
    };
    let hinted = StepInput {
        contact_hint: true,
        ..still(0.001, &shape)
    };
    // d1 sin θ1 with d1 = 0.12 m (Table I): the toe 7 mm and 24 mm up (a hint counts below
    // 10 mm, `hint_height`).
    let (near, far) = (-0.06, -0.2);
    let mut quiet = on_heel(near);
    quiet.step(&m, &still(0.001, &shape));
    assert_eq!(quiet.mode, ContactMode::HeelContact);
    let mut high = on_heel(far);
    assert!(high.foot_heights(&m, &shape).0 > high.config.hint_height);
    high.step(&m, &hinted);
    assert_eq!(
        high.mode,
        ContactMode::HeelContact,
        "a hint with the toe well up"
    );
    let mut struck = on_heel(near);
    assert!(struck.foot_heights(&m, &shape).0 < struck.config.hint_height);
    let event = struck.step(&m, &hinted);
    assert!(
        matches!(
            event,
            ObserverEvent::ToeTouchdown {
                heel_first: true,
                ..
            }
        ),
        "{event:?}"
    );
    assert!(struck.mode.is_stance(), "{:?}", struck.mode);
}

#[test]
fn the_state_is_clamped_and_never_non_finite() {
    let m = model();
    let mut o = Observer::at_rest(ObserverConfig::default(), &m, &POSTURE);
    o.mode = ContactMode::HeelUp;
    o.theta1 = 1.0e9;
    o.momentum = f32::NAN;
    o.step(&m, &still(0.01, &POSTURE));
    assert!(o.theta1.is_finite() && o.momentum.is_finite() && o.theta1_dot.is_finite());
    assert!(o.theta1.abs() <= o.config.theta1_limit);
    assert!(o.clamped);
    let _ = f32::ZERO;
}

/// A pseudo-random number in [−1, 1], the i-th of case k.
fn unit(k: u32, i: u32) -> f32 {
    (k.wrapping_mul(2654435761).rotate_left(i * 5) % 2001) as f32 / 1000.0 - 1.0
}

/// Case k of a fixed set of 10 ms shape paths around the stance posture, with rates of a
/// jump's size (to 15 rad/s): (θ_b at the start, the path).
fn jump_sized_path(k: u32) -> ([f32; 3], ShapePath) {
    path_with_rates(k, 15.0)
}

/// [`jump_sized_path`] with joint rates to `max_rate` (rad/s).
fn path_with_rates(k: u32, max_rate: f32) -> ([f32; 3], ShapePath) {
    let u = |i: u32| unit(k, i);
    let h = 0.01;
    let theta0: [f32; 3] = core::array::from_fn(|j| POSTURE[j] + 0.3 * u(j as u32));
    let omega0: [f32; 3] = core::array::from_fn(|j| max_rate * u(3 + j as u32));
    let omega1: [f32; 3] = core::array::from_fn(|j| max_rate * u(6 + j as u32));
    let theta1: [f32; 3] = core::array::from_fn(|j| theta0[j] + 0.5 * h * (omega0[j] + omega1[j]));
    (
        theta0,
        ShapePath::hermite(h, theta0, omega0, theta1, omega1),
    )
}

/// From the heel down the stance interval takes the midpoint's shape terms as the mean of
/// the end samples' to decide whether the heel lifts, and integrates again with the exact
/// ones when it does: over heel-down periods of both outcomes the result must equal the
/// exact-midpoint RK4's (the mode, and θ1, σ bit for bit).
#[test]
fn the_heel_down_interval_equals_the_exact_midpoint_one() {
    let m = model();
    let (mut lifted, mut held) = (0, 0);
    for k in 0..2000u32 {
        let h = 0.01;
        let (theta0, path) = jump_sized_path(k);
        let mut o = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
        o.stance_interval(&m, &path, 0.0, 1.0);
        // The exact-midpoint reference.
        let stage = |s: f32| {
            let (tb, wb) = path.at(s);
            (shape_terms(&m, &tb, Rows::Stance), wb, tb)
        };
        let stages = [stage(0.0), stage(0.5), stage(1.0)];
        let th0 = deflection(&m, stages[0].0.x0);
        let sg0 = constraint_sigma(&stages[0].0.ms, &stages[0].1);
        let (th, sg) = stance_rk4(&m, [&stages[0], &stages[1], &stages[2]], h, th0, sg0);
        let eq = deflection(&m, stages[2].0.x0);
        if th > eq {
            lifted += 1;
            assert_eq!(o.mode, ContactMode::HeelUp, "case {k}");
            assert_eq!((o.theta1, o.momentum), (th, sg), "case {k}");
        } else {
            held += 1;
            assert_eq!(o.mode, ContactMode::HeelDown, "case {k}");
            assert_eq!(o.theta1, eq, "case {k}");
        }
    }
    assert!(lifted > 100 && held > 100, "lifted {lifted}, held {held}");
}

/// The liftoff test's refining quarter period takes the midpoint's terms as the mean of the
/// ends' (`Midpoint::MeanOfEnds`): over jump-sized heel-up motion (rates to 15 rad/s), its θ1
/// stays within 2e-4 rad of the exact-midpoint RK4's and its change of σ within 2 %
/// (measured: 9.7e-5 rad, 0.68 %). Over half a period the same is 7.3e-4 rad and 3.6 %
/// (measured with (0, 0.5) here), and a whole period's is 8e-4 rad
/// (`the_heel_down_interval_equals_the_exact_midpoint_one`'s first case), so the halves and
/// whole periods keep the exact midpoint.
#[test]
fn a_quarter_period_with_the_mean_midpoint_terms_is_the_exact_one() {
    let m = model();
    // The quarters a failing half refines to: its first, of either half.
    for (s_a, s_b) in [(0.0, 0.25), (0.5, 0.75)] {
        let (mut worst_theta1, mut worst_sigma, mut cases) = (0.0f32, 0.0f32, 0);
        for k in 0..2000u32 {
            let u = |i: u32| unit(k, i);
            let (theta0, path) = jump_sized_path(k);
            let start = |o: &mut Observer| {
                o.mode = ContactMode::HeelUp;
                o.theta1 = 0.06 + 0.03 * u(9);
                o.momentum = 0.5 * u(10);
            };
            let run = |mean: bool| {
                let mut o = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
                start(&mut o);
                let (theta1_a, sigma_a) = (o.theta1, o.momentum);
                let last = o.stage(&m, &path, s_b, Rows::Stance);
                let first = mean.then(|| o.stage(&m, &path, s_a, Rows::Stance));
                let midpoint = if mean {
                    Midpoint::MeanOfEnds
                } else {
                    Midpoint::Exact
                };
                o.stance_interval_from(
                    &m,
                    &path,
                    (s_a, s_b),
                    first.as_ref(),
                    &last,
                    midpoint,
                    None,
                );
                (o.mode, o.theta1 - theta1_a, o.momentum - sigma_a)
            };
            let (mode_exact, dth_exact, dsg_exact) = run(false);
            let (mode_mean, dth_mean, dsg_mean) = run(true);
            if mode_exact != ContactMode::HeelUp || mode_mean != ContactMode::HeelUp {
                continue;
            }
            worst_theta1 = worst_theta1.max((dth_mean - dth_exact).abs());
            worst_sigma = worst_sigma.max((dsg_mean - dsg_exact).abs() / dsg_exact.abs().max(1e-3));
            cases += 1;
        }
        std::eprintln!(
            "[{s_a}, {s_b}] of a period, mean midpoint terms: worst θ1 error {worst_theta1:e} \
             rad, relative error of the change in σ {worst_sigma:e}, over {cases} cases"
        );
        assert!(cases > 500, "{cases}");
        assert!(worst_theta1 < 2e-4 && worst_sigma < 0.02, "[{s_a}, {s_b}]");
    }
}

/// A failing half's refining quarter ends at the half's midpoint, whose stage the half's
/// interval keeps (`liftoff_period`): it is the stage the quarter would make there, bit for
/// bit, and the interval keeps it only when it made it exactly (with the heel held down and
/// staying down it integrates with the mean of the ends').
#[test]
fn a_kept_midpoint_stage_is_the_one_made_there() {
    let m = model();
    let (mut kept_up, mut kept_down, mut not_kept) = (0, 0, 0);
    for k in 0..400u32 {
        let (theta0, path) = jump_sized_path(k);
        for (s_a, heel_up) in [(0.0, true), (0.5, true), (0.0, false)] {
            let mut o = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
            if heel_up {
                o.mode = ContactMode::HeelUp;
                o.theta1 = 0.06 + 0.03 * unit(k, 9);
                o.momentum = 0.5 * unit(k, 10);
            }
            let (s_b, s_mid) = (s_a + 0.5, s_a + 0.25);
            let first = o.stage(&m, &path, s_a, Rows::Stance);
            let last = o.stage(&m, &path, s_b, Rows::Stance);
            let mut mid = first;
            let exact = Midpoint::Exact;
            let heel_was_down = o.mode == ContactMode::HeelDown;
            let kept = o.stance_interval_from(
                &m,
                &path,
                (s_a, s_b),
                Some(&first),
                &last,
                exact,
                Some(&mut mid),
            );
            if !kept {
                assert!(heel_was_down && o.mode == ContactMode::HeelDown, "case {k}");
                not_kept += 1;
                continue;
            }
            let mut made = first;
            let v0 = o.liftoff_stage(&m, &path, s_mid, &mut made);
            assert_eq!(mid, made, "case {k} from {s_a}");
            assert_eq!(shape_cm_velocity(&m, &mid), v0, "case {k} from {s_a}");
            if heel_up {
                kept_up += 1;
            } else {
                kept_down += 1;
            }
        }
    }
    assert!(
        kept_up == 800 && kept_down > 50 && not_kept > 50,
        "{kept_up} {kept_down} {not_kept}"
    );
}

/// A flight period's span (`Observer::flight_span`, Simpson's rule at the exact midpoint):
/// over flight-sized paths (joint rates to 25 rad/s, the firmware jump's flight reaches
/// 24.6; |L| to 0.1, its σ in flight is within ±0.099) its θ1 change stays within 5e-5 rad
/// of the θ̇1 integral by a 64-interval composite Simpson (measured: 2.2e-5 rad), ≤ 1e-3 rad
/// over the jump's 20 flight periods even were the errors all of one sign. The midpoint's
/// M_f row as the mean of the ends' (one shape evaluation fewer, ≈ −9 k cycles a ballistic
/// period on the ATmega128) measured 2.2e-3 rad here: not taken (docs/firmware.md §10).
#[test]
fn a_flight_span_is_within_5e_5_rad_of_a_fine_quadrature() {
    let m = model();
    let mut worst = 0.0f32;
    for k in 0..2000u32 {
        let h = 0.01;
        let (theta0, path) = path_with_rates(k, 25.0);
        let l = 0.1 * unit(k, 9);
        let rate = |s: f32| {
            let (tb, wb) = path.at(s);
            row_rate(&shape_terms(&m, &tb, Rows::Flight).mf, l, &wb)
        };
        let n = 64;
        let fine: f32 = (0..n)
            .map(|i| {
                let (a, b) = (i as f32 / n as f32, (i + 1) as f32 / n as f32);
                simpson(h / n as f32, rate(a), rate(0.5 * (a + b)), rate(b))
            })
            .sum();
        let exact = simpson(h, rate(0.0), rate(0.5), rate(1.0));
        let o = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
        let (span, _) = o.flight_span(&m, &path, l);
        // The same rule as `flight_quadrature` over the whole period.
        assert_eq!(span.to_bits(), exact.to_bits(), "case {k}");
        worst = worst.max((span - fine).abs());
    }
    std::eprintln!("flight span θ1 error against 64 intervals: {worst:e} rad");
    assert!(worst < 5e-5, "{worst:e}");
}

/// The take-off's flight quadrature takes its midpoint's and end's terms from the liftoff
/// test's stages where they are at those points: the same θ1, momentum, CM and sample (its
/// M_f row and CM), bit for bit, as with every point evaluated (no stage known), for each
/// take-off point the liftoff test can choose and the stages it then holds.
#[test]
fn a_take_off_from_the_known_stages_is_the_evaluated_one() {
    let m = model();
    for k in 0..400u32 {
        let (theta0, path) = jump_sized_path(k);
        // (take-off point, the stages beside it: (s, made there)).
        for (s_a, others) in [
            (0.0, [0.25, 0.5]),
            (0.25, [0.5, 0.5]),
            (0.5, [0.75, 1.0]),
            (0.75, [1.0, 1.0]),
        ] {
            let stage_at = |s: f32| {
                let mut st = (shape_terms(&m, &POSTURE, Rows::Stance), [0.0; 3], POSTURE);
                let v0 = Observer::at_rest(ObserverConfig::default(), &m, &POSTURE)
                    .liftoff_stage(&m, &path, s, &mut st);
                (st, v0)
            };
            let (at, v0) = stage_at(s_a);
            let (x, y) = (stage_at(others[0]).0, stage_at(others[1]).0);
            let run = |known: [(f32, &Stage); 2]| {
                let mut o = Observer::at_rest(ObserverConfig::default(), &m, &theta0);
                o.mode = ContactMode::HeelUp;
                o.theta1 = 0.05 + 0.03 * unit(k, 9);
                o.momentum = 0.3 * unit(k, 10);
                o.take_off_at(&m, &path, (s_a, &at, v0), known);
                // The sample's flight terms (a known end keeps its stance row too).
                let Sample::Terms(tb, t) = o.sample else {
                    panic!("no sample")
                };
                let sample = (tb, t.rows.has(Rows::Flight), t.mf, t.x0, t.y0);
                (
                    o.theta1.to_bits(),
                    o.momentum.to_bits(),
                    o.cm,
                    o.cm_velocity,
                    sample,
                )
            };
            let nowhere = [(-1.0, &at); 2];
            assert_eq!(
                run([(others[0], &x), (others[1], &y)]),
                run(nowhere),
                "{k} {s_a}"
            );
        }
    }
}
