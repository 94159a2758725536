//! The per-coordinate sum of the Laplace marginal, compiled through `pulp`
//! for the best instruction set found at run time (AVX-512, AVX2/FMA, or
//! scalar) and written as independent lanes so that the compiler vectorises
//! it: the coordinates are stored struct-of-arrays in [`super::LaplaceCache`],
//! padded to a multiple of [`LANES`] with zero-weight entries.
//!
//! For coordinate `i` (not in the null space), with `a_i = |q_i| / sqrt(2 mu_i)`
//! and `c_i = r_i / sqrt(2 mu_i)` cached, the two arguments of MATH.md
//! section 5 are `z = c_i lambda -+ a_i / sigma` and the coordinate adds
//! `ln(erfcx(z_-) + erfcx(z_+))` ([`ln_erfcx_pair`]).
//!
//! Each coordinate is a long chain of dependent operations (two divisions,
//! two polynomials, `exp`, a third division and `ln`), so the main loop
//! takes [`GROUP`] vectors of [`LANES`] coordinates at once: their chains are
//! independent and interleave in the out-of-order core (about 10% faster
//! than one vector at a time at `p = 71` on an AVX-512 machine, best of
//! repeated runs; three at a time was no faster); leftover vectors run one
//! by one.

use crate::numeric::ln_erfcx_pair;

/// Coordinates per vector (eight doubles: one AVX-512 register, two AVX2
/// ones); the cached arrays are padded to a multiple of it.
pub(super) const LANES: usize = 8;
const _: () = assert!(LANES.is_power_of_two());
/// Vectors per iteration of the main loop.
const GROUP: usize = 2;

/// `(sum_i w_i ln(erfcx(z_i-) + erfcx(z_i+)), min_i arg_i)` over the padded
/// arrays (`a`, `c`, `w` of the same length, a multiple of [`LANES`]), where
/// `arg_i` is the argument of the logarithm (see [`ln_erfcx_pair`]): if its
/// minimum is below `f64::MIN_POSITIVE`, or the sum is not finite, the sum
/// is not to be trusted.
pub(super) fn ln_erfcx_sums(
    a: &[f64],
    c: &[f64],
    w: &[f64],
    lambda: f64,
    inv_sigma: f64,
) -> (f64, f64) {
    // the instruction set, detected once
    static ARCH: std::sync::OnceLock<pulp::Arch> = std::sync::OnceLock::new();
    ARCH.get_or_init(pulp::Arch::new).dispatch(Sums {
        a,
        c,
        w,
        lambda,
        inv_sigma,
    })
}

/// The arguments of [`ln_erfcx_sums`], for [`pulp::WithSimd`].
struct Sums<'a> {
    a: &'a [f64],
    c: &'a [f64],
    w: &'a [f64],
    lambda: f64,
    inv_sigma: f64,
}

/// One coordinate: `(w ln(erfcx(z_-) + erfcx(z_+)), arg)`.
#[inline(always)]
fn term(a: f64, c: f64, w: f64, lambda: f64, inv_sigma: f64) -> (f64, f64) {
    let u = a * inv_sigma;
    let v = c * lambda;
    let (ln_sum, arg) = ln_erfcx_pair(v - u, v + u);
    (w * ln_sum, arg)
}

impl pulp::WithSimd for Sums<'_> {
    type Output = (f64, f64);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> (f64, f64) {
        let Self {
            a,
            c,
            w,
            lambda,
            inv_sigma,
        } = self;
        let (a, _) = a.as_chunks::<LANES>();
        let (c, _) = c.as_chunks::<LANES>();
        let (w, _) = w.as_chunks::<LANES>();
        let (a_groups, a_rest) = a.as_chunks::<GROUP>();
        let (c_groups, c_rest) = c.as_chunks::<GROUP>();
        let (w_groups, w_rest) = w.as_chunks::<GROUP>();
        let mut acc = [[0.0f64; LANES]; GROUP];
        let mut low = [[f64::INFINITY; LANES]; GROUP];
        for ((a, c), w) in a_groups.iter().zip(c_groups).zip(w_groups) {
            for l in 0..LANES {
                // the inner loop is unrolled, so the GROUP chains sit side by side
                for j in 0..GROUP {
                    let t = term(a[j][l], c[j][l], w[j][l], lambda, inv_sigma);
                    acc[j][l] += t.0;
                    low[j][l] = low[j][l].min(t.1);
                }
            }
        }
        for ((a, c), w) in a_rest.iter().zip(c_rest).zip(w_rest) {
            for l in 0..LANES {
                let t = term(a[l], c[l], w[l], lambda, inv_sigma);
                acc[0][l] += t.0;
                low[0][l] = low[0][l].min(t.1);
            }
        }
        // fold the groups lane by lane, then the lanes as a tree (short
        // dependency chains; the order is fixed, so results do not depend on
        // the instruction set)
        let mut sum = [0.0f64; LANES];
        let mut min = [f64::INFINITY; LANES];
        for l in 0..LANES {
            for j in 0..GROUP {
                sum[l] += acc[j][l];
                min[l] = min[l].min(low[j][l]);
            }
        }
        let mut width = LANES / 2;
        while width > 0 {
            for l in 0..width {
                sum[l] += sum[l + width];
                min[l] = min[l].min(min[l + width]);
            }
            width /= 2;
        }
        (sum[0], min[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pulp::Simd;

    /// The scalar, AVX2 and AVX-512 compilations of the sum give the same
    /// bits (same operations in the same order, fused multiply-adds
    /// everywhere), so results do not depend on the machine.
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let n = 5 * LANES;
        let a: Vec<f64> = (0..n).map(|i| 0.37 * i as f64 % 5.0).collect();
        let c: Vec<f64> = (0..n).map(|i| 0.05 + 0.21 * i as f64 % 3.0).collect();
        let w: Vec<f64> = (0..n).map(|i| if i < n - 3 { 1.0 } else { 0.0 }).collect();
        let op = || Sums {
            a: &a,
            c: &c,
            w: &w,
            lambda: 1.3,
            inv_sigma: 2.1,
        };
        let dispatched = ln_erfcx_sums(&a, &c, &w, 1.3, 2.1);
        let mut all = vec![pulp::Scalar::new().vectorize(op())];
        #[cfg(target_arch = "x86_64")]
        {
            if let Some(simd) = pulp::x86::V3::try_new() {
                all.push(Simd::vectorize(simd, op()));
            }
            if let Some(simd) = pulp::x86::V4::try_new() {
                all.push(Simd::vectorize(simd, op()));
            }
        }
        for (sum, min) in all {
            assert_eq!(sum.to_bits(), dispatched.0.to_bits());
            assert_eq!(min.to_bits(), dispatched.1.to_bits());
        }
        assert!(dispatched.0.is_finite() && dispatched.1 > 0.0);
    }
}
