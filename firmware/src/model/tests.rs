//! Model tests against independent computations: a numeric Lagrangian built only from link
//! positions (finite differences), and figures computed by hand from Table I.

use super::*;
use proptest::prelude::*;

fn model() -> Model<f64> {
    Model::new(&Params::table_i())
}

/// Kinetic energy from link CM velocities (central differences of positions) and link
/// angular rates: independent of the A/B coefficients of the model.
fn kinetic_energy_numeric(m: &Model<f64>, theta: &Vec4<f64>, theta_dot: &Vec4<f64>) -> f64 {
    let h = 1e-6;
    let at = |t: f64| {
        let th: Vec4<f64> = core::array::from_fn(|i| theta[i] + theta_dot[i] * t);
        m.kinematics(&Configuration::new(&th)).link_cm
    };
    let (p, n) = (at(h), at(-h));
    let q_dot = Configuration::absolute_rates(theta_dot);
    let mut t = 0.0;
    for (i, link) in m.params.links.iter().enumerate() {
        let vx = (p[i][0] - n[i][0]) / (2.0 * h);
        let vy = (p[i][1] - n[i][1]) / (2.0 * h);
        t += 0.5 * link.mass * (vx * vx + vy * vy) + 0.5 * link.inertia * q_dot[i] * q_dot[i];
    }
    t
}

/// Potential energy Σ m_i g y_CMi from the link positions.
fn potential_energy(m: &Model<f64>, theta: &Vec4<f64>) -> f64 {
    let k = m.kinematics(&Configuration::new(theta));
    let g = m.params.gravity;
    m.params
        .links
        .iter()
        .zip(k.link_cm.iter())
        .map(|(l, p)| l.mass * g * p[1])
        .sum()
}

fn quad(mm: &Mat4<f64>, v: &Vec4<f64>) -> f64 {
    (0..4)
        .map(|r| (0..4).map(|c| v[r] * mm[r][c] * v[c]).sum::<f64>())
        .sum()
}

fn unit(i: usize) -> Vec4<f64> {
    core::array::from_fn(|k| if k == i { 1.0 } else { 0.0 })
}

fn angles() -> impl Strategy<Value = Vec4<f64>> {
    prop::array::uniform4(-3.0f64..3.0)
}

