//! Vectorised arithmetic for fields and velocities evaluated a block of particles at a time:
//! the lane type [`F64x8`] (eight `f64` in structure-of-arrays form), branch-free `sin`, `cos`,
//! `sin_cos` and `exp` on it, and [`dispatch`], which runs a closure compiled for the best
//! instruction set the CPU has (AVX-512F, AVX2+FMA, else the SSE2 baseline).
//!
//! **Why lane arrays and runtime dispatch.** The default target is baseline x86-64 (SSE2: two
//! `f64` per register), and a build must not require `-C target-cpu`. A compile-time SIMD type
//! (the `wide` crate) picks its instructions from the *compile-time* target features, so a
//! baseline build runs it two lanes wide even on an AVX-512 machine. [`F64x8`] is a plain
//! `[f64; 8]` whose operations are short lane loops; LLVM vectorises them for whatever target
//! features the *enclosing function* has. [`dispatch`] detects the CPU once
//! (`is_x86_feature_detected!`, cached by std) and calls the work inside a
//! `#[target_feature(enable = "avx2,fma")]` (or `"avx512f"`) function, so the same source runs
//! four or eight lanes wide where the CPU allows. That is what `pulp::Arch::dispatch` and the
//! `multiversion` attribute do too; doing it directly needs no new crate and works on trait
//! methods and generic code (multiversion refuses functions that use `self`).
//!
//! **Same bits everywhere.** Every operation is an IEEE add, subtract, multiply, divide,
//! comparison, bit operation or fused multiply-add (`f64::mul_add`, written out where the
//! kernels use it: Rust never contracts `a * b + c` on its own). A fused multiply-add is
//! rounded once, exactly, on every path: one instruction under AVX2+FMA and AVX-512, the C
//! library's `fma` at the SSE2 baseline (correct everywhere, slower on CPUs without FMA). So
//! a lane computes the same bits on every path, alone or in a block; the scalar functions
//! ([`sin_cos`], [`exp`], [`cos_fast`]) are the same code on one lane. The polynomial kernels
//! use it (Horner's steps as one rounding each): fewer operations and shorter dependency
//! chains. On the 2-core AVX2 machine this crate is benchmarked on, the curl-noise cosine
//! alone ran about 1.4 times as fast in a tight loop, and the ABC workload of
//! `benches/abc.rs` about 1.1 times (measured, not a test).
//!
//! **Error bounds** (measured against the platform's `f64::sin`/`cos`/`exp`, see the tests):
//! * `sin`, `cos`: Cody–Waite reduction by π/2 in three 33-bit parts with the rounding errors
//!   carried as a tail (exact for `|x| ≤` [`REDUCTION_LIMIT`]), then fdlibm's kernel polynomials
//!   on `|r| ≤ π/4`; at most 1 ulp from the library value over the tested points, including
//!   the doubles nearest to multiples of π/2. Larger `|x|` (and NaN, ±∞) go to the library
//!   functions lane by lane, one predictable test per call, so the bound holds for every `f64`.
//! * `exp`: reduction by ln 2 (fdlibm's two-part constant) and fdlibm's rational kernel; at most
//!   1 ulp from the library value for normal results, overflow to `+∞` above ≈ 709.78, and
//!   gradual underflow (one rounding into the subnormal range) down to 0 below ≈ −745.13.

// Lane loops index by lane on purpose: that is the shape LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Lanes of [`F64x8`]: particles evaluated together in one block.
pub const LANES: usize = 8;

/// Eight `f64` lanes (structure of arrays: lane `i` belongs to particle `i` of a block). The
/// arithmetic operators act lane by lane; inside [`dispatch`] they compile to one AVX-512 or
/// two AVX2 instructions.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct F64x8(pub [f64; LANES]);

