//! Forward-mode dual numbers: the exact derivatives of the right-hand side's smooth pieces for
//! the analytic Jacobians of [`crate::jacobian`].
//!
//! A [`Dual<N>`] carries a value and its gradient over `N` inputs. The formulas that both the
//! right-hand side and the Jacobian evaluate (the body and mount kinematics, the traction force
//! laws) are written once, generic over [`Real`], which `f64` and `Dual<N>` implement: with `f64`
//! they compile to the arithmetic they had before, with `Dual<N>` they give the value and its
//! exact derivatives. Non-smooth functions (`abs`, `max`, `clamp`, `signum`) take the derivative
//! of the branch the value selects: a one-sided derivative at a kink, never an average.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use nalgebra::{Matrix3, Vector3};
use num_traits::{One, Zero};

/// The scalar of the formulas shared by the right-hand side and its Jacobian: `f64`, or a
/// [`Dual`] number.
pub(crate) trait Real:
    nalgebra::Scalar
    + Copy
    + Zero
    + One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant.
    fn cst(x: f64) -> Self;
    /// `m v`. Written out for dual numbers (nalgebra's generic product multiplies by its `α = 1`
    /// and `β = 0`, full dual products there); nalgebra's for `f64`.
    #[inline(always)]
    fn mat_vec(m: &Matrix3<Self>, v: &Vector3<Self>) -> Vector3<Self> {
        Vector3::new(
            m[(0, 0)] * v.x + m[(0, 1)] * v.y + m[(0, 2)] * v.z,
            m[(1, 0)] * v.x + m[(1, 1)] * v.y + m[(1, 2)] * v.z,
            m[(2, 0)] * v.x + m[(2, 1)] * v.y + m[(2, 2)] * v.z,
        )
    }
    /// `m a` for a constant `a` (as [`Real::mat_vec`]).
    #[inline(always)]
    fn mat_vec_const(m: &Matrix3<Self>, a: &Vector3<f64>) -> Vector3<Self> {
        Vector3::new(
            m[(0, 0)] * a.x + m[(0, 1)] * a.y + m[(0, 2)] * a.z,
            m[(1, 0)] * a.x + m[(1, 1)] * a.y + m[(1, 2)] * a.z,
            m[(2, 0)] * a.x + m[(2, 1)] * a.y + m[(2, 2)] * a.z,
        )
    }
    /// `mᵀ v` (as [`Real::mat_vec`]).
    #[inline(always)]
    fn mat_t_vec(m: &Matrix3<Self>, v: &Vector3<Self>) -> Vector3<Self> {
        Vector3::new(
            m[(0, 0)] * v.x + m[(1, 0)] * v.y + m[(2, 0)] * v.z,
            m[(0, 1)] * v.x + m[(1, 1)] * v.y + m[(2, 1)] * v.z,
            m[(0, 2)] * v.x + m[(1, 2)] * v.y + m[(2, 2)] * v.z,
        )
    }
    /// `mᵀ diag(d) m` (as [`Real::mat_vec`]).
    #[inline(always)]
    fn congruence(m: &Matrix3<Self>, d: &Vector3<f64>) -> Matrix3<Self> {
        Matrix3::from_fn(|k, l| {
            m[(0, k)] * m[(0, l)] * d.x + m[(1, k)] * m[(1, l)] * d.y + m[(2, k)] * m[(2, l)] * d.z
        })
    }
    /// `diag(d) v`.
    #[inline(always)]
    fn diag_vec(d: &Vector3<f64>, v: &Vector3<Self>) -> Vector3<Self> {
        Vector3::new(v.x * d.x, v.y * d.y, v.z * d.z)
    }
    /// The value (the `f64` itself, or the dual number's value).
    fn val(self) -> f64;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// `|x|` (derivative `sign x`; `+1` at 0).
    fn abs(self) -> Self;
    /// `atan x`.
    fn atan(self) -> Self;
    /// `atan2(self, x)`.
    fn atan2(self, x: Self) -> Self;
    /// `sin x`.
    fn sin(self) -> Self;
    /// `tanh x`.
    fn tanh(self) -> Self;
    /// `hypot(self, y)`.
    fn hypot(self, y: Self) -> Self;
    /// The larger of the two by value (the first on a tie, as `f64::max`).
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if other.val() > self.val() {
            other
        } else {
            self
        }
    }
    /// The smaller of the two by value (the first on a tie, as `f64::min`).
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        if other.val() < self.val() {
            other
        } else {
            self
        }
    }
    /// `x` clamped to `[lo, hi]` by value, the bounds themselves of this scalar (`f64::clamp`
    /// for `f64`; `lo ≤ hi`).
    #[inline(always)]
    fn clamp_by(self, lo: Self, hi: Self) -> Self {
        if self.val() < lo.val() {
            lo
        } else if self.val() > hi.val() {
            hi
        } else {
            self
        }
    }
    /// `x` clamped to `[lo, hi]` by value (a bound is constant: derivative zero beyond it).
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        if self.val() < lo {
            Self::cst(lo)
        } else if self.val() > hi {
            Self::cst(hi)
        } else {
            self
        }
    }
}

