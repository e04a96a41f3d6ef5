//! The one linear solve the model needs: a 4×4 symmetric positive-definite system.

use super::{Mat4, Scalar, Vec4};

/// LDLᵀ factors of a 4×4 symmetric positive-definite matrix: factor once, solve for many
/// right-hand sides (the plant reuses them when only the joint torques change).
#[derive(Clone, Copy, Debug)]
pub struct Ldl4<S> {
    /// Unit lower-triangular L below the diagonal. Held factors keep the pivots D of
    /// coordinates 1..3 in row 0, which they do not use, for [`Self::extend_held`].
    l: Mat4<S>,
    /// Reciprocals of the pivots D: solves multiply instead of divide.
    inv_d: Vec4<S>,
    order: Order,
}

/// The coordinates' order in the factors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Order {
    /// 0, 1, 2, 3.
    Natural,
    /// The first coordinate held ([`Self::factor_held`]): its row and column are the
    /// identity's, and the loops skip them.
    Held,
    /// 1, 2, 3, then 0 ([`Self::extend_held`]): the held factors are the leading ones, and
    /// row 0 of L holds the first coordinate's row.
    FirstLast,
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
        let order = if first == 0 {
            Order::Natural
        } else {
            l[0] = d;
            Order::Held
        };
        Some(Ldl4 { l, inv_d, order })
    }

    /// The factors of the whole M from held ones ([`Self::factor_held`] of the same M): the
    /// first coordinate's pivot is taken last, so the held factors are the leading ones and
    /// only its row is left to make (a held heel that lifts: its reduced system first, then
    /// the full one, for one row's work instead of a second factorisation). The same
    /// solution as [`Self::factor`]'s up to rounding (the pivots' order differs). Held
    /// factors only: other factors are returned as they are.
    pub fn extend_held(&self, m: &Mat4<S>) -> Option<Self> {
        if self.order != Order::Held {
            return Some(*self);
        }
        let mut l = self.l;
        let mut inv_d = self.inv_d;
        let d = self.l[0];
        let mut row = [S::ZERO; 4];
        let mut d0 = m[0][0];
        for j in 1..4 {
            let mut v = m[0][j];
            for k in 1..j {
                v -= row[k] * l[j][k] * d[k];
            }
            row[j] = v * inv_d[j];
            d0 -= row[j] * row[j] * d[j];
        }
        if !(d0 > S::ZERO && d0.is_finite()) {
            return None;
        }
        inv_d[0] = S::ONE / d0;
        l[0] = row;
        Some(Ldl4 {
            l,
            inv_d,
            order: Order::FirstLast,
        })
    }

    /// x with M x = b (for held factors, b's first entry is returned as x's).
    pub fn solve(&self, b: &Vec4<S>) -> Vec4<S> {
        let first = match self.order {
            Order::Natural => 0,
            Order::Held => 1,
            Order::FirstLast => return self.solve_first_last(b),
        };
        let (l, inv_d) = (&self.l, &self.inv_d);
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

    /// [`Self::solve`] with the pivots in the order 1, 2, 3, 0: the held factors' forward
    /// and back substitutions, with the first coordinate's row (L's row 0) after the forward
    /// one and before the back one.
    fn solve_first_last(&self, b: &Vec4<S>) -> Vec4<S> {
        let (l, inv_d) = (&self.l, &self.inv_d);
        let mut x = *b;
        for i in 1..4 {
            for k in 1..i {
                x[i] -= l[i][k] * x[k];
            }
        }
        for k in 1..4 {
            x[0] -= l[0][k] * x[k];
        }
        for i in 0..4 {
            x[i] *= inv_d[i];
        }
        for i in (1..4).rev() {
            for k in (i + 1)..4 {
                x[i] -= l[k][i] * x[k];
            }
            x[i] -= l[0][i] * x[0];
        }
        x
    }
}

/// Solves `M x = b` for symmetric positive-definite M by LDLᵀ, without forming M⁻¹.
/// Returns `None` if a pivot is not positive and finite.
pub fn solve_spd4<S: Scalar>(m: &Mat4<S>, b: &Vec4<S>) -> Option<Vec4<S>> {
    Ldl4::factor(m).map(|f| f.solve(b))
}
