//! Robot and ground parameters: a value, so the plant can be given a robot that differs
//! from the one the firmware believes in.

use super::Scalar;

/// Standard gravity, m/s². The paper uses `g` without a value; 9.81 is what its
/// K2 = m·g·|r_CM0| of eq. (30) is consistent with (docs/reproduction.md).
pub const STANDARD_GRAVITY: f64 = 9.81;

/// One link of the sagittal-plane chain toe → ankle → knee → hip → torso end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link<S> {
    /// d_i, m (Table I).
    pub length: S,
    /// m_i, kg (Table I; links 1–3 are the sum of both legs).
    pub mass: S,
    /// Distance of the link CM from the link's proximal end (the end nearer the toe
    /// along the chain), m (Table I "CM"; the reading is argued in docs/model.md).
    pub com: S,
    /// Moment of inertia about the link CM, kg·m² (Table I).
    pub inertia: S,
}

/// How the ankle–ground damper is written (docs/model.md §Contact).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DampingForm {
    /// τ1 = −K4·θ1 − K5·σ, eq. (32), with the full angular momentum σ.
    Momentum,
    /// τ1 = −k·d1²·θ1 − D·d1²·θ̇1, eq. (7), with D·d1² = K5/K1 (the identity under (32)).
    AnkleVelocity,
}

/// Ankle–ground spring–damper, assumption C3 and eqs. (7)/(32).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnkleContact<S> {
    /// K4 = k·d1², N·m (Section VI-A: 40000).
    pub k4: S,
    /// K5 = D·d1²·K1, s⁻¹ (Section VI-A: 800).
    pub k5: S,
    /// K1 used to turn K5 into D·d1² for [`DampingForm::AnkleVelocity`], kg⁻¹·m⁻²;
    /// eq. (30) at the standing posture of the model (set by [`Params::table_i`]).
    pub k1_ref: S,
    pub form: DampingForm,
}

/// Everything the model needs to know about the robot and the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params<S> {
    /// Foot, shank, thigh, torso (Table I rows 1–4).
    pub links: [Link<S>; 4],
    /// g, m/s².
    pub gravity: S,
    pub contact: AnkleContact<S>,
    /// Reflected rotor inertia of the actuators of θ2, θ3, θ4 (both servos of a joint),
    /// kg·m²: J_rotor·N² of the gearmotors, which rotate with the relative joint angle and so
    /// add to the diagonal of M_s and M_f. Not in the paper's model (Table I): zero by default
    /// (docs/firmware.md §SIL discusses the RX-64's 200:1 gearbox).
    pub rotor_inertia: [S; 3],
}

/// Table I of the paper, one row per link: (d_i, m_i, CM, I_i).
pub const TABLE_I: [(f64, f64, f64, f64); 4] = [
    (0.12, 0.32, 0.085, 4.56e-5),
    (0.1, 0.13, 0.05, 4.6e-5),
    (0.107, 0.61, 0.0535, 3.65e-4),
    (0.19, 0.31, 0.17, 2.88e-4),
];

/// Ankle–ground stiffness K4, N·m (Section VI-A).
pub const PAPER_K4: f64 = 40000.0;
/// Ankle–ground damping K5, s⁻¹ (Section VI-A).
pub const PAPER_K5: f64 = 800.0;
/// Reflected gearbox inertia per joint, kg·m², of the robot as built: an RX-64 is a 200:1
/// gearmotor (ROBOTIS RX-64 manual, gear reduction ratio), and a coreless motor rotor of order
/// 1e-7 kg·m² reflects as J·200² ≈ 4e-3 kg·m² — an order-of-magnitude estimate, not a
/// datasheet figure (docs/firmware.md §8: the default gait lands for 0.002–0.008 and does not
/// land at 0, the paper's model).
pub const GEARED_ROTOR_INERTIA: f64 = 0.004;

/// The standing posture θ_b = θ_bl^d, rad (Section VI-A initial posture; Table II touchdown).
pub const STANDING_POSTURE: [f64; 3] = [2.3638, -1.5217, 1.5286];

/// `TABLE_I`, g, K4, K5 and the standing posture in `f32`, converted at compile time (`as`
/// rounds to nearest, as `Scalar::from_f64` does): the chips hold no f64 tables and convert
/// nothing at start-up (`Params::table_i_f32`).
const TABLE_I_F32: [Link<f32>; 4] = {
    let mut out = [Link {
        length: 0.0,
        mass: 0.0,
        com: 0.0,
        inertia: 0.0,
    }; 4];
    let mut i = 0;
    while i < 4 {
        let (d, m, c, inertia) = TABLE_I[i];
        out[i] = Link {
            length: d as f32,
            mass: m as f32,
            com: c as f32,
            inertia: inertia as f32,
        };
        i += 1;
    }
    out
};
pub const STANDING_POSTURE_F32: [f32; 3] = [
    STANDING_POSTURE[0] as f32,
    STANDING_POSTURE[1] as f32,
    STANDING_POSTURE[2] as f32,
];