macro_rules! lanewise_op {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl $tr for F64x8 {
            type Output = F64x8;
            #[inline(always)]
            fn $f(self, o: F64x8) -> F64x8 {
                let mut r = [0.0; LANES];
                for i in 0..LANES {
                    r[i] = self.0[i] $op o.0[i];
                }
                F64x8(r)
            }
        }
        impl $tr<f64> for F64x8 {
            type Output = F64x8;
            #[inline(always)]
            fn $f(self, o: f64) -> F64x8 {
                self $op F64x8::splat(o)
            }
        }
        impl $tr<F64x8> for f64 {
            type Output = F64x8;
            #[inline(always)]
            fn $f(self, o: F64x8) -> F64x8 {
                F64x8::splat(self) $op o
            }
        }
        impl $tra for F64x8 {
            #[inline(always)]
            fn $fa(&mut self, o: F64x8) {
                *self = *self $op o;
            }
        }
        impl $tra<f64> for F64x8 {
            #[inline(always)]
            fn $fa(&mut self, o: f64) {
                *self = *self $op o;
            }
        }
    };
}

lanewise_op!(Add, add, +, AddAssign, add_assign);
lanewise_op!(Sub, sub, -, SubAssign, sub_assign);
lanewise_op!(Mul, mul, *, MulAssign, mul_assign);

impl Div for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn div(self, o: F64x8) -> F64x8 {
        self.zip(o, |a, b| a / b)
    }
}

impl Neg for F64x8 {
    type Output = F64x8;
    #[inline(always)]
    fn neg(self) -> F64x8 {
        self.map(|a| -a)
    }
}

impl Default for F64x8 {
    fn default() -> Self {
        F64x8::ZERO
    }
}

impl F64x8 {
    /// All lanes zero.
    pub const ZERO: F64x8 = F64x8([0.0; LANES]);

    /// Every lane `v`.
    #[inline(always)]
    pub const fn splat(v: f64) -> F64x8 {
        F64x8([v; LANES])
    }

    /// Lane `i` is `f(i)`.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> F64x8 {
        F64x8(std::array::from_fn(f))
    }

    /// `f` applied to every lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> F64x8 {
        let mut r = [0.0; LANES];
        for i in 0..LANES {
            r[i] = f(self.0[i]);
        }
        F64x8(r)
    }

    /// `f` applied lane by lane to `self` and `o`.
    #[inline(always)]
    pub fn zip(self, o: F64x8, f: impl Fn(f64, f64) -> f64) -> F64x8 {
        let mut r = [0.0; LANES];
        for i in 0..LANES {
            r[i] = f(self.0[i], o.0[i]);
        }
        F64x8(r)
    }

    /// `self * a + b`, rounded twice (a multiply, then an add: the same bits on every
    /// instruction set, unlike a fused multiply-add).
    #[inline(always)]
    pub fn mul_add(self, a: F64x8, b: F64x8) -> F64x8 {
        self * a + b
    }

    /// The sum of the lanes, in lane order.
    #[inline(always)]
    pub fn sum(self) -> f64 {
        self.0.iter().sum()
    }

    /// `(sin x, cos x)` lane by lane (error bound in the [module docs](self)).
    #[inline(always)]
    pub fn sin_cos(self) -> (F64x8, F64x8) {
        let mut s = [0.0; LANES];
        let mut c = [0.0; LANES];
        let mut out_of_range = false;
        for i in 0..LANES {
            let (a, b) = sin_cos_reduced(self.0[i]);
            s[i] = a;
            c[i] = b;
            out_of_range |= beyond_reduction(self.0[i]);
        }
        if out_of_range {
            library_sin_cos(&self.0, &mut s, &mut c);
        }
        (F64x8(s), F64x8(c))
    }

    /// `sin x` lane by lane.
    #[inline(always)]
    pub fn sin(self) -> F64x8 {
        self.sin_cos().0
    }

    /// `cos x` lane by lane.
    #[inline(always)]
    pub fn cos(self) -> F64x8 {
        self.sin_cos().1
    }

    /// `eˣ` lane by lane (error bound in the [module docs](self)).
    #[inline(always)]
    pub fn exp(self) -> F64x8 {
        self.map(exp)
    }
}

