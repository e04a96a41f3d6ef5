//! Checks of the analysis against closed forms, hand-made states and the paper's claims.

use super::critical::{kinetic, potential};
use super::internal::{End, InternalState};
use super::*;
use brail_firmware::model::params::STANDING_POSTURE;
use brail_firmware::model::Params;

fn setup() -> Setup {
    Setup::new(Model::new(&Params::<f64>::table_i()), STANDING_POSTURE)
}

/// On Z_s, from the standing posture.
fn on_zs(theta1: f64, sigma: f64) -> InternalState {
    InternalState {
        xi1: [0.0; 3],
        xi2: [0.0; 3],
        theta1,
        sigma,
    }
}

#[test]
fn kappa_at_the_posture_is_k1_k2_k3_and_theta1_rate_inverts_sigma() {
    let s = setup();
    let c = s.constants();
    let k = Kappa::at_shape(&s.model, STANDING_POSTURE);
    assert!((k.k1 - c.k1).abs() < 1e-12 && (k.k2 - c.k2).abs() < 1e-12);
    assert!((k.k3 - c.k3).abs() < 1e-12);
    assert!((c.k1 - 26.1651).abs() < 1e-4 && (c.k2 - 1.7530).abs() < 1e-4);
    // θ̇1 = κ1 σ − κ4·θ̇_b recovers θ̇1 from σ = M_s,1 θ̇ (16) at any shape.
    let st = TouchdownState {
        theta: [0.1063, 2.0276, -0.9337, 0.5272],
        theta_dot: [-9.7475, 5.0864, 9.1061, -6.4239],
    };
    let sigma = st.sigma(&s.model);
    let back = st.with_sigma(&s.model, sigma);
    assert!((back.theta_dot[0] - st.theta_dot[0]).abs() < 1e-12);
    // −m g x_CM = κ2 sin(θ1 − κ3), (29).
    let kb = Kappa::at_shape(&s.model, [2.0276, -0.9337, 0.5272]);
    let lhs = -s.model.weight() * st.x_cm(&s.model);
    assert!((lhs - kb.gravity_moment(0.1063)).abs() < 1e-12);
}

/// Section V-C: on Z_s the critical kinetic index is (K2/K1)(1 − cos(θ10 − K3)) and the
/// critical potential index is 0 (σ0 < 0). With ξ = 0, (36) is (31) exactly.
#[test]
fn critical_indices_on_the_zero_dynamics_manifold_match_the_closed_forms() {
    let s = setup();
    let c = s.constants();
    let sys = cld::cld_system(&s);
    for theta10 in [0.05, 0.1063, 0.3] {
        let closed = c.v_zd_max(theta10);
        let kin = kinetic(
            &sys,
            &on_zs(theta10, -0.1),
            &s.stepping,
            &s.search,
            closed.sqrt(),
        );
        let v = 0.5 * kin.value * kin.value;
        assert!(!kin.at_range_end && kin.monotone);
        assert!(
            ((v - closed) / closed).abs() < 1e-4,
            "θ10 = {theta10}: numeric {v} vs closed form {closed}"
        );
        let pot = potential(&sys, &on_zs(theta10, -0.1), &s.stepping, &s.search);
        let x = Kappa::at_shape(&s.model, STANDING_POSTURE).x_cm(&s.model, pot.value);
        assert!((pot.value - c.k3).abs() < 1e-6, "θ1* = {}", pot.value);
        assert!(0.5 * x * x < 1e-12, "V_xCM^max = {}", 0.5 * x * x);
    }
}

