//! The number type models and solvers are written over: `f64` for one path,
//! `f64x4` (crate `wide`) for four paths in SIMD lanes. Both use the same
//! branch-free log and exp (wide's polynomial kernels, no FMA in a baseline
//! x86-64 build), so a path gets the same bits alone or in a lane group, on
//! any machine running the same build: no dependence on the platform libm.

use std::ops::{Add, Div, Mul, Neg, Sub};
use wide::f64x4;

mod pack;
pub use pack::Pack;

pub type Lanes = f64x4;
pub const WIDTH: usize = 4;

/// The lane groups of paths [first, first + count), in path order: (first
/// path, paths) of at most `size` consecutive paths each, the last cut short.
#[inline(always)]
pub fn groups(first: u64, count: u64, size: usize) -> impl Iterator<Item = (u64, usize)> {
    let end = first + count;
    (first..end)
        .step_by(size)
        .map(move |p| (p, (size as u64).min(end - p) as usize))
}

pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn ln(self) -> Self;
    fn ln_1p(self) -> Self;
    fn exp(self) -> Self;
    fn exp_m1(self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// The larger of two (non-NaN) values, lane-wise.
    fn max(self, other: Self) -> Self;
    /// ln(1 + u) for u >= 0: the plain log where 1 + u is exact enough (u > 1).
    fn ln_one_plus(self) -> Self;
    /// Coulomb projection: w - c if w > c, w + c if w < -c, else 0 (c >= 0).
    fn coulomb(self, cap: Self) -> Self;
    /// Lane-wise `if self <= limit { a } else { b }`.
    fn select_le(self, limit: Self, a: Self, b: Self) -> Self;
    /// Whether every lane is < limit (a NaN lane is not).
    fn all_lt(self, limit: Self) -> bool;
    /// A guess of x^(-1/3) within 3.5 % for positive normal x: a bias minus
    /// the bits divided by 3 (Moroz et al.'s constant for the inverse cube root).
    fn inv_cbrt_guess(self) -> Self;

    /// x^(-1/3) for positive normal x by multiplications only (no division,
    /// no exp or log): two fourth-order steps on d = 1 - x z^3 take the
    /// guess's 3.5 % error to ~1e-15, a Newton step polishes to rounding.
    #[inline(always)]
    fn inv_cbrt(self) -> Self {
        let z = self.inv_cbrt_guess();
        let z = inv_cbrt_fourth(self, inv_cbrt_fourth(self, z));
        inv_cbrt_newton(self, z)
    }

    /// x^(-1/3) from z0, a guess of it (any value; NaN for none), as
    /// `inv_cbrt` finds it from its own guess. Where |d| < 1e-2 for
    /// d = 1 - x z0^3 (z0 within about 0.33 %), one fourth-order step leaves
    /// a relative error below 0.144 d^4 <= 1.5e-9, and the Newton step
    /// 2 (1.5e-9)^2 < 1e-17, under its own rounding as in `inv_cbrt`. Other
    /// lanes take `inv_cbrt`, so a lane's value is a function of its own x
    /// and z0 alone.
    #[inline(always)]
    fn inv_cbrt_near(self, z0: Self) -> Self {
        let near = inv_cbrt_newton(self, inv_cbrt_fourth(self, z0));
        let d = Self::splat(1.0) - self * z0 * z0 * z0;
        let (gap, limit) = (d.abs(), Self::splat(INV_CBRT_NEAR));
        if gap.all_lt(limit) {
            near
        } else {
            // near where gap < limit; NaN (no guess) takes inv_cbrt.
            (-gap).select_le(-limit, self.inv_cbrt(), near)
        }
    }
}

/// |1 - x z0^3| below which `Real::inv_cbrt_near` refines z0 in one step.
pub const INV_CBRT_NEAR: f64 = 1e-2;

