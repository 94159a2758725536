//! The per-coordinate sum of the Laplace marginal, compiled through `pulp`
//! for the best instruction set found at run time (AVX-512, AVX2/FMA, or
//! scalar) and written as independent lanes so that the compiler vectorises
//! it: the coordinates are stored struct-of-arrays in [`super::LaplaceCache`],
//! padded to a multiple of [`LANES`] with zero-weight entries.
//!
//! For coordinate `i` (not in the null space), with `a_i = |q_i| / sqrt(2 mu_i)`
//! and `b_i = r_i / sqrt(2 mu_i)` cached, the two arguments of MATH.md
//! section 5 are `z = b_i lambda -+ a_i / sigma` and the coordinate adds
//! `ln(erfcx(z_-) + erfcx(z_+))` ([`ln_erfcx_pair`]).

use crate::marginal::special::kernels::ln_erfcx_pair;

/// SIMD lanes of the sum (eight doubles: one AVX-512 register, two AVX2 ones).
pub(super) const LANES: usize = 16;

/// `(sum_i w_i ln(erfcx(z_i-) + erfcx(z_i+)), min_i arg_i)` over the padded
/// arrays (`a`, `b`, `w` of the same length, a multiple of [`LANES`]), where
/// `arg_i` is the argument of the logarithm (see [`ln_erfcx_pair`]): if its
/// minimum is below `f64::MIN_POSITIVE` the sum is not to be trusted.
pub(super) fn ln_erfcx_sums(
    a: &[f64],
    b: &[f64],
    w: &[f64],
    lambda: f64,
    inv_sigma: f64,
) -> (f64, f64) {
    pulp::Arch::new().dispatch(Sums {
        a,
        b,
        w,
        lambda,
        inv_sigma,
    })
}

/// The arguments of [`ln_erfcx_sums`], for [`pulp::WithSimd`].
struct Sums<'a> {
    a: &'a [f64],
    b: &'a [f64],
    w: &'a [f64],
    lambda: f64,
    inv_sigma: f64,
}

impl pulp::WithSimd for Sums<'_> {
    type Output = (f64, f64);
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> (f64, f64) {
        let Self {
            a,
            b,
            w,
            lambda,
            inv_sigma,
        } = self;
        let (a, _) = a.as_chunks::<LANES>();
        let (b, _) = b.as_chunks::<LANES>();
        let (w, _) = w.as_chunks::<LANES>();
        let mut acc = [0.0f64; LANES];
        let mut low = [f64::INFINITY; LANES];
        for ((a, b), w) in a.iter().zip(b).zip(w) {
            for l in 0..LANES {
                let u = a[l] * inv_sigma;
                let v = b[l] * lambda;
                let (ln_sum, arg) = ln_erfcx_pair(v - u, v + u);
                acc[l] = w[l].mul_add(ln_sum, acc[l]);
                low[l] = low[l].min(arg);
            }
        }
        (
            acc.iter().sum(),
            low.iter().fold(f64::INFINITY, |m, &x| m.min(x)),
        )
    }
}