/// The largest `|x|` reduced by the branch-free Cody–Waite path: the quadrant count `q` stays
/// below 2²⁰, so `q` times each 33-bit part of π/2 is exact. Larger arguments use the library.
pub const REDUCTION_LIMIT: f64 = 1_572_864.0; // 1.5 · 2²⁰

/// `|x| > REDUCTION_LIMIT` or NaN: the lanes the library computes.
#[inline(always)]
fn beyond_reduction(x: f64) -> bool {
    x.abs() > REDUCTION_LIMIT || x.is_nan()
}

/// 1.5·2⁵²: adding it rounds a double of magnitude below 2⁵¹ to an integer, whose low bits
/// land in the low mantissa bits.
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// 2/π.
const INV_PIO2: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
/// π/2 = PIO2_1 + PIO2_2 + PIO2_3 + PIO2_3T, the first three with 33 significant bits
/// (fdlibm's `pio2_1`, `pio2_2`, `pio2_3`, `pio2_3t`).
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000);
const PIO2_3T: f64 = f64::from_bits(0x397B_839A_2520_49C1);

/// fdlibm `__kernel_sin` coefficients (|error of the polynomial| < 2⁻⁵⁸ on |r| ≤ π/4).
const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);
/// fdlibm `__kernel_cos` coefficients.
const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);

/// `a + b = s + e` exactly (Knuth's two-sum); returns `e` for `s = a + b`.
#[inline(always)]
fn two_sum_err(a: f64, b: f64, s: f64) -> f64 {
    let bb = s - a;
    (a - (s - bb)) + (b - bb)
}

/// Flip the sign of `v` when `flip` is true (a bit operation: vectorises, keeps −0).
#[inline(always)]
fn flip_sign(v: f64, flip: bool) -> f64 {
    f64::from_bits(v.to_bits() ^ ((flip as u64) << 63))
}

/// `(sin x, cos x)` by the branch-free path, valid for `|x| ≤ REDUCTION_LIMIT`.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    // sin is odd, cos even: reduce |x| ≥ 0 and put the sign back at the end (sin(−0) = −0).
    let ax = x.abs();
    let yq = ax * INV_PIO2 + MAGIC;
    let q = yq - MAGIC;
    let quadrant = yq.to_bits() & 3;
    // r + y = ax − q π/2: the first product and difference are exact, the others carry their
    // rounding errors into the tail y.
    let r0 = ax - q * PIO2_1;
    let w2 = q * PIO2_2;
    let r1 = r0 - w2;
    let e1 = two_sum_err(r0, -w2, r1);
    let w3 = q * PIO2_3;
    let r2 = r1 - w3;
    let e2 = two_sum_err(r1, -w3, r2);
    let lo = (e1 + e2) - q * PIO2_3T;
    let r = r2 + lo;
    let y = lo - (r - r2);
    // fdlibm's kernels with the tail y.
    let z = r * r;
    let v = z * r;
    let ps = z.mul_add(z.mul_add(z.mul_add(z.mul_add(S6, S5), S4), S3), S2);
    let sr = r - (z.mul_add((-v).mul_add(ps, 0.5 * y), -y) - v * S1);
    let w = z * z;
    let pc = z
        .mul_add(z.mul_add(C3, C2), C1)
        .mul_add(z, (w * w) * z.mul_add(z.mul_add(C6, C5), C4));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cr = one_minus + (((1.0 - one_minus) - hz) + z.mul_add(pc, -(r * y)));
    // quadrant k: sin x = (sin r, cos r, −sin r, −cos r)[k], cos x = (cos r, −sin r, −cos r, sin r)[k]
    let odd = quadrant & 1 == 1;
    let s = if odd { cr } else { sr };
    let c = if odd { sr } else { cr };
    let s = flip_sign(s, (quadrant & 2 == 2) != x.is_sign_negative());
    let c = flip_sign(c, (quadrant + 1) & 2 == 2);
    (s, c)
}

