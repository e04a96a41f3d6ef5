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
    /// The first coordinate held ([`Self::factor_held`]): its row and column are the
    /// identity's, and the loops skip them.
    first: usize,
}

impl<S: Scalar> Ldl4<S> {
    /// Returns `None` if a pivot is not positive and finite (M not SPD, or NaN).
    pub fn factor(m: &Mat4<S>) -> Option<Self> {
        Self::factor_from(m, 0)
    }

    /// The factors of M with its first coordinate held (θ̈1 = 0 or θ̇1 = 0 imposed): row and
    /// column 1 taken as the identity's, so a solve with a zero first right-hand side gives
    /// the other three coordinates of M_bb x_b = b_b. Equal to factoring that matrix, without
    /// the products with its zeros (each exactly 0) or the trivial pivot's division.
    pub fn factor_held(m: &Mat4<S>) -> Option<Self> {
        Self::factor_from(m, 1)
    }

    fn factor_from(m: &Mat4<S>, first: usize) -> Option<Self> {
        let mut l = [[S::ZERO; 4]; 4];
        let mut d = [S::ONE; 4];
        let mut inv_d = [S::ONE; 4];
        for j in first..4 {
            let mut dj = m[j][j];
            for k in first..j {
                dj -= l[j][k] * l[j][k] * d[k];
            }
            if !(dj > S::ZERO && dj.is_finite()) {
                return None;
            }
            d[j] = dj;
            inv_d[j] = S::ONE / dj;
            for i in (j + 1)..4 {
                let mut v = m[i][j];
                for k in first..j {
                    v -= l[i][k] * l[j][k] * d[k];
                }
                l[i][j] = v * inv_d[j];
            }
        }
        Some(Ldl4 { l, inv_d, first })
    }

    /// x with M x = b (for held factors, b's first entry is returned as x's).
    pub fn solve(&self, b: &Vec4<S>) -> Vec4<S> {
        let (l, inv_d, first) = (&self.l, &self.inv_d, self.first);
        let mut x = *b;
        for i in first..4 {
            for k in first..i {
                x[i] -= l[i][k] * x[k];
            }
        }
        for i in first..4 {
            x[i] *= inv_d[i];
        }
        for i in (first..4).rev() {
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