/// One fourth-order step of z towards x^(-1/3): the series of (1 - d)^(-1/3)
/// to d^3, d = 1 - x z^3; relative error 0.144 d^4.
#[inline(always)]
fn inv_cbrt_fourth<R: Real>(x: R, z: R) -> R {
    let (one, c1, c2, c3) = (
        R::splat(1.0),
        R::splat(1.0 / 3.0),
        R::splat(2.0 / 9.0),
        R::splat(14.0 / 81.0),
    );
    let d = one - x * z * z * z;
    z * (one + d * (c1 + d * (c2 + d * c3)))
}

/// One Newton step of z towards x^(-1/3): relative error e becomes 2 e^2.
#[inline(always)]
fn inv_cbrt_newton<R: Real>(x: R, z: R) -> R {
    let d = R::splat(1.0) - x * z * z * z;
    z + z * d * R::splat(1.0 / 3.0)
}

const INV_CBRT_BIAS: u64 = 0x553E_F0FF_289D_D796;

impl Real for f64x4 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        f64x4::splat(x)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        f64x4::ln(self)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        f64x4::ln_1p(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64x4::exp(self)
    }
    /// `Pack`'s: `wide`'s own makes a lane's bits depend on its neighbours.
    #[inline(always)]
    fn exp_m1(self) -> Self {
        f64x4::new(Pack(self.to_array()).exp_m1().0)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64x4::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64x4::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64x4::max(self, other)
    }
    #[inline(always)]
    fn ln_one_plus(self) -> Self {
        let one = f64x4::splat(1.0);
        let small = self.simd_lt(one);
        if small.any() {
            small.select(self.ln_1p(), (one + self).ln())
        } else {
            (one + self).ln()
        }
    }
    #[inline(always)]
    fn coulomb(self, cap: Self) -> Self {
        let up = self.simd_gt(cap);
        let down = self.simd_lt(-cap);
        // NaN compares false: carry it (self + cap is NaN) instead of 0.
        let nan = self.is_nan() | cap.is_nan();
        nan.select(
            self + cap,
            up.select(self - cap, down.select(self + cap, f64x4::ZERO)),
        )
    }
    #[inline(always)]
    fn select_le(self, limit: Self, a: Self, b: Self) -> Self {
        self.simd_gt(limit).select(b, a)
    }
    #[inline(always)]
    fn all_lt(self, limit: Self) -> bool {
        self.simd_lt(limit).all()
    }
    #[inline(always)]
    fn inv_cbrt_guess(self) -> Self {
        f64x4::new(self.to_array().map(|y| y.inv_cbrt_guess()))
    }
}

/// The dispatched kernels' lanes: the same kernels as `f64x4`, lane by lane.
impl<const N: usize> Real for Pack<N> {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pack::splat(x)
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Pack::ln(self)
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        Pack::ln_1p(self)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Pack::exp(self)
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        Pack::exp_m1(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Pack::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Pack::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        Pack::max(self, other)
    }
    #[inline(always)]
    fn ln_one_plus(self) -> Self {
        let one = Pack::splat(1.0);
        let small = self.simd_lt(one);
        if small.any() {
            small.select(self.ln_1p(), (one + self).ln())
        } else {
            (one + self).ln()
        }
    }
    #[inline(always)]
    fn coulomb(self, cap: Self) -> Self {
        let up = self.simd_gt(cap);
        let down = self.simd_lt(-cap);
        let nan = self.is_nan() | cap.is_nan();
        nan.select(
            self + cap,
            up.select(self - cap, down.select(self + cap, Pack::ZERO)),
        )
    }
    #[inline(always)]
    fn select_le(self, limit: Self, a: Self, b: Self) -> Self {
        self.simd_gt(limit).select(b, a)
    }
    #[inline(always)]
    fn all_lt(self, limit: Self) -> bool {
        // No lane at or above the limit or NaN: `any` is one OR chain and a test.
        (!self.simd_lt(limit)).none()
    }
    #[inline(always)]
    fn inv_cbrt_guess(self) -> Self {
        Pack(self.0.map(|y| y.inv_cbrt_guess()))
    }
}