/// The singular-perturbation limit (Appendix IV): with ξ1(0) = 0 and a shape velocity
/// ξ2(0) ≠ 0, V_ID^max converges to the closed form as ε → 0.
#[test]
fn critical_kinetic_index_converges_to_the_closed_form_as_epsilon_goes_to_zero() {
    let mut s = setup();
    let c = s.constants();
    let theta10 = 0.1063;
    let closed = c.v_zd_max(theta10);
    let x0 = InternalState {
        xi1: [0.0; 3],
        xi2: [2.0, 3.0, -2.0],
        theta1: theta10,
        sigma: -0.1,
    };
    let mut errors = Vec::new();
    for eps in [0.1, 0.03, 0.01, 0.003] {
        s.gains.epsilon = eps;
        s.stepping.h = (eps / 300.0).min(1e-4);
        s.stepping.t_max = 2.0;
        let sys = cld::cld_system(&s);
        let kin = kinetic(&sys, &x0, &s.stepping, &s.search, closed.sqrt());
        errors.push(((0.5 * kin.value * kin.value - closed) / closed).abs());
    }
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    assert!(
        errors[0] > 5e-3,
        "ε = 0.1 should differ visibly: {errors:?}"
    );
    assert!(*errors.last().unwrap() < 1e-4, "{errors:?}");
}

#[test]
fn szd_conditions_on_hand_made_states() {
    let s = setup();
    let c = s.constants();
    let st = s.stepping;
    // Heel up 0.1 rad, coming down slowly: every condition holds and (31) settles.
    let bound = (2.0 * c.v_zd_max(0.1)).sqrt();
    let (ok, run) = szd::analyze(&c, &s.ground, 0.1, -0.5 * bound, &st);
    assert!(ok.zd1.holds && ok.szd1.holds && ok.szd2.holds && ok.szd3.holds);
    assert!(ok.stable);
    assert_eq!(run.end, End::Settled);
    assert!((run.last.theta1 - c.theta1_equilibrium).abs() < 1e-7);
    // The same posture slammed down at twice the bound: ZD1 holds (it reaches θ1 = 0), SZD2
    // does not, so Theorem 3 does not apply.
    let (slam, _) = szd::analyze(&c, &s.ground, 0.1, -2.0 * bound, &st);
    assert!(slam.zd1.holds && slam.szd1.holds);
    assert!(!slam.szd2.holds && !slam.stable);
    assert!((slam.szd2.value - 2.0 * bound).abs() < 1e-12);
    // Rising faster than the bound: ZD1 and SZD2 fail and (33) goes over the toe.
    let (over, run) = szd::analyze(&c, &s.ground, 0.1, 1.05 * bound, &st);
    assert!(!over.zd1.holds && !over.szd2.holds && !over.stable);
    assert_eq!(run.end, End::Fell);
    assert!(over.szd3.sigma_t.is_none() && !over.szd3.holds);
    // Beyond K3: SZD1 fails; with σ0 < −bound ZD1 (case 2) still holds.
    let b2 = (2.0 * c.v_zd_max(0.7)).sqrt();
    let (past, _) = szd::analyze(&c, &s.ground, 0.7, -1.5 * b2, &st);
    assert!(!past.szd1.holds && past.zd1.holds);
}

/// ZD2 is an energy identity: σ_T²/2 − K5 ∫_B σ² dt = E at the end, with E = σ²/2 + U(θ1).
/// A run settling in B ends at E = U(θ_e) < 0, so the ratio sits just below K5.
#[test]
fn zd2_ratio_is_k5_up_to_the_equilibrium_energy_when_settling_in_b() {
    let mut s = setup();
    s.ground.k5 = 3000.0; // overdamped heel: no rebound into A
    s.stepping.h = 1e-5;
    let c = s.constants();
    let (r, run) = szd::analyze(&c, &s.ground, 0.05, -0.05, &s.stepping);
    assert_eq!(run.b_intervals.len(), 1);
    assert_eq!(run.end, End::Settled);
    let sigma_t = r.szd3.sigma_t.unwrap();
    let te = c.theta1_equilibrium;
    // U(θ_e) − U(0) on the B branch: (K2/K1)(cos(θe − K3) − cos K3) + K4 θe² / (2 K1).
    let u = c.k2 / c.k1 * ((te - c.k3).cos() - c.k3.cos()) + c.k4 * te * te / (2.0 * c.k1);
    assert!((u - c.equilibrium_energy()).abs() < 1e-18);
    assert_eq!(r.szd3.ratio_floor, Some(expected_floor(c.k5, u, sigma_t)));
    let expected = c.k5 / (1.0 - 2.0 * u / (sigma_t * sigma_t));
    let ratio = r.szd3.ratio.unwrap();
    assert!(u < 0.0);
    assert!(
        ((ratio - expected) / expected).abs() < 1e-6,
        "{ratio} vs {expected}"
    );
    assert!(ratio < c.k5 && r.szd3.holds && !r.szd3.strict);
}