impl Real for f64 {
    #[inline(always)]
    fn cst(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn mat_vec(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        m * v
    }
    #[inline(always)]
    fn mat_vec_const(m: &Matrix3<f64>, a: &Vector3<f64>) -> Vector3<f64> {
        m * a
    }
    #[inline(always)]
    fn mat_t_vec(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        m.transpose() * v
    }
    #[inline(always)]
    fn congruence(m: &Matrix3<f64>, d: &Vector3<f64>) -> Matrix3<f64> {
        m.transpose() * Matrix3::from_diagonal(d) * m
    }
    #[inline(always)]
    fn diag_vec(d: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
        Matrix3::from_diagonal(d) * v
    }
    #[inline(always)]
    fn val(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn atan(self) -> f64 {
        f64::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline(always)]
    fn tanh(self) -> f64 {
        f64::tanh(self)
    }
    #[inline(always)]
    fn hypot(self, y: f64) -> f64 {
        f64::hypot(self, y)
    }
    #[inline(always)]
    fn max(self, other: f64) -> f64 {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: f64) -> f64 {
        f64::min(self, other)
    }
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> f64 {
        f64::clamp(self, lo, hi)
    }
    #[inline(always)]
    fn clamp_by(self, lo: f64, hi: f64) -> f64 {
        f64::clamp(self, lo, hi)
    }
}

/// A value and its gradient over `N` inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Dual<const N: usize> {
    /// The value.
    pub v: f64,
    /// Its derivatives.
    pub d: [f64; N],
}

impl<const N: usize> Dual<N> {
    /// Input `k` of the gradient, at value `v`.
    #[inline(always)]
    pub fn var(v: f64, k: usize) -> Self {
        let mut d = [0.0; N];
        d[k] = 1.0;
        Dual { v, d }
    }

    /// `f(self)` with derivative `f'(self) = slope`.
    #[inline(always)]
    fn chain(self, v: f64, slope: f64) -> Self {
        Dual {
            v,
            d: self.d.map(|d| d * slope),
        }
    }
}

impl<const N: usize> Default for Dual<N> {
    fn default() -> Self {
        Self::zero()
    }
}

impl<const N: usize> Zero for Dual<N> {
    #[inline(always)]
    fn zero() -> Self {
        Dual {
            v: 0.0,
            d: [0.0; N],
        }
    }
    fn is_zero(&self) -> bool {
        self.v == 0.0 && self.d.iter().all(|d| *d == 0.0)
    }
}

impl<const N: usize> One for Dual<N> {
    #[inline(always)]
    fn one() -> Self {
        Self::cst(1.0)
    }
}

impl<const N: usize> Add for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(&o.d) {
            *a += b;
        }
        Dual { v: self.v + o.v, d }
    }
}

impl<const N: usize> Sub for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(&o.d) {
            *a -= b;
        }
        Dual { v: self.v - o.v, d }
    }
}

impl<const N: usize> Mul for Dual<N> {
    type Output = Self;
    #[inline(always)]
    #[allow(clippy::suspicious_arithmetic_impl)] // the product rule
    fn mul(self, o: Self) -> Self {
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(&o.d) {
            *a = *a * o.v + self.v * b;
        }
        Dual { v: self.v * o.v, d }
    }
}

impl<const N: usize> Div for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        // The value exactly as `f64` division gives it.
        let v = self.v / o.v;
        let inv = 1.0 / o.v;
        let mut d = self.d;
        for (a, b) in d.iter_mut().zip(&o.d) {
            *a = (*a - v * b) * inv;
        }
        Dual { v, d }
    }
}

impl<const N: usize> Neg for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut d = self.d;
        for a in d.iter_mut() {
            *a = -*a;
        }
        Dual { v: -self.v, d }
    }
}

impl<const N: usize> Add<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        Dual {
            v: self.v + o,
            d: self.d,
        }
    }
}

impl<const N: usize> Sub<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: f64) -> Self {
        Dual {
            v: self.v - o,
            d: self.d,
        }
    }
}

