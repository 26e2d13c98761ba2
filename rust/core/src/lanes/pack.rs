//! `Pack<N>`: N paths' values as a plain array, each operation a loop over
//! the lanes. Inlined into a dispatched kernel (`crate::simd`), LLVM turns
//! the loops into vectors as wide as that copy's instruction set allows
//! (SSE2, AVX2; AVX-512 in a native build), whereas `wide`'s types keep the width the crate was
//! configured with. The log and exp are `wide`'s algorithms (its f64x4 code,
//! constants and operation order, without FMA) so a lane gives the bits
//! `wide` gives: the scalar path (`Real for f64`) and every width agree.
//!
//! A mask is a `Pack` whose lanes are all ones (true) or zero, as in `wide`.
//!
//! `ln` and `exp_m1` (every force and noise evaluation) are
//! `#[inline(always)]` so that they are compiled inside each dispatched copy;
//! `exp` and `ln_1p` (rare in the kernels) are plain `#[inline]` to bound the
//! code size of the copies (a debug build compiles them all).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct Pack<const N: usize>(pub [f64; N]);

const TRUE: u64 = u64::MAX;
const SIGN: u64 = 1 << 63;

impl<const N: usize> Pack<N> {
    pub const ZERO: Self = Pack([0.0; N]);

    #[inline(always)]
    pub const fn new(x: [f64; N]) -> Self {
        Pack(x)
    }
    #[inline(always)]
    pub const fn splat(x: f64) -> Self {
        Pack([x; N])
    }
    #[inline(always)]
    pub fn to_array(self) -> [f64; N] {
        self.0
    }
    /// Lanes `first..first + N` of `xs`.
    #[inline(always)]
    pub fn load(xs: &[f64], first: usize) -> Self {
        Pack(std::array::from_fn(|i| xs[first + i]))
    }
    #[inline(always)]
    pub fn store(self, xs: &mut [f64], first: usize) {
        xs[first..first + N].copy_from_slice(&self.0);
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = self.0;
        for x in &mut out {
            *x = f(*x);
        }
        Pack(out)
    }
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = self.0;
        for (x, y) in out.iter_mut().zip(o.0) {
            *x = f(*x, y);
        }
        Pack(out)
    }
    #[inline(always)]
    fn bits(self, f: impl Fn(u64) -> u64) -> Self {
        self.map(|x| f64::from_bits(f(x.to_bits())))
    }
    #[inline(always)]
    fn bits2(self, o: Self, f: impl Fn(u64, u64) -> u64) -> Self {
        self.zip(o, |x, y| f64::from_bits(f(x.to_bits(), y.to_bits())))
    }
    #[inline(always)]
    fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Self {
        self.zip(o, |x, y| f64::from_bits(if f(x, y) { TRUE } else { 0 }))
    }
    #[inline(always)]
    fn test(self, f: impl Fn(u64) -> bool) -> Self {
        self.bits(|x| if f(x) { TRUE } else { 0 })
    }

    #[inline(always)]
    pub fn simd_gt(self, o: Self) -> Self {
        self.cmp(o, |x, y| x > y)
    }
    #[inline(always)]
    pub fn simd_lt(self, o: Self) -> Self {
        self.cmp(o, |x, y| x < y)
    }
    #[inline(always)]
    pub fn simd_ge(self, o: Self) -> Self {
        self.cmp(o, |x, y| x >= y)
    }
    #[inline(always)]
    pub fn simd_le(self, o: Self) -> Self {
        self.cmp(o, |x, y| x <= y)
    }
    #[inline(always)]
    pub fn simd_eq(self, o: Self) -> Self {
        self.cmp(o, |x, y| x == y)
    }
    /// Lane-wise `if self { t } else { f }` for a mask `self`.
    #[inline(always)]
    pub fn select(self, t: Self, f: Self) -> Self {
        let mut out = f.0;
        for ((o, m), t) in out.iter_mut().zip(self.0).zip(t.0) {
            let m = m.to_bits();
            *o = f64::from_bits((m & t.to_bits()) | (!m & o.to_bits()));
        }
        Pack(out)
    }
    #[inline(always)]
    pub fn any(self) -> bool {
        // The OR of the lanes' bits has the OR of their signs: one vector OR
        // chain and a test, where collecting the signs one by one into an
        // integer cost a dozen shuffles per vector.
        self.0.iter().fold(0, |acc, x| acc | x.to_bits()) & SIGN != 0
    }
    #[inline(always)]
    pub fn all(self) -> bool {
        let mut s = 0u64;
        for (i, x) in self.0.iter().enumerate() {
            s |= (x.to_bits() >> 63) << i;
        }
        s == (u64::MAX >> (64 - N))
    }
    #[inline(always)]
    pub fn none(self) -> bool {
        !self.any()
    }
    #[inline(always)]
    pub fn is_nan(self) -> Self {
        self.cmp(self, |x, y| x.is_nan() || y.is_nan())
    }
    #[inline(always)]
    pub fn is_finite(self) -> Self {
        self.test(|u| (u << 1) & 0xFFE0_0000_0000_0000 != 0xFFE0_0000_0000_0000)
    }
    #[inline(always)]
    fn is_inf(self) -> Self {
        self.test(|u| u << 1 == 0xFFE0_0000_0000_0000)
    }
    #[inline(always)]
    fn is_sign_negative(self) -> Self {
        self.test(|u| u & SIGN == SIGN)
    }
    #[inline(always)]
    fn is_zero_or_subnormal(self) -> Self {
        self.test(|u| u & 0x7FF0_0000_0000_0000 == 0)
    }
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.bits(|u| u & !SIGN)
    }
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    /// `wide`'s max: `o` unless it is NaN or smaller.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        self.zip(o, |x, y| if y.is_nan() || y < x { x } else { y })
    }
    /// `self * a + b`, two roundings (no FMA, as `wide` without it).
    #[inline(always)]
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    /// `b - self * a`.
    #[inline(always)]
    fn mul_neg_add(self, a: Self, b: Self) -> Self {
        b - self * a
    }
    /// Round half to even by the 2^52 trick (exact for |x| <= 2^52; larger
    /// values are whole already), as `wide` does on SSE2.
    #[inline(always)]
    fn round_ties_even(self) -> Self {
        let magic = f64::from_bits(0x4330_0000_0000_0000);
        self.map(|x| {
            let m = f64::from_bits(magic.to_bits() | (x.to_bits() & SIGN));
            if x.abs() <= magic { x + m - m } else { x }
        })
    }
    /// 2^n for whole n, subnormal results included.
    #[inline(always)]
    fn pow2n(self) -> Self {
        let (pow2_52, bias) = (4503599627370496.0, 1023.0);
        let normal = self.map(|n| f64::from_bits((n + (bias + pow2_52)).to_bits() << 52));
        let sub = self.simd_lt(Pack::splat(-1022.0));
        if !sub.any() {
            return normal;
        }
        let tiny = self.map(|n| {
            if (-1074.0..-1022.0).contains(&n) {
                f64::from_bits(1u64 << ((n + 1074.0) as u32))
            } else {
                0.0
            }
        });
        sub.select(tiny, normal)
    }
    /// The binary exponent, unbiased, as f64 (x >= 0).
    #[inline(always)]
    fn exponent(self) -> Self {
        let (pow2_52, bias) = (4503599627370496.0f64, 1023.0);
        self.bits(|u| (u >> 52) | pow2_52.to_bits()) - Pack::splat(pow2_52 + bias)
    }
    /// The mantissa scaled into [0.5, 1).
    #[inline(always)]
    fn fraction_2(self) -> Self {
        self.bits(|u| (u & 0x000F_FFFF_FFFF_FFFF) | 0x3FE0_0000_0000_0000)
    }

    // wide's constants as it writes them, so the port can be checked by eye.
    #[allow(clippy::excessive_precision)]
    #[inline(always)]
    pub fn ln(self) -> Self {
        let c = Pack::splat;
        let half = c(0.5);
        let one = c(1.0);
        let (p0, p1, p2) = (
            c(7.70838733755885391666E0),
            c(1.79368678507819816313E1),
            c(1.44989225341610930846E1),
        );
        let (p3, p4, p5) = (
            c(4.70579119878881725854E0),
            c(4.97494994976747001425E-1),
            c(1.01875663804580931796E-4),
        );
        let (q0, q1, q2) = (
            c(2.31251620126765340583E1),
            c(7.11544750618563894466E1),
            c(8.29875266912776603211E1),
        );
        let (q3, q4) = (c(4.52279145837532221105E1), c(1.12873587189167450590E1));
        let ln2_hi = c(f64::from_bits(0x3FE6_2E42_FEE0_0000));
        let ln2_lo = c(f64::from_bits(0x3DEA_39EF_3579_3C76));
        let sqrt2 = c(std::f64::consts::SQRT_2);

        let x1 = self;
        let x = x1.fraction_2();
        let e = x1.exponent();
        let mask = x.simd_gt(sqrt2 * half);
        let x = (!mask).select(x + x, x);
        let fe = mask.select(e + one, e);
        let x = x - one;
        let x2 = x * x;
        let x4 = x2 * x2;
        let px = p3
            .mul_add(x, p2)
            .mul_add(x2, p5.mul_add(x, p4).mul_add(x4, p1.mul_add(x, p0)));
        let px = x2 * x * px;
        let qx = x2.mul_add(x.mul_add(q3, q2), x4.mul_add(q4 + x, x.mul_add(q1, q0)));
        let res = px / qx;
        let res = fe.mul_add(ln2_lo, res);
        let res = res + x2.mul_neg_add(half, x);
        let res = fe.mul_add(ln2_hi, res);
        let overflow = !self.is_finite();
        let underflow = x1.simd_lt(c(2.2250738585072014E-308));
        if !(overflow | underflow).any() {
            return res;
        }
        let nan = Pack::splat(f64::from_bits(0x7FF8_0000_0000_0000 | 0x101 << 29));
        let res = underflow.select(nan, res);
        let res = self
            .is_zero_or_subnormal()
            .select(c(f64::NEG_INFINITY), res);
        let res = overflow.select(self, res);
        (!self.is_finite() & self.is_sign_negative()).select(nan, res)
    }

    #[inline(always)]
    pub fn ln_1p(self) -> Self {
        let one = Pack::splat(1.0);
        let u = self + one;
        let ln_u = u.ln();
        let result = u.simd_eq(one).select(self, self * (ln_u / (u - one)));
        u.is_inf().select(ln_u, result)
    }

    /// e^x - 1 before the special cases, and whether r = 0 (then z is it).
    #[allow(clippy::excessive_precision)]
    #[inline(always)]
    fn exp_core(self) -> (Self, Self, Self) {
        let c = Pack::splat;
        let p = [
            c(1.0 / 2.0),
            c(1.0 / 6.0),
            c(1.0 / 24.0),
            c(1.0 / 120.0),
            c(1.0 / 720.0),
            c(1.0 / 5040.0),
            c(1.0 / 40320.0),
            c(1.0 / 362880.0),
            c(1.0 / 3628800.0),
            c(1.0 / 39916800.0),
            c(1.0 / 479001600.0),
            c(1.0 / 6227020800.0),
        ];
        let max_r = c(1023.0);
        let r = (self * c(std::f64::consts::LOG2_E)).round_ties_even();
        let big = r.simd_gt(max_r);
        let r_safe = big.select(max_r, r);
        let scale = big.select(r - max_r, Pack::ZERO).pow2n();
        let x = r.mul_neg_add(c(0.693145751953125), self);
        let x = r.mul_neg_add(c(1.42860682030941723212E-6), x);
        let x2 = x * x;
        let x4 = x2 * x2;
        let x8 = x4 * x4;
        let z = x8.mul_add(
            x4.mul_add(
                x.mul_add(p[11], p[10]),
                x2.mul_add(x.mul_add(p[9], p[8]), x.mul_add(p[7], p[6])),
            ),
            x4.mul_add(
                x2.mul_add(x.mul_add(p[5], p[4]), x.mul_add(p[3], p[2])),
                x2.mul_add(x.mul_add(p[1], p[0]), x),
            ),
        );
        let e = (z + c(1.0)) * scale * r_safe.pow2n();
        (z, e, r)
    }

    // Always inlined: out of line it would run the baseline copy's code.
    #[inline(always)]
    pub fn exp(self) -> Self {
        let c = Pack::splat;
        let finite = self.is_finite();
        let neg_underflow = self.simd_lt(c(-744.79)) & finite;
        if neg_underflow.all() {
            return Pack::ZERO;
        }
        let (_, z, _) = self.exp_core();
        let nan_mask = self.is_nan();
        let nan = Pack::splat(f64::from_bits(0x7FF8_0000_0000_0000 | 0x101 << 29));
        let inf = c(f64::INFINITY);
        let mut result = nan_mask.select(nan, z);
        result = (self.simd_gt(c(709.783)) & finite).select(inf, result);
        result = neg_underflow.select(Pack::ZERO, result);
        let neg = self.is_sign_negative();
        result = (!finite & !neg & !nan_mask).select(inf, result);
        (!finite & neg & !nan_mask).select(Pack::ZERO, result)
    }

    /// `wide`'s exp_m1 without its shortcut (-1 for a vector whose lanes are
    /// all below -37.429, where a lane's own result can be 1 ulp above -1):
    /// a lane's bits must not depend on its neighbours.
    #[inline(always)]
    pub fn exp_m1(self) -> Self {
        let c = Pack::splat;
        let minus_one = c(-1.0);
        let (z, e, r) = self.exp_core();
        let z = r.simd_eq(Pack::ZERO).select(z, e - c(1.0));
        let nan_mask = self.is_nan();
        let finite = self.is_finite();
        let nan = Pack::splat(f64::from_bits(0x7FF8_0000_0000_0000 | 0x101 << 29));
        let inf = c(f64::INFINITY);
        let mut result = nan_mask.select(nan, z);
        result = (self.simd_gt(c(709.783)) & finite).select(inf, result);
        result = (self.simd_lt(c(-744.79)) & finite).select(minus_one, result);
        let neg = self.is_sign_negative();
        result = (!finite & !neg & !nan_mask).select(inf, result);
        result = (!finite & neg & !nan_mask).select(minus_one, result);
        self.simd_eq(Pack::ZERO).select(self, result)
    }
}

macro_rules! binary {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl<const N: usize> $tr for Pack<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |x, y| x $op y)
            }
        }
    )*};
}
binary!(Add add +, Sub sub -, Mul mul *, Div div /);

macro_rules! assign {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl<const N: usize> std::ops::$tr for Pack<N> {
            #[inline(always)]
            fn $f(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    )*};
}
assign!(AddAssign add_assign +, SubAssign sub_assign -, DivAssign div_assign /);

impl<const N: usize> Neg for Pack<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.bits(|u| u ^ SIGN)
    }
}

impl<const N: usize> BitAnd for Pack<N> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        self.bits2(o, |x, y| x & y)
    }
}

impl<const N: usize> BitOr for Pack<N> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        self.bits2(o, |x, y| x | y)
    }
}

impl<const N: usize> Not for Pack<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        self.bits(|u| !u)
    }
}