/// The lanes whose argument is beyond [`REDUCTION_LIMIT`] (or not finite), by the library.
#[cold]
#[inline(never)]
fn library_sin_cos(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    for i in 0..LANES {
        if beyond_reduction(x[i]) {
            (s[i], c[i]) = x[i].sin_cos();
        }
    }
}

/// `(sin x, cos x)` for one `f64`: the same bits as one lane of [`F64x8::sin_cos`].
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if beyond_reduction(x) {
        x.sin_cos()
    } else {
        sin_cos_reduced(x)
    }
}

/// ln 2 = LN2_HI + LN2_LO, LN2_HI with 32 significant bits (fdlibm's `ln2HI`, `ln2LO`).
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// fdlibm `e_exp.c` coefficients of the rational kernel.
const P1: f64 = f64::from_bits(0x3FC5_5555_5555_553E);
const P2: f64 = f64::from_bits(0xBF66_C16C_16BE_BD93);
const P3: f64 = f64::from_bits(0x3F11_566A_AF25_DE2C);
const P4: f64 = f64::from_bits(0xBEBB_BD41_C5D2_6BF1);
const P5: f64 = f64::from_bits(0x3E66_3769_72BE_A4D0);

/// `2^k` for an integer-valued `k` with `−1022 ≤ k ≤ 1023`, built from its bits.
#[inline(always)]
fn pow2(k: f64) -> f64 {
    f64::from_bits((k + (1023.0 + MAGIC)).to_bits() << 52)
}

/// `eˣ` for one `f64`, branch-free: the same bits as one lane of [`F64x8::exp`].
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // Clamp (NaN stays NaN: both comparisons are false): e^710 overflows, e^−746 rounds to 0.
    let x = if x > 710.0 { 710.0 } else { x };
    let x = if x < -746.0 { -746.0 } else { x };
    let k = (x * LOG2_E + MAGIC) - MAGIC;
    let hi = x - k * LN2_HI; // exact: k has at most 11 bits, LN2_HI 32
    let lo = k * LN2_LO;
    let r = hi - lo;
    let t = r * r;
    let c = r - t * t.mul_add(t.mul_add(t.mul_add(t.mul_add(P5, P4), P3), P2), P1);
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2^k in two normal factors, so that results near overflow and in the subnormal range
    // round once.
    let k1 = (0.5 * k + MAGIC) - MAGIC;
    let k2 = k - k1;
    y * pow2(k1) * pow2(k2)
}

/// `cos θ` without a library call, for the curl-noise field: θ = qπ + r with q the nearest integer to
/// θ/π (a two-part Cody–Waite reduction, exact in its first product for |q| < 2²⁰), then
/// `(−1)^q cos r` by a degree-7 polynomial in r² on |r| ≤ π/2. The error is below 3·10⁻¹⁵
/// for |θ| ≲ 10⁵ (absolute, not in ulps: use [`F64x8::cos`] for a bound relative to the
/// value); every operation is an IEEE add, multiply, fused multiply-add or bit operation, so
/// the result is the same bits on every x86-64 (see the [module docs](self)).
#[inline(always)]
pub fn cos_fast(theta: f64) -> f64 {
    // π = PI_HI + PI_LO, PI_HI with 33 significant bits (fdlibm's 2·pio2_1, 2·pio2_1t).
    const PI_HI: f64 = f64::from_bits(0x4009_21fb_5440_0000);
    const PI_LO: f64 = f64::from_bits(0x3de0_b461_1a62_6331);
    let yq = theta * std::f64::consts::FRAC_1_PI + MAGIC;
    let q = yq - MAGIC;
    let r = (theta - q * PI_HI) - q * PI_LO;
    let z = r * r;
    // cos r ≈ P(r²), P of degree 7 fitted to cos √z on [0, π²/4] (Chebyshev, near-minimax:
    // |P(r²) − cos r| < 2.2·10⁻¹⁵), Horner from the top, one rounding per step.
    let mut p: f64 = -1.100_795_657_303_451_9e-11;
    p = p.mul_add(z, 2.085_831_802_290_141e-9);
    p = p.mul_add(z, -2.755_693_543_158_211_7e-7);
    p = p.mul_add(z, 2.480_158_287_037_298_5e-5);
    p = p.mul_add(z, -1.388_888_886_108_718_3e-3);
    p = p.mul_add(z, 4.166_666_666_580_973e-2);
    p = p.mul_add(z, -4.999_999_999_998_993_6e-1);
    p = p.mul_add(z, 9.999_999_999_999_981e-1);
    // (2⁵¹ + q) sits in the low mantissa bits of yq, so its lowest bit is the parity of q.
    f64::from_bits(p.to_bits() ^ (yq.to_bits() << 63))
}

