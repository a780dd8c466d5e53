//! `sin` and `cos` of one angle together, inline and branch-free for the angles a model meets.
//!
//! The planar arm needs the sine and cosine of every link angle at every RK4 stage; the C
//! library's `sincos` was a third of the simulator's time (it saves and restores the rounding
//! mode on each call and cannot be inlined). Here: Cody-Waite reduction `x = k pi/2 + r`,
//! `|r| <= pi/4`, with `pi/2` split in three parts (33 + 33 + 53 bits, so that `k` times each of
//! the first two is exact for `|k| < 2^20`), then Taylor polynomials in `r` to degree 17 (sine)
//! and 18 (cosine), whose truncation error is below 1e-19 on `|r| <= pi/4`. Arguments beyond
//! `|x| < 1e6` (and non-finite ones) go to the C library. Agreement with it is tested to 2 ulp
//! of the larger of the value and 2^-30, i.e. to rounding.

/// `pi/2` to 33 bits (exact times any `|k| < 2^20`).
const PIO2_HI: f64 = f64::from_bits(0x3ff9_21fb_5440_0000);
/// The next 33 bits of `pi/2`.
const PIO2_MID: f64 = f64::from_bits(0x3dd0_b461_1a60_0000);
/// The rest of `pi/2` rounded to 53 bits.
const PIO2_LO: f64 = f64::from_bits(0x3ba3_198a_2e03_7073);
/// `2/pi` rounded.
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// Adding and subtracting `1.5 * 2^52` rounds to the nearest integer (ties to even) for
/// `|v| < 2^51` without a library call (`f64::round` is one without SSE4.1).
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// Largest `|x|` reduced here; beyond it the C library's reduction is used.
const REDUCED_LIMIT: f64 = 1e6;

/// Taylor coefficients `(-1)^n / (2n+1)!` of `sin r = r + r^3 (S3 + r^2 (S5 + ...))`.
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5040.0;
const S9: f64 = 1.0 / 362_880.0;
const S11: f64 = -1.0 / 39_916_800.0;
const S13: f64 = 1.0 / 6_227_020_800.0;
const S15: f64 = -1.0 / 1_307_674_368_000.0;
const S17: f64 = 1.0 / 355_687_428_096_000.0;
/// Taylor coefficients `(-1)^n / (2n)!` of `cos r = 1 - r^2/2 + r^4 (C4 + r^2 (C6 + ...))`.
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;
const C8: f64 = 1.0 / 40_320.0;
const C10: f64 = -1.0 / 3_628_800.0;
const C12: f64 = 1.0 / 479_001_600.0;
const C14: f64 = -1.0 / 87_178_291_200.0;
const C16: f64 = 1.0 / 20_922_789_888_000.0;
const C18: f64 = -1.0 / 6_402_373_705_728_000.0;

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // NaN fails the test too and goes to the library.
    if x.abs() < REDUCED_LIMIT {
        reduced(x)
    } else {
        x.sin_cos()
    }
}

/// `(sin x_i, cos x_i)` for every element: one straight branch-free pass when every argument is
/// in the reduced range, so that the independent evaluations overlap (or share SIMD lanes).
#[inline]
pub fn sin_cos_n<const N: usize>(x: &[f64; N]) -> ([f64; N], [f64; N]) {
    let (mut sin, mut cos) = ([0.0; N], [0.0; N]);
    if x.iter().all(|v| v.abs() < REDUCED_LIMIT) {
        for i in 0..N {
            (sin[i], cos[i]) = reduced(x[i]);
        }
    } else {
        for i in 0..N {
            (sin[i], cos[i]) = sin_cos(x[i]);
        }
    }
    (sin, cos)
}

/// Largest `|delta|` that [`sin_cos_offset`] takes (rad): its polynomials' truncation errors are
/// then below `1e-20` of `sin delta` and `2e-19` absolute for `1 - cos delta`.
pub const OFFSET_LIMIT: f64 = 0.0625;