/// One path: the lane kernels on a one-lane `Pack` (bitwise wide's, see the
/// tests), so that a scalar evaluation is bitwise the same as that path
/// inside a lane group; inlined, where wide's f64x4 kernels were left out of
/// line (4 % of a thermal run) and ran the baseline code.
impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn ln(self) -> Self {
        Pack([self]).ln().0[0]
    }
    #[inline(always)]
    fn ln_1p(self) -> Self {
        Pack([self]).ln_1p().0[0]
    }
    #[inline(always)]
    fn exp(self) -> Self {
        Pack([self]).exp().0[0]
    }
    #[inline(always)]
    fn exp_m1(self) -> Self {
        Pack([self]).exp_m1().0[0]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn ln_one_plus(self) -> Self {
        Real::ln_one_plus(Pack([self])).0[0]
    }
    #[inline(always)]
    fn coulomb(self, cap: Self) -> Self {
        if self > cap {
            self - cap
        } else if self < -cap {
            self + cap
        } else if self.is_nan() || cap.is_nan() {
            f64::NAN
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn select_le(self, limit: Self, a: Self, b: Self) -> Self {
        if self > limit { b } else { a }
    }
    #[inline(always)]
    fn all_lt(self, limit: Self) -> bool {
        self < limit
    }
    #[inline(always)]
    fn inv_cbrt_guess(self) -> Self {
        f64::from_bits(INV_CBRT_BIAS - self.to_bits() / 3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn kernels_are_accurate_against_libm() {
        let mut worst = [0u64; 4];
        for i in 0..20_000 {
            let x = 1e-3 + i as f64 * 7.3e-3;
            worst[0] = worst[0].max(ulps(Real::ln(x), x.ln()));
            worst[1] = worst[1].max(ulps(Real::ln_one_plus(x), x.ln_1p()));
            let y = -12.0 + i as f64 * 6e-4;
            worst[2] = worst[2].max(ulps(Real::exp(y), y.exp()));
            let z = -5.0 + i as f64 * 2.5e-4;
            worst[3] = worst[3].max(ulps(Real::exp_m1(z), z.exp_m1()));
        }
        assert!(
            worst.iter().all(|&w| w <= 4),
            "worst ulps (ln, ln1p, exp, expm1): {worst:?}"
        );
    }

    #[test]
    fn inverse_cube_root_is_accurate() {
        let mut worst = 0u64;
        for i in 0..100_000 {
            let y = 10f64.powf(-15.0 + 30.0 * i as f64 / 1e5) * (1.0 + 0.37 * (i as f64).sin());
            worst = worst.max(ulps(y.inv_cbrt(), 1.0 / y.cbrt()));
        }
        assert!(worst <= 3, "inverse cbrt worst {worst} ulps");
    }

    #[test]
    fn inverse_cube_root_from_a_guess_is_as_accurate() {
        // Guesses off by |delta| from 1e-17 to 0.3 (the one-step branch below
        // |d| = 3 |delta| < 1e-2, inv_cbrt beyond), and none at all.
        let mut worst = 0u64;
        let mut near = 0;
        let deltas = (0..36).flat_map(|k| {
            let m = 10f64.powf(-17.0 + 16.5 * k as f64 / 35.0);
            [m, -m]
        });
        let deltas: Vec<f64> = deltas.chain([f64::NAN]).collect();
        for i in 0..20_000 {
            let y = 10f64.powf(-15.0 + 30.0 * i as f64 / 2e4) * (1.0 + 0.37 * (i as f64).sin());
            let exact = 1.0 / y.cbrt();
            for &delta in &deltas {
                let guess = if delta.is_nan() {
                    f64::NAN
                } else {
                    exact * (1.0 + delta)
                };
                let z = y.inv_cbrt_near(guess);
                worst = worst.max(ulps(z, exact));
                assert!((z / exact - 1.0).abs() < 1e-15, "{y} from {guess}: {z}");
                near += ((1.0 - y * guess * guess * guess).abs() < INV_CBRT_NEAR) as usize;
            }
        }
        assert!(worst <= 3, "inverse cbrt from a guess: worst {worst} ulps");
        assert!(near > 20_000 * 40, "one-step branch taken {near} times");
    }

    #[test]
    fn inverse_cube_root_from_a_guess_is_lane_by_lane() {
        // A lane's value is its own input's, whether its vector takes the
        // one-step branch or some other lane sends it to inv_cbrt.
        let ys: [f64; 8] = std::array::from_fn(|i| 1.0 + 3.7 * i as f64);
        for far in 0..=8 {
            let guess: [f64; 8] = std::array::from_fn(|i| {
                let g = 1.0 / ys[i].cbrt() * (1.0 + 1e-4);
                if i < far { 2.0 * g } else { g }
            });
            let z = Pack(ys).inv_cbrt_near(Pack(guess)).0;
            for i in 0..8 {
                assert_eq!(z[i].to_bits(), ys[i].inv_cbrt_near(guess[i]).to_bits());
            }
        }
    }

    /// Inputs over the ranges the models use, their edges and the specials.
    fn inputs() -> Vec<f64> {
        let mut xs = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -1.0,
            1.0,
            -37.5,
            -745.0,
            -744.0,
            709.0,
            710.0,
            -708.5,
            -1e-300,
        ];
        for i in 0..40_000 {
            let t = i as f64 / 40_000.0;
            xs.push(10f64.powf(-300.0 + 600.0 * t));
            xs.push(-50.0 + 100.0 * t + 1e-3 * (i as f64).sin());
            xs.push(-800.0 + 1600.0 * t);
        }
        xs
    }

    #[test]
    fn pack_kernels_match_wide_bitwise() {
        type Op = (&'static str, fn(f64x4) -> f64x4, fn(Pack<4>) -> Pack<4>);
        let ops: [Op; 4] = [
            ("ln", f64x4::ln, Pack::ln),
            ("ln_1p", f64x4::ln_1p, Pack::ln_1p),
            ("exp", f64x4::exp, Pack::exp),
            ("exp_m1", f64x4::exp_m1, Pack::exp_m1),
        ];
        let xs = inputs();
        for (name, w, p) in ops {
            for c in xs.chunks_exact(4) {
                let x: [f64; 4] = c.try_into().unwrap();
                let (a, b) = (w(f64x4::new(x)).to_array(), p(Pack(x)).0);
                for i in 0..4 {
                    // wide's exp_m1 shortcut (see Pack::exp_m1).
                    let shortcut = name == "exp_m1" && x.iter().all(|&y| y < -37.429);
                    assert!(
                        shortcut || a[i].to_bits() == b[i].to_bits(),
                        "{name}({:e}): wide {:e}, pack {:e}",
                        x[i],
                        a[i],
                        b[i]
                    );
                }
            }
        }
    }

    #[test]
    fn pack_width_does_not_change_bits() {
        let xs = inputs();
        for c in xs.chunks_exact(8) {
            let x: [f64; 8] = c.try_into().unwrap();
            let eight = Real::ln_one_plus(Pack(x)).0;
            let two = x
                .chunks_exact(2)
                .flat_map(|h| Real::ln_one_plus(Pack::<2>(h.try_into().unwrap())).0);
            for (e, t) in eight.iter().zip(two) {
                assert_eq!(e.to_bits(), t.to_bits());
            }
            let e = Pack(x).exp_m1().0;
            for (i, xi) in x.iter().enumerate() {
                assert_eq!(e[i].to_bits(), Real::exp_m1(*xi).to_bits());
            }
        }
    }

    #[test]
    fn scalar_and_lanes_agree_bitwise() {
        let xs = [1e-9, 0.3, 7.0, 123.456];
        let v = f64x4::new(xs).ln().to_array();
        for (x, l) in xs.iter().zip(v) {
            assert_eq!(Real::ln(*x).to_bits(), l.to_bits());
        }
        let c = f64x4::new([-3.0, -0.5, 0.5, 3.0])
            .coulomb(f64x4::splat(1.0))
            .to_array();
        assert_eq!(c, [-2.0, 0.0, 0.0, 2.0]);
    }
}