/// The instruction set [`dispatch`] runs on this CPU: `"avx512f"`, `"avx2+fma"` or `"sse2"`.
pub fn instruction_set() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            return "avx512f";
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            return "avx2+fma";
        }
        "sse2"
    }
    #[cfg(not(target_arch = "x86_64"))]
    "baseline"
}

/// Run `f` compiled for the widest instruction set this CPU has (AVX-512F, AVX2+FMA, or the
/// build's baseline), detected at run time. For the lane loops inside `f` to be compiled for
/// that instruction set they must be inlined into it: mark the closure `#[inline(always)]`
/// and the functions it calls `#[inline(always)]` (every [`F64x8`] operation is). Code that is
/// not inlined runs at the baseline, correct but narrower. The results are the same bits on
/// every path (a fused multiply-add is only the explicit `f64::mul_add`, rounded once on every
/// path; none is formed from `a * b + c`).
///
/// ```
/// use stepwise::simd::{dispatch, F64x8};
/// let x = F64x8::from_fn(|i| i as f64);
/// let (s, c) = dispatch(#[inline(always)] || x.sin_cos());
/// assert!((s.0[3] - 3f64.sin()).abs() < 1e-15 && (c.0[3] - 3f64.cos()).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { run_avx512(f) };
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { run_avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn run_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite doubles of the same sign region
    /// (ordered by their bit patterns).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let b = v.to_bits() as i64;
            if b < 0 { i64::MIN - b } else { b }
        };
        key(a).abs_diff(key(b))
    }

    /// Deterministic test arguments: a spread over several decades, the doubles next to
    /// multiples of π/2 (where reduction cancels), tiny and signed-zero arguments.
    fn trig_points() -> Vec<f64> {
        let mut v = Vec::new();
        let mut s: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for decade in -8..7 {
            let scale = 10f64.powi(decade);
            for _ in 0..20_000 {
                let u = next();
                v.push((2.0 * u - 1.0) * scale);
            }
        }
        for k in 1..20_000i64 {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            v.extend([m, m.next_up(), m.next_down(), -m]);
        }
        for k in [1e5, 3e5, 1e6, 1.5e6] {
            let m = (k / std::f64::consts::FRAC_PI_2).round() * std::f64::consts::FRAC_PI_2;
            v.extend([m, m.next_up(), m.next_down()]);
        }
        v.extend([
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            1e-300,
            REDUCTION_LIMIT,
            -REDUCTION_LIMIT,
            REDUCTION_LIMIT.next_up(),
            1e7,
            -3e12,
            1e22,
            f64::MAX,
        ]);
        v
    }

    #[test]
    fn sin_cos_within_one_ulp_of_the_library_over_many_points() {
        let pts = trig_points();
        let (mut ws, mut wc) = (0, 0);
        for chunk in pts.chunks(LANES) {
            let mut a = [0.0; LANES];
            a[..chunk.len()].copy_from_slice(chunk);
            let (s, c) = F64x8(a).sin_cos();
            for (i, &x) in chunk.iter().enumerate() {
                let (es, ec) = x.sin_cos();
                let (us, uc) = (ulps(s.0[i], es), ulps(c.0[i], ec));
                assert!(
                    us <= 1 && uc <= 1,
                    "x = {x:e}: sin {} vs {es}, cos {} vs {ec}",
                    s.0[i],
                    c.0[i]
                );
                ws = ws.max(us);
                wc = wc.max(uc);
                // the scalar function is the same code: the same bits
                assert_eq!(sin_cos(x).0.to_bits(), s.0[i].to_bits());
                assert_eq!(sin_cos(x).1.to_bits(), c.0[i].to_bits());
            }
        }
        assert!(ws <= 1 && wc <= 1);
    }

    #[test]
    fn sin_cos_edge_cases() {
        let (s, c) = F64x8([
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            -f64::INFINITY,
            1e300,
            -5e-324,
            1.0,
        ])
        .sin_cos();
        assert_eq!(s.0[0].to_bits(), 0.0f64.to_bits());
        assert_eq!(s.0[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(
            (c.0[0].to_bits(), c.0[1].to_bits()),
            (1f64.to_bits(), 1f64.to_bits())
        );
        for i in 2..5 {
            assert!(s.0[i].is_nan() && c.0[i].is_nan());
        }
        assert_eq!(s.0[5].to_bits(), 1e300f64.sin().to_bits());
        assert_eq!(s.0[6].to_bits(), (-5e-324f64).to_bits());
    }

    #[test]
    fn exp_within_one_ulp_of_the_library() {
        let mut worst = 0;
        let mut x: f64 = -745.0;
        while x < 709.7 {
            for d in [0.0, 1e-9, 0.123_456_789] {
                let v = x + d;
                let e = v.exp();
                let u = ulps(exp(v), e);
                if e >= f64::MIN_POSITIVE {
                    assert!(u <= 1, "exp({v}) = {} vs {e}", exp(v));
                    worst = worst.max(u);
                } else {
                    // subnormal results: within one unit of the subnormal spacing
                    assert!((exp(v) - e).abs() <= 5e-324, "exp({v}) = {} vs {e}", exp(v));
                }
            }
            x += 0.0137;
        }
        for v in [
            0.0, -0.0, 1e-300, -1e-300, 1e-10, 0.5, 1.0, -1.0, 709.78, -708.39,
        ] {
            assert!(ulps(exp(v), v.exp()) <= 1, "exp({v})");
        }
        assert_eq!(exp(710.0).to_bits(), f64::INFINITY.to_bits());
        assert_eq!(exp(f64::INFINITY).to_bits(), f64::INFINITY.to_bits());
        assert_eq!(exp(-746.0).to_bits(), 0);
        assert_eq!(exp(f64::NEG_INFINITY).to_bits(), 0);
        assert!(exp(f64::NAN).is_nan());
        assert!(worst <= 1);
        let lanes = F64x8::from_fn(|i| i as f64 - 3.5).exp();
        for i in 0..LANES {
            assert_eq!(lanes.0[i].to_bits(), exp(i as f64 - 3.5).to_bits());
        }
    }

    #[test]
    fn dispatch_gives_the_same_bits_as_the_baseline() {
        let x = F64x8::from_fn(|i| 0.37 * i as f64 - 1.1);
        let base = (x.sin_cos(), x.exp(), x.mul_add(x, x) / (x + 3.0));
        let fast = dispatch(
            #[inline(always)]
            || (x.sin_cos(), x.exp(), x.mul_add(x, x) / (x + 3.0)),
        );
        assert_eq!(format!("{base:?}"), format!("{fast:?}"));
        assert!(["avx512f", "avx2+fma", "sse2", "baseline"].contains(&instruction_set()));
    }

    #[test]
    fn cos_fast_matches_the_library_cosine() {
        let mut worst: f64 = 0.0;
        for i in -200_000..200_000 {
            let th = f64::from(i) * 1.000_37e-3 + 0.25 * f64::from(i % 7);
            worst = worst.max((cos_fast(th) - th.cos()).abs());
        }
        assert!(worst < 1e-14, "{worst}");
    }
}