/// `(sin(a + delta), cos(a + delta))` from `(sin a, cos a)` for `|delta| <= OFFSET_LIMIT`, by the
/// angle-addition identities: `sin delta` and `1 - cos delta` are Taylor polynomials of degree 9
/// and 8, about half of [`sin_cos`]'s operations, and the two small corrections are added to
/// `sin a` and `cos a` last so that their rounding stays at the result's last place. For the
/// stages of an integration step, whose angles move little from the step's start.
#[inline]
pub fn sin_cos_offset(sin_a: f64, cos_a: f64, delta: f64) -> (f64, f64) {
    let z = delta * delta;
    let sin_d = delta + delta * z * ((S3 + z * S5) + z * z * (S7 + z * S9));
    // 1 - cos delta = z/2 - z^2 (C4 + z C6 + z^2 C8).
    let one_minus_cos_d = 0.5 * z - z * z * ((C4 + z * C6) + z * z * C8);
    (
        sin_a + (cos_a * sin_d - sin_a * one_minus_cos_d),
        cos_a - (sin_a * sin_d + cos_a * one_minus_cos_d),
    )
}

/// `(sin x, cos x)` for `|x| < REDUCED_LIMIT`, without a branch.
#[inline]
fn reduced(x: f64) -> (f64, f64) {
    let t = x * TWO_OVER_PI + ROUNDER;
    // t = 1.5 2^52 + k with unit last place: the low bits of t are k mod 4 (quadrant n).
    let n = t.to_bits();
    let k = t - ROUNDER;
    // x - k PIO2_HI is exact (Sterbenz), k PIO2_MID is exact.
    let r = ((x - k * PIO2_HI) - k * PIO2_MID) - k * PIO2_LO;
    let (s, c) = kernel(r);
    // (s, c), (c, -s), (-s, -c), (-c, s) for n = 0..3, by bit masks.
    let odd = (n & 1).wrapping_neg();
    let (s, c) = (s.to_bits(), c.to_bits());
    let a = (s & !odd) | (c & odd);
    let b = (c & !odd) | (s & odd);
    let sin_sign = (n & 2) << 62;
    let cos_sign = (n.wrapping_add(1) & 2) << 62;
    (f64::from_bits(a ^ sin_sign), f64::from_bits(b ^ cos_sign))
}