/// Table IV's touchdowns (simulated and experimental), in both readings of Table I:
/// CLD1 and CLD2 hold, V_xCM^max = 0 at θ1* = κ3(ξ1(0)), and V_ID^max is within 25 % of the
/// paper's 0.015 / 0.0115.
#[test]
fn table_iv_touchdowns_satisfy_cld1_and_cld2_in_both_readings() {
    let cases = [
        (
            [0.1063, 2.0276, -0.9337, 0.5272],
            [-9.7475, 5.0864, 9.1061, -6.4239],
            0.015,
        ),
        (
            [0.0451, 2.0919, -0.7259, 0.3629],
            [-5.44, 1.34, 4.50, -1.90],
            0.0115,
        ),
    ];
    for params in [
        Params::<f64>::table_i(),
        Params::<f64>::table_i_foot_cm_from_ankle(),
    ] {
        let s = Setup::new(Model::new(&params), STANDING_POSTURE);
        for (theta, theta_dot, paper) in cases {
            let r = analyze(&s, &TouchdownState { theta, theta_dot });
            assert!(r.cld.cld1.holds && r.cld.cld2.holds, "{theta:?}");
            assert!(r.cld.potential.v_xcm_max < 1e-12);
            assert!((r.cld.potential.theta1_critical - r.cld.kappa_0.k3).abs() < 1e-6);
            let v = r.cld.kinetic.v_id_max;
            assert!(
                ((v - paper) / paper).abs() < 0.25,
                "{theta:?}: {v} vs {paper}"
            );
            // The search found a positive σ*, as Table IV's V_ID row (σ(0) = +0.1732).
            assert!(r.cld.kinetic.sigma_critical > 0.0 && r.initial.sigma0 < 0.0);
            // SZD2 fails for both (as it does with the paper's own K1..K3).
            assert!(!r.szd.szd2.holds);
        }
    }
}

fn expected_floor(k5: f64, u: f64, sigma_t: f64) -> f64 {
    k5 / (1.0 - 2.0 * u / (sigma_t * sigma_t))
}

#[test]
fn confusion_matrix_tallies_and_rates() {
    use super::validate::Confusion;
    let c = Confusion::tally([
        (true, true),
        (true, false),
        (false, true),
        (false, false),
        (false, false),
    ]);
    assert_eq!(c.total(), 5);
    assert_eq!(c.predicted_unstable_landed_unstable, 2);
    assert!((c.accuracy() - 0.6).abs() < 1e-12);
    assert_eq!(c.precision(), Some(0.5));
    assert_eq!(c.recall(), Some(0.5));
    assert_eq!(Confusion::default().precision(), None);
}

#[test]
fn validation_samples_cover_unstable_regions() {
    let s = setup();
    let nominal = TouchdownState {
        theta: [0.1063, 2.0276, -0.9337, 0.5272],
        theta_dot: [-9.7475, 5.0864, 9.1061, -6.4239],
    };
    let list = validate::samples(&s, &nominal, 300, 7);
    assert_eq!(list.len(), 300);
    assert_eq!(list[0].state, nominal);
    let c = s.constants();
    let beyond_k3 = list.iter().filter(|x| x.state.theta[0] > c.k3).count();
    let szd2_fails = list
        .iter()
        .filter(|x| x.state.sigma(&s.model).abs() > (2.0 * c.v_zd_max(x.state.theta[0])).sqrt())
        .count();
    let rising = list
        .iter()
        .filter(|x| x.state.sigma(&s.model) > 0.1)
        .count();
    assert!(beyond_k3 > 30 && szd2_fails > 100 && rising > 30);
    // Deterministic by seed.
    assert_eq!(
        validate::samples(&s, &nominal, 300, 7)[123].state,
        list[123].state
    );
}
