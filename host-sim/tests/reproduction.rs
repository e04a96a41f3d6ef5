//! Checks of the claims docs/reproduction.md makes about the paper's numbers.

use brail_firmware::gait::Gait;
use brail_firmware::model::{Configuration, Model, Params};
use brail_host_sim::plant::integrate::rk4;
use brail_host_sim::scenario::{
    TABLE_III_TAKEOFF_THETA as TH15, TABLE_III_TAKEOFF_THETA_DOT as W15,
};

/// While the heel is up the foot obeys σ̇ = −m g x_CM and θ̇1 = (σ − M_1b θ̇_b)/M_11 whatever
/// the heel contact law. Integrating that backward from Table III's 0.15 s row with θ_b(t)
/// from Table II's takeoff polynomials finds when the heel must have left the ground.
#[test]
fn table_iii_takeoff_row_needs_the_heel_up_within_10_ms_of_the_start() {
    let model = Model::new(&Params::<f64>::table_i());
    let gait = Gait::<f64>::table_ii();
    let sigma15 = model.angular_momentum(&Configuration::new(&TH15), &W15);
    let foot = |t: f64, y: &[f64; 2]| -> [f64; 2] {
        let r = gait.takeoff.reference(t);
        let theta = [y[0], r.theta[0], r.theta[1], r.theta[2]];
        let cfg = Configuration::new(&theta);
        let m = model.stance_mass_matrix(&cfg);
        let coupling: f64 = (0..3).map(|j| m[0][j + 1] * r.theta_dot[j]).sum();
        let x_cm = model.center_of_mass(&cfg)[0];
        [(y[1] - coupling) / m[0][0], -model.weight() * x_cm]
    };
    // State (θ1, σ, t), integrated with a negative step.
    let (mut y, h) = ([TH15[0], sigma15, 0.15], -1e-5);
    while y[2] > 0.0 && y[0] > 0.0 {
        y = rk4(&y, h, |s| {
            let d = foot(s[2], &[s[0], s[1]]);
            [d[0], d[1], 1.0]
        });
    }
    let (t_heel_off, sigma_then) = (y[2], y[1]);
    assert!(
        t_heel_off > 0.0 && t_heel_off < 0.010,
        "heel must leave at {t_heel_off}"
    );
    // At rest σ = 0, yet the row needs σ ≈ +0.08 N·m·s about the toe at that instant.
    assert!((sigma_then - 0.077).abs() < 0.01, "σ then {sigma_then}");
    // σ at 0.15 s from the row itself: the paper's row, our model.
    assert!((sigma15 + 0.0363).abs() < 5e-4, "σ(0.15) {sigma15}");
}

/// The rows of Table III are kinematically consistent with Table I: the CM columns follow
/// from each row's angles to a few millimetres (x to < 1 mm; y 2–3 mm low throughout).
#[test]
fn table_iii_cm_columns_follow_from_its_angles() {
    let model = Model::new(&Params::<f64>::table_i());
    let rows = [
        ([0.0, 2.3638, -1.5217, 1.5286], [0.0646, 0.1155]),
        (TH15, [0.0600, 0.1797]),
        ([0.1063, 2.0276, -0.9337, 0.5272], [0.0841, 0.1585]),
    ];
    for (theta, paper) in rows {
        let cm = model.center_of_mass(&Configuration::new(&theta));
        assert!(
            (cm[0] - paper[0]).abs() < 1e-3,
            "{theta:?}: x {} vs {}",
            cm[0],
            paper[0]
        );
        let dy = paper[1] - cm[1];
        assert!(
            dy > 0.0015 && dy < 0.0035,
            "{theta:?}: y {} vs {}",
            cm[1],
            paper[1]
        );
    }
}