impl<S: Scalar> Params<S> {
    /// Table I, K4 = 40000 N·m, K5 = 800 s⁻¹, g = 9.81, damping as in eq. (32).
    pub fn table_i() -> Self {
        let links = TABLE_I.map(|(d, m, c, i)| Link {
            length: S::from_f64(d),
            mass: S::from_f64(m),
            com: S::from_f64(c),
            inertia: S::from_f64(i),
        });
        let constants = [STANDARD_GRAVITY, PAPER_K4, PAPER_K5].map(S::from_f64);
        Self::from_table(links, constants, &STANDING_POSTURE.map(S::from_f64))
    }

    /// The parameters from Table I's links, [g, K4, K5] and the standing posture.
    fn from_table(links: [Link<S>; 4], [gravity, k4, k5]: [S; 3], posture: &[S; 3]) -> Self {
        let mut p = Params {
            links,
            gravity,
            contact: AnkleContact {
                k4,
                k5,
                k1_ref: S::ONE,
                form: DampingForm::Momentum,
            },
            rotor_inertia: [S::ZERO; 3],
        };
        p.set_contact_reference(posture);
        p
    }

    /// The robot as built: Table I plus [`GEARED_ROTOR_INERTIA`] at every joint (the model
    /// the board images run, and the host's default firmware runs).
    pub fn as_built() -> Self {
        let mut p = Self::table_i();
        p.rotor_inertia = [S::from_f64(GEARED_ROTOR_INERTIA); 3];
        p
    }

    /// Table I read with the foot CM 0.085 m from the ankle instead of from the toe: the
    /// reading the paper's K1, K2 and Table IV momenta agree with (docs/reproduction.md).
    pub fn table_i_foot_cm_from_ankle() -> Self {
        let mut p = Self::table_i();
        let foot = &mut p.links[0];
        foot.com = foot.length - foot.com;
        p.update_contact_reference();
        p
    }

    /// Recomputes `contact.k1_ref` (K1 of eq. (30) at the standing posture) after the links
    /// changed.
    pub fn update_contact_reference(&mut self) {
        self.set_contact_reference(&STANDING_POSTURE.map(S::from_f64));
    }

    fn set_contact_reference(&mut self, posture: &[S; 3]) {
        self.contact.k1_ref = super::Model::new(self).landing_constants(*posture).k1;
    }

    /// The same parameters in another scalar (the plant's `f64` → the firmware's `f32`).
    pub fn convert<T: Scalar>(&self) -> Params<T> {
        let c = |v: S| T::from_f64(v.to_f64());
        Params {
            links: self.links.map(|l| Link {
                length: c(l.length),
                mass: c(l.mass),
                com: c(l.com),
                inertia: c(l.inertia),
            }),
            gravity: c(self.gravity),
            contact: AnkleContact {
                k4: c(self.contact.k4),
                k5: c(self.contact.k5),
                k1_ref: c(self.contact.k1_ref),
                form: self.contact.form,
            },
            rotor_inertia: self.rotor_inertia.map(c),
        }
    }

    /// Total mass m, kg.
    pub fn total_mass(&self) -> S {
        self.links.iter().fold(S::ZERO, |acc, l| acc + l.mass)
    }
}

/// [`Params::as_built`]'s inputs in `f32`, converted at compile time: Table I's links,
/// [g, K4, K5], the standing posture and the geared rotor inertia.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamsTable {
    pub links: [Link<f32>; 4],
    pub constants: [f32; 3],
    pub posture: [f32; 3],
    pub rotor_inertia: f32,
}

/// The robot as built ([`Params::as_built`]) as a table (the board images').
pub const AS_BUILT_F32: ParamsTable = ParamsTable {
    links: TABLE_I_F32,
    constants: [STANDARD_GRAVITY as f32, PAPER_K4 as f32, PAPER_K5 as f32],
    posture: STANDING_POSTURE_F32,
    rotor_inertia: GEARED_ROTOR_INERTIA as f32,
};

impl Params<f32> {
    /// [`Params::table_i`] in `f32` from the compile-time tables (equal to it bit for bit,
    /// `model::tests`).
    pub fn table_i_f32() -> Self {
        let t = &AS_BUILT_F32;
        Self::from_table(t.links, t.constants, &t.posture)
    }

    /// The parameters of a table ([`AS_BUILT_F32`]: [`Params::as_built`] bit for bit).
    pub fn from_f32_table(t: &ParamsTable) -> Self {
        let mut p = Self::from_table(t.links, t.constants, &t.posture);
        p.rotor_inertia = [t.rotor_inertia; 3];
        p
    }

    /// [`Params::as_built`] from the compile-time tables.
    pub fn as_built_f32() -> Self {
        Self::from_f32_table(&AS_BUILT_F32)
    }
}