proptest! {
    #[test]
    fn stance_mass_matrix_is_symmetric_positive_definite(theta in angles()) {
        let mm = model().stance_mass_matrix(&Configuration::new(&theta));
        for r in 0..4 {
            for c in 0..4 {
                prop_assert!((mm[r][c] - mm[c][r]).abs() < 1e-15);
            }
        }
        // Sylvester's criterion via the LDLᵀ pivots.
        prop_assert!(linalg::solve_spd4(&mm, &[1.0, 0.0, 0.0, 0.0]).is_some());
    }

    #[test]
    fn stance_mass_matrix_matches_numeric_kinetic_energy(theta in angles()) {
        let m = model();
        let mm = m.stance_mass_matrix(&Configuration::new(&theta));
        for r in 0..4 {
            for c in 0..4 {
                // Polarisation: M_rc = T(e_r + e_c) − T(e_r) − T(e_c) (for r = c: 2 T(e_r)).
                let e: Vec4<f64> = core::array::from_fn(|k| unit(r)[k] + unit(c)[k]);
                let t = |v: &Vec4<f64>| kinetic_energy_numeric(&m, &theta, v);
                let num = if r == c { 2.0 * t(&unit(r)) } else { t(&e) - t(&unit(r)) - t(&unit(c)) };
                prop_assert!((mm[r][c] - num).abs() < 1e-8, "M[{r}][{c}] = {} vs {num}", mm[r][c]);
            }
        }
    }

    #[test]
    fn bias_matches_numeric_lagrangian(theta in angles(), theta_dot in prop::array::uniform4(-20.0f64..20.0)) {
        // With θ̈ = 0, the Euler–Lagrange left side is (dM/dt) θ̇ − ∂T/∂θ + ∂V/∂θ.
        let m = model();
        let h = 1e-6;
        let shifted = |dir: &Vec4<f64>, s: f64| -> Vec4<f64> { core::array::from_fn(|i| theta[i] + dir[i] * s) };
        let mass_at = |th: &Vec4<f64>| m.stance_mass_matrix(&Configuration::new(th));
        let (mp, mn) = (mass_at(&shifted(&theta_dot, h)), mass_at(&shifted(&theta_dot, -h)));
        let dyn_ = m.stance_dynamics(&Configuration::new(&theta), &theta_dot);
        for i in 0..4 {
            let dm_dt: f64 = (0..4).map(|c| (mp[i][c] - mn[i][c]) / (2.0 * h) * theta_dot[c]).sum();
            let (ip, in_) = (shifted(&unit(i), h), shifted(&unit(i), -h));
            let dt_dq = (quad(&mass_at(&ip), &theta_dot) - quad(&mass_at(&in_), &theta_dot)) / (4.0 * h);
            let dv_dq = (potential_energy(&m, &ip) - potential_energy(&m, &in_)) / (2.0 * h);
            let want_v = dm_dt - dt_dq;
            prop_assert!((dyn_.coriolis[i] - want_v).abs() < 1e-6 * (1.0 + want_v.abs()), "V_s[{i}] {} vs {want_v}", dyn_.coriolis[i]);
            prop_assert!((dyn_.gravity[i] - dv_dq).abs() < 1e-7, "G_s[{i}] {} vs {dv_dq}", dyn_.gravity[i]);
        }
    }

    #[test]
    fn flight_mass_matrix_is_eq_12(theta in angles()) {
        let m = model();
        let cfg = Configuration::new(&theta);
        let (ms, mf) = (m.stance_mass_matrix(&cfg), m.flight_mass_matrix(&cfg));
        let j = m.cm_jacobian(&cfg);
        for r in 0..4 {
            for c in 0..4 {
                let want = ms[r][c] - m.mass * (j[0][r] * j[0][c] + j[1][r] * j[1][c]);
                prop_assert!((mf[r][c] - want).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn cm_jacobian_matches_finite_differences(theta in angles()) {
        let m = model();
        let j = m.cm_jacobian(&Configuration::new(&theta));
        let h = 1e-6;
        for c in 0..4 {
            let at = |s: f64| m.center_of_mass(&Configuration::new(&core::array::from_fn(|i| theta[i] + unit(c)[i] * s)));
            let (p, n) = (at(h), at(-h));
            for r in 0..2 {
                prop_assert!((j[r][c] - (p[r] - n[r]) / (2.0 * h)).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn cm_acceleration_affine_is_cm_acceleration(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0), a in prop::array::uniform4(-500.0f64..500.0)) {
        let m = model();
        let cfg = Configuration::new(&theta);
        let want = m.cm_acceleration(&cfg, &w, &a);
        let (v, jac) = m.cm_acceleration_affine(&cfg, &w);
        for r in 0..2 {
            let got = v[r] + (0..4).map(|c| jac[r][c] * a[c]).sum::<f64>();
            prop_assert!((got - want[r]).abs() < 1e-9 * (1.0 + want[r].abs()), "{got} vs {}", want[r]);
        }
    }

    #[test]
    fn the_turned_shape_has_the_vertical_cm_velocity_of_the_configuration(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0)) {
        let m = model();
        let shape = Configuration::of_shape(&[theta[1], theta[2], theta[3]]);
        let v0 = m.shape_cm_velocity(&shape, &[w[1], w[2], w[3]]);
        let v0_jacobian = m.cm_velocity(&shape, &[0.0, w[1], w[2], w[3]]);
        for k in 0..2 {
            prop_assert!((v0[k] - v0_jacobian[k]).abs() < 1e-12 * (1.0 + v0[k].abs()));
        }
        let r0 = m.center_of_mass(&shape);
        let got = Model::turned_cm_velocity_y(r0, v0, theta[0], w[0]);
        let want = m.cm_velocity(&Configuration::new(&theta), &w)[1];
        prop_assert!((got - want).abs() < 1e-12 * (1.0 + want.abs()), "{got} vs {want}");
    }

    #[test]
    fn the_turned_shape_has_the_cm_of_the_configuration(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0)) {
        let m = model();
        let shape = Configuration::of_shape(&[theta[1], theta[2], theta[3]]);
        let r0 = m.center_of_mass(&shape);
        let v0 = m.shape_cm_velocity(&shape, &[w[1], w[2], w[3]]);
        let (r, v) = Model::turned_cm(r0, v0, theta[0], w[0]);
        let cfg = Configuration::new(&theta);
        let (r_want, v_want) = (m.center_of_mass(&cfg), m.cm_velocity(&cfg, &w));
        for k in 0..2 {
            prop_assert!((r[k] - r_want[k]).abs() < 1e-12, "r {k}: {} vs {}", r[k], r_want[k]);
            prop_assert!((v[k] - v_want[k]).abs() < 1e-12 * (1.0 + v_want[k].abs()), "v {k}: {} vs {}", v[k], v_want[k]);
        }
    }

    #[test]
    fn sigma_is_first_row_of_mass_matrix(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0)) {
        let m = model();
        let cfg = Configuration::new(&theta);
        let ms = m.stance_mass_matrix(&cfg);
        let want: f64 = (0..4).map(|c| ms[0][c] * w[c]).sum();
        prop_assert!((m.angular_momentum(&cfg, &w) - want).abs() < 1e-12);
    }

    #[test]
    fn the_flat_foot_impact_adds_a_pushing_heel_impulse(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0), v in prop::array::uniform2(-2.0f64..2.0)) {
        // M_s θ̇⁺ = p + (Λ, 0, 0, 0) with θ̇1⁺ = 0: the shape rows keep p, and from the toe-only
        // impact M_s (θ̇⁺ − θ̇_t) = Λ e1, so Λ = −θ̇_t,1 / (M_s⁻¹)_11, positive when the toe
        // impulse alone would drive the heel down. Adding a constraint only takes energy.
        let m = model();
        let cfg = Configuration::new(&theta);
        let ms = m.stance_mass_matrix(&cfg);
        let p = m.pre_impact_momentum(&cfg, &w, v);
        let toe = m.impact(&cfg, &w, v).unwrap();
        let flat = m.flat_foot_impact(&cfg, &w, v).unwrap();
        prop_assert_eq!(flat.theta_dot[0], 0.0);
        for r in 1..4 {
            let row: f64 = (0..4).map(|c| ms[r][c] * flat.theta_dot[c]).sum();
            prop_assert!((row - p[r]).abs() < 1e-9 * (1.0 + p[r].abs()), "row {r}: {row} vs {}", p[r]);
        }
        let inv11 = linalg::solve_spd4(&ms, &unit(0)).unwrap()[0];
        let lambda = -toe.theta_dot[0] / inv11;
        prop_assert!((flat.sigma - p[0] - lambda).abs() < 1e-8 * (1.0 + lambda.abs()), "{} vs {}", flat.sigma - p[0], lambda);
        if toe.theta_dot[0] < 0.0 {
            prop_assert!(lambda > 0.0);
        }
        prop_assert!(quad(&ms, &flat.theta_dot) <= quad(&ms, &toe.theta_dot) * (1.0 + 1e-12) + 1e-12);
    }

    #[test]
    fn impact_preserves_angular_momentum_about_the_toe(theta in angles(), w in prop::array::uniform4(-20.0f64..20.0), v in prop::array::uniform2(-2.0f64..2.0)) {
        // Angular momentum about the toe point before impact: spin about the CM plus the
        // moment of the CM momentum, computed from its definition.
        let m = model();
        let cfg = Configuration::new(&theta);
        let mf = m.flight_mass_matrix(&cfg);
        let spin: f64 = (0..4).map(|c| mf[0][c] * w[c]).sum();
        let r = m.center_of_mass(&cfg);
        let before = spin + m.mass * (r[0] * v[1] - r[1] * v[0]);
        let after = m.impact(&cfg, &w, v).unwrap();
        prop_assert!((after.sigma - before).abs() < 1e-10);
        prop_assert!((m.angular_momentum(&cfg, &after.theta_dot) - before).abs() < 1e-9);
    }
}

#[test]
fn standing_posture_matches_hand_computation_from_table_i() {
    // Figures computed independently from Table I (foot CM 0.085 m from the toe).
    let m = model();
    let th = [0.0, 2.3638, -1.5217, 1.5286];
    let k = m.kinematics(&Configuration::new(&th));
    assert!(
        (k.cm[0] - 0.06502).abs() < 5e-5 && (k.cm[1] - 0.11306).abs() < 5e-5,
        "{:?}",
        k.cm
    );
    // The hip stands above the ankle at rest.
    assert!(
        (k.joints[3][0] - 0.12).abs() < 1e-3 && (k.joints[3][1] - 0.15).abs() < 1e-3,
        "{:?}",
        k.joints[3]
    );
    let lc = m.landing_constants([2.3638, -1.5217, 1.5286]);
    assert!((lc.k1 - 26.1651).abs() < 1e-3, "K1 {}", lc.k1);
    assert!((lc.k2 - 1.7530).abs() < 1e-3, "K2 {}", lc.k2);
    assert!((lc.k3 - 0.5216).abs() < 1e-3, "K3 {}", lc.k3);
    assert_eq!(lc.x_cm0, k.cm[0]);
}

#[test]
fn ankle_contact_only_pushes() {
    let m = model();
    assert_eq!(m.ankle_contact_torque(0.01, -1.0, -0.1), 0.0);
    assert!((m.ankle_contact_torque(-1e-4, 0.0, 0.0) - 4.0).abs() < 1e-12);
    // A heel leaving the ground fast: the damper would pull; the ground cannot.
    assert_eq!(m.ankle_contact_torque(-1e-5, 5.0, 0.2), 0.0);
}

#[test]
fn f32_model_agrees_with_f64() {
    let m64 = model();
    let m32 = Model::<f32>::new(&Params::table_i());
    let th = [0.1063, 2.0276, -0.9337, 0.5272];
    let w = [-9.7475, 5.0864, 9.1061, -6.4239];
    let d64 = m64.stance_dynamics(&Configuration::new(&th), &w);
    let d32 = m32.stance_dynamics(
        &Configuration::new(&th.map(|v| v as f32)),
        &w.map(|v| v as f32),
    );
    // The f32 model's sin/cos are fixed point, within 2e-5 (trig.rs): M's entries, sums of
    // inertia coefficients (≲ 0.05 kg·m²) times cosines, within 2e-6 (7.6e-7 measured).
    for r in 0..4 {
        let b64 = d64.bias()[r];
        assert!((d32.bias()[r] as f64 - b64).abs() < 1e-5 * (1.0 + b64.abs()));
        for c in 0..4 {
            assert!((d32.mass[r][c] as f64 - d64.mass[r][c]).abs() < 2e-6);
        }
    }
}

/// `row` equals `full` up to the order of f32 additions: within 8 ulp of the row's largest
/// entry (the sums have at most 16 terms, all of that size or smaller).
fn rows_agree(row: &Vec4<f32>, full: &Vec4<f32>) -> Result<(), TestCaseError> {
    let scale = full.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    for k in 0..4 {
        prop_assert!(
            (row[k] - full[k]).abs() <= 8.0 * f32::EPSILON * scale,
            "{:?} vs {:?}",
            row,
            full
        );
    }
    Ok(())
}

proptest! {
    /// The observer's shortcuts: the shape configuration is the full computation's bit for
    /// bit, the first mass rows are its within the order of the additions (f32, as on the
    /// chips; rotors on, which must not touch row 1).
    #[test]
    fn first_mass_rows_and_shape_configuration_equal_the_full_ones(
        t2 in 1.8f32..3.2, t3 in -2.8f32..-0.5, t4 in 0.2f32..1.3, rotor in 0.0f32..0.01,
    ) {
        let mut p = Params::<f32>::table_i();
        p.rotor_inertia = [rotor; 3];
        let m = Model::new(&p);
        let shape = Configuration::of_shape(&[t2, t3, t4]);
        let full = Configuration::new(&[0.0, t2, t3, t4]);
        prop_assert_eq!(shape.sin_q, full.sin_q);
        prop_assert_eq!(shape.cos_q, full.cos_q);
        let (ms, mf) = m.first_mass_rows(&shape);
        rows_agree(&ms, &m.stance_mass_matrix(&full)[0])?;
        rows_agree(&mf, &m.flight_mass_matrix(&full)[0])?;
        prop_assert_eq!(m.stance_first_row(&shape), ms);
        prop_assert_eq!(m.flight_first_row(&shape), mf);
    }

    /// At any θ1 too (the observer's flight start takes row 1 of M_f from it).
    #[test]
    fn first_mass_rows_equal_the_full_ones_at_any_theta1(theta in angles()) {
        let m = Model::<f32>::new(&Params::table_i());
        let cfg = Configuration::new(&theta.map(|v| v as f32));
        let (ms, mf) = m.first_mass_rows(&cfg);
        rows_agree(&ms, &m.stance_mass_matrix(&cfg)[0])?;
        rows_agree(&mf, &m.flight_mass_matrix(&cfg)[0])?;
    }

    /// The shape's configuration turned by θ1 is the direct one within the fixed-point sin/cos
    /// error (2e-5 each, trig.rs), and keeps θ as given.
    #[test]
    fn a_shape_turned_by_the_foot_angle_is_the_direct_configuration(
        t1 in -0.5f32..0.5, t2 in 1.8f32..3.2, t3 in -2.8f32..-0.5, t4 in 0.2f32..1.3,
    ) {
        let direct = Configuration::new(&[t1, t2, t3, t4]);
        let turned = Configuration::of_shape(&[t2, t3, t4]).with_foot(t1);
        prop_assert_eq!(turned.theta, direct.theta);
        for i in 0..4 {
            prop_assert!((turned.sin_q[i] - direct.sin_q[i]).abs() < 5e-5);
            prop_assert!((turned.cos_q[i] - direct.cos_q[i]).abs() < 5e-5);
        }
    }

    /// The held factors solve like the factors of M with row and column 1 made the identity's,
    /// bit for bit (f32), on M_s of any posture.
    #[test]
    fn held_factors_solve_the_held_matrix(
        t2 in 1.8f32..3.2, t3 in -2.8f32..-0.5, t4 in 0.2f32..1.3,
        b in prop::array::uniform3(-50.0f32..50.0),
    ) {
        let m = Model::new(&Params::<f32>::table_i());
        let ms = m.stance_mass_matrix(&Configuration::of_shape(&[t2, t3, t4]));
        let mut held = ms;
        for k in 0..4 {
            held[0][k] = 0.0;
            held[k][0] = 0.0;
        }
        held[0][0] = 1.0;
        let rhs = [0.0, b[0], b[1], b[2]];
        let want = linalg::solve_spd4(&held, &rhs).unwrap();
        prop_assert_eq!(linalg::Ldl4::factor_held(&ms).unwrap().solve(&rhs), want);
    }

    /// Held factors extended to the whole M (the first coordinate's pivot last) solve M x = b
    /// as its factors in the natural order do, within rounding (f64, M_s and M_f of any
    /// posture; the pivots' order is all that differs), and their held solves are unchanged.
    #[test]
    fn extended_held_factors_solve_the_whole_matrix(
        t1 in -0.5f64..0.5, t2 in 1.8f64..3.2, t3 in -2.8f64..-0.5, t4 in 0.2f64..1.3,
        b in prop::array::uniform4(-50.0f64..50.0),
    ) {
        let m = Model::new(&Params::<f64>::table_i());
        let cfg = Configuration::new(&[t1, t2, t3, t4]);
        for mm in [m.stance_mass_matrix(&cfg), m.flight_mass_matrix(&cfg)] {
            let held = linalg::Ldl4::factor_held(&mm).unwrap();
            let extended = held.extend_held(&mm).unwrap();
            let natural = linalg::Ldl4::factor(&mm).unwrap().solve(&b);
            let x = extended.solve(&b);
            for i in 0..4 {
                let scale = natural[i].abs().max(1.0);
                prop_assert!((x[i] - natural[i]).abs() < 1e-9 * scale, "{i}: {x:?} {natural:?}");
            }
            let held_rhs = [0.0, b[1], b[2], b[3]];
            prop_assert_eq!(held.solve(&held_rhs), linalg::Ldl4::factor_held(&mm).unwrap().solve(&held_rhs));
            // Residual of the extended solve itself.
            for r in 0..4 {
                let mut res = -b[r];
                for c in 0..4 {
                    res += mm[r][c] * x[c];
                }
                prop_assert!(res.abs() < 1e-9 * 50.0, "residual {res}");
            }
        }
    }

    /// The mass matrices' in-place Tᵀ D T is the two-step one's, bit for bit (f32), whatever `out` held.
    #[test]
    fn streamed_congruence_equals_the_two_step_one(
        t1 in -0.5f32..0.5, t2 in 1.8f32..3.2, t3 in -2.8f32..-0.5, t4 in 0.2f32..1.3,
    ) {
        let m = Model::new(&Params::<f32>::table_i());
        let cfg = Configuration::new(&[t1, t2, t3, t4]);
        for a in [&m.a_stance, &m.a_flight] {
            let two_step = super::congruence_t(&Model::inertia_absolute(a, &cfg));
            let mut in_place = [[f32::NAN; 4]; 4];
            Model::congruence_of_inertia(a, &cfg, &mut in_place);
            prop_assert_eq!(in_place, two_step);
        }
    }
}

#[test]
fn the_compile_time_f32_table_i_is_the_converted_one() {
    assert_eq!(Params::table_i_f32(), Params::<f32>::table_i());
    // K1 (k1_ref) is computed in the scalar itself; the tables agree with the f64 ones.
    let converted = Params::<f64>::table_i().convert::<f32>();
    assert_eq!(Params::table_i_f32().links, converted.links);
    let k1 = (Params::table_i_f32().contact.k1_ref - converted.contact.k1_ref).abs();
    assert!(k1 < 1e-5 * converted.contact.k1_ref, "{k1}");
}