impl<const N: usize> Mul<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        let mut d = self.d;
        for a in d.iter_mut() {
            *a *= o;
        }
        Dual { v: self.v * o, d }
    }
}

impl<const N: usize> Div<f64> for Dual<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        let inv = 1.0 / o;
        Dual {
            v: self.v / o,
            d: self.d.map(|d| d * inv),
        }
    }
}

impl<const N: usize> AddAssign for Dual<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        self.v += o.v;
        for (a, b) in self.d.iter_mut().zip(&o.d) {
            *a += b;
        }
    }
}

impl<const N: usize> SubAssign for Dual<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        self.v -= o.v;
        for (a, b) in self.d.iter_mut().zip(&o.d) {
            *a -= b;
        }
    }
}

impl<const N: usize> MulAssign for Dual<N> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Real for Dual<N> {
    #[inline(always)]
    fn cst(x: f64) -> Self {
        Dual { v: x, d: [0.0; N] }
    }
    #[inline(always)]
    fn val(self) -> f64 {
        self.v
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    #[inline(always)]
    fn atan(self) -> Self {
        self.chain(self.v.atan(), 1.0 / (1.0 + self.v * self.v))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy − y dx) / (x² + y²).
        let r2 = self.v * self.v + x.v * x.v;
        let (a, b) = if r2 > 0.0 {
            (x.v / r2, -self.v / r2)
        } else {
            (0.0, 0.0)
        };
        Dual {
            v: self.v.atan2(x.v),
            d: std::array::from_fn(|k| a * self.d[k] + b * x.d[k]),
        }
    }
    #[inline(always)]
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
    #[inline(always)]
    fn hypot(self, y: Self) -> Self {
        let h = self.v.hypot(y.v);
        let (a, b) = if h > 0.0 {
            (self.v / h, y.v / h)
        } else {
            (0.0, 0.0)
        };
        Dual {
            v: h,
            d: std::array::from_fn(|k| a * self.d[k] + b * y.d[k]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every elementary function's derivative against a central difference.
    #[test]
    fn derivatives_match_central_differences() {
        type F = fn(Dual<2>, Dual<2>) -> Dual<2>;
        type G = fn(f64, f64) -> f64;
        let cases: [(&str, F, G); 10] = [
            ("mul", |a, b| a * b, |a, b| a * b),
            ("div", |a, b| a / b, |a, b| a / b),
            ("sub", |a, b| a - b * 3.0, |a, b| a - b * 3.0),
            ("sin", |a, _| Real::sin(a), |a, _| a.sin()),
            ("cos", |a, _| Real::sin_cos(a).1, |a, _| a.cos()),
            ("atan", |a, _| Real::atan(a), |a, _| a.atan()),
            ("atan2", |a, b| Real::atan2(a, b), |a, b| a.atan2(b)),
            ("tanh", |a, _| Real::tanh(a), |a, _| a.tanh()),
            ("hypot", |a, b| Real::hypot(a, b), |a, b| a.hypot(b)),
            ("abs", |a, b| Real::abs(a - b), |a, b| (a - b).abs()),
        ];
        for (name, f, g) in cases {
            for (x, y) in [(0.7, 1.3), (1.9, -0.4), (0.2, 2.5)] {
                let d = f(Dual::var(x, 0), Dual::var(y, 1));
                assert_eq!(d.v, g(x, y), "{name}");
                let h = 1e-6;
                let dx = (g(x + h, y) - g(x - h, y)) / (2.0 * h);
                let dy = (g(x, y + h) - g(x, y - h)) / (2.0 * h);
                for (a, b) in [(d.d[0], dx), (d.d[1], dy)] {
                    assert!((a - b).abs() < 1e-8 * (1.0 + b.abs()), "{name}: {a} vs {b}");
                }
            }
        }
    }

    /// `max`, `min` and `clamp` take the branch of the value: one-sided derivatives.
    #[test]
    fn kinks_take_the_branch_of_the_value() {
        let x = Dual::<1>::var(0.5, 0);
        assert_eq!(Real::clamp(x * 3.0, -1.0, 1.0).d, [0.0]);
        assert_eq!(Real::clamp(x, -1.0, 1.0).d, [1.0]);
        assert_eq!(Real::max(x, Dual::cst(0.2)).d, [1.0]);
        assert_eq!(Real::max(x, Dual::cst(0.9)).d, [0.0]);
        assert_eq!(Real::min(x * 2.0, Dual::cst(0.9)).d, [0.0]);
        assert_eq!(Real::abs(-x).d, [1.0]);
    }
}