/// `(sin r, cos r)` for `|r| <= pi/4`.
#[inline]
fn kernel(r: f64) -> (f64, f64) {
    // Estrin's scheme: the same polynomials in a shallower dependency chain than Horner's.
    let z = r * r;
    let (z2, z4) = (z * z, z * z * z * z);
    let ps = (S3 + z * S5) + z2 * (S7 + z * S9) + z4 * ((S11 + z * S13) + z2 * (S15 + z * S17));
    let sin = r + r * z * ps;
    let pc = (C4 + z * C6) + z2 * (C8 + z * C10) + z4 * ((C12 + z * C14) + z2 * (C16 + z * C18));
    // 1 - r^2/2 loses the low bits of r^2/2; (1 - w) - hz recovers them exactly.
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos = w + (((1.0 - w) - hz) + z * z * pc);
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `|got - want|` in units of the last place of `max(|want|, 2^-30)`.
    fn ulps(got: f64, want: f64) -> f64 {
        let scale = want.abs().max(2f64.powi(-30));
        (got - want).abs() / (scale * f64::EPSILON)
    }

    fn check(x: f64, worst: &mut f64) {
        let (s, c) = sin_cos(x);
        let (ls, lc) = x.sin_cos();
        let e = ulps(s, ls).max(ulps(c, lc));
        assert!(
            e <= 2.0,
            "sin_cos({x:e}) = ({s:e}, {c:e}), library ({ls:e}, {lc:e}): {e} ulp"
        );
        *worst = worst.max(e);
    }

    /// A fixed pseudo-random sequence in [0, 1) (xorshift).
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn an_offset_angle_agrees_with_the_library_to_rounding() {
        let mut unit = uniform(0x2545_f491_4f6c_dd1d);
        let mut worst = 0.0f64;
        for _ in 0..20_000 {
            // Angles and offsets in steps of 2^-40, so that a + delta is exact.
            let on_grid = |x: f64| (x * 2f64.powi(40)).round() / 2f64.powi(40);
            let a = on_grid((unit() - 0.5) * 20.0);
            let delta = on_grid((unit() * 2.0 - 1.0) * OFFSET_LIMIT);
            let (s, c) = sin_cos_offset(a.sin(), a.cos(), delta);
            let (ls, lc) = (a + delta).sin_cos();
            // Absolute, in units of 2^-53: the inputs sin a, cos a carry half an ulp each.
            let e = (s - ls).abs().max((c - lc).abs()) / f64::EPSILON;
            assert!(
                e <= 2.0,
                "a = {a:e}, delta = {delta:e}: ({s:e}, {c:e}) vs ({ls:e}, {lc:e}), {e}"
            );
            worst = worst.max(e);
        }
        // Zero offset returns the inputs themselves.
        assert_eq!(
            sin_cos_offset(0.3f64.sin(), 0.3f64.cos(), 0.0),
            (0.3f64.sin(), 0.3f64.cos())
        );
        assert!(worst > 0.0);
    }

    #[test]
    fn split_of_pi_over_two_sums_to_it() {
        assert_eq!(PIO2_HI + PIO2_MID, std::f64::consts::FRAC_PI_2);
        assert!((PIO2_HI.to_bits() & 0x000f_ffff) == 0 && (PIO2_MID.to_bits() & 0x000f_ffff) == 0);
        // pi/2 - FRAC_PI_2 = 6.123233995736766e-17 (= cos(FRAC_PI_2)); the parts carry it.
        let rest = ((PIO2_HI - std::f64::consts::FRAC_PI_2) + PIO2_MID) + PIO2_LO;
        assert!((rest - 6.123233995736766e-17).abs() < 1e-31, "{rest:e}");
    }

    #[test]
    fn agrees_with_the_library_to_rounding() {
        let mut worst = 0.0f64;
        // A fixed pseudo-random sequence over several ranges, and the neighbourhoods of k pi/4.
        let mut unit = uniform(0x9e37_79b9_7f4a_7c15);
        for range in [1e-8, 1e-3, 1.0, std::f64::consts::PI, 10.0, 1e3, 1e5, 9.9e5] {
            for _ in 0..200_000 {
                check((2.0 * unit() - 1.0) * range, &mut worst);
            }
        }
        for k in -2000..=2000 {
            let centre = f64::from(k) * std::f64::consts::FRAC_PI_4;
            let mut x = centre;
            for _ in 0..8 {
                check(x, &mut worst);
                check(-x, &mut worst);
                x = f64::from_bits(x.to_bits() + 1);
            }
        }
        for x in [0.0, -0.0, f64::MIN_POSITIVE, 1e-300, 0.5, 1.0] {
            check(x, &mut worst);
        }
        eprintln!("largest difference to the C library: {worst:.3} ulp");
    }

    #[test]
    fn the_array_form_equals_the_scalar_form() {
        let xs = [0.3, -2.9, 7.5, 1e5, -0.0];
        let (s, c) = sin_cos_n(&xs);
        let with_large = [0.3, 2e6, f64::NAN];
        let (sl, cl) = sin_cos_n(&with_large);
        for i in 0..xs.len() {
            assert_eq!((s[i], c[i]), sin_cos(xs[i]));
        }
        assert_eq!((sl[0], cl[0]), sin_cos(0.3));
        assert_eq!((sl[1], cl[1]), 2e6f64.sin_cos());
        assert!(sl[2].is_nan() && cl[2].is_nan());
    }

    #[test]
    fn large_and_non_finite_arguments_go_to_the_library() {
        for x in [1e6, -3.3e7, 1e300] {
            assert_eq!(sin_cos(x), x.sin_cos());
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn odd_sine_even_cosine_unit_circle() {
        for i in 0..10_000 {
            let x = f64::from(i) * 0.0137 - 50.0;
            let (s, c) = sin_cos(x);
            let (sn, cn) = sin_cos(-x);
            assert_eq!((s, c), (-sn, cn));
            assert!((s * s + c * c - 1.0).abs() < 4.0 * f64::EPSILON);
        }
    }
}
