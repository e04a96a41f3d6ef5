//! The one linear solve the model needs: a 4×4 symmetric positive-definite system.

use super::{Mat4, Scalar, Vec4};

/// LDLᵀ factors of a 4×4 symmetric positive-definite matrix: factor once, solve for many
/// right-hand sides (the plant reuses them when only the joint torques change).
#[derive(Clone, Copy, Debug)]
pub struct Ldl4<S> {
    /// Unit lower-triangular L below the diagonal.
    l: Mat4<S>,
    /// Reciprocals of the pivots D: solves multiply instead of divide.
    inv_d: Vec4<S>,
}

impl<S: Scalar> Ldl4<S> {
    /// Returns `None` if a pivot is not positive and finite (M not SPD, or NaN).
    pub fn factor(m: &Mat4<S>) -> Option<Self> {
        let mut l = [[S::ZERO; 4]; 4];
        let mut d = [S::ZERO; 4];
        let mut inv_d = [S::ZERO; 4];
        for j in 0..4 {
            let mut dj = m[j][j];
            for k in 0..j {
                dj -= l[j][k] * l[j][k] * d[k];
            }
            if !(dj > S::ZERO && dj.is_finite()) {
                return None;
            }
            d[j] = dj;
            inv_d[j] = S::ONE / dj;
            for i in (j + 1)..4 {
                let mut v = m[i][j];
                for k in 0..j {
                    v -= l[i][k] * l[j][k] * d[k];
                }
                l[i][j] = v * inv_d[j];
            }
        }
        Some(Ldl4 { l, inv_d })
    }

    /// x with M x = b.
    pub fn solve(&self, b: &Vec4<S>) -> Vec4<S> {
        let (l, inv_d) = (&self.l, &self.inv_d);
        let mut x = *b;
        for i in 0..4 {
            for k in 0..i {
                x[i] -= l[i][k] * x[k];
            }
        }
        for i in 0..4 {
            x[i] *= inv_d[i];
        }
        for i in (0..4).rev() {
            for k in (i + 1)..4 {
                x[i] -= l[k][i] * x[k];
            }
        }
        x
    }
}

/// Solves `M x = b` for symmetric positive-definite M by LDLᵀ, without forming M⁻¹.
/// Returns `None` if a pivot is not positive and finite.
pub fn solve_spd4<S: Scalar>(m: &Mat4<S>, b: &Vec4<S>) -> Option<Vec4<S>> {
    Ldl4::factor(m).map(|f| f.solve(b))
}

/// M with its first coordinate held (θ̈1 = 0 or θ̇1 = 0 imposed): row and column 1 replaced
/// by the identity's, so solving with a zero first right-hand side gives the other three
/// coordinates of the constrained system M_bb x_b = b_b.
pub fn hold_first<S: Scalar>(m: &Mat4<S>) -> Mat4<S> {
    let mut held = *m;
    for k in 0..4 {
        held[0][k] = S::ZERO;
        held[k][0] = S::ZERO;
    }
    held[0][0] = S::ONE;
    held
}
