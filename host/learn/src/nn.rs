//! A small actor-critic MLP (`d → 64 → 64 → actions + 1`, tanh), its backward pass and Adam.
//!
//! Hand-written over the crate's `gemm` module (our kernel, bit for bit `matrixmultiply`'s
//! fused sgemm) because, for these sizes, `matrixmultiply` was faster per PPO minibatch than
//! candle (0.9 ms vs 1.3 ms in the pilot) and builds in seconds instead of minutes; the
//! gradients are checked against finite differences in the tests.
//!
//! The network is one trunk with a joint output layer: the first `actions` outputs are the
//! policy's logits, the last is the value. (torch-ac's `ACModel` has separate 64-unit actor and
//! critic heads on a shared embedding; one trunk halves the work and the pilot learned with it.)
//! Parameters live in one flat vector, so gradient-norm clipping and Adam are loops over it.
//!
//! # Speed (issue 22)
//! The activations use [`tanh`], a branch-free rational approximation the compiler vectorises
//! over a slice (libm's scalar `tanhf` was half of a training run's instructions). A forward pass
//! over a few rows (the 4 environments of one step) uses `dense_rows`, a row-by-row product
//! on the weights as they are stored (it skips zero inputs); the minibatches (256 rows) and the
//! backward pass use the `gemm` module's register-blocked kernel, which reads the operands in
//! place instead of packing them and skips the observation's zero codes.

use rand::Rng;
use rand_distr::StandardNormal;

use crate::gemm::{Scratch, gemm};

/// Hidden width of both layers.
pub const HIDDEN: usize = 64;

/// Forward passes over at most this many rows use [`dense_rows`] instead of sgemm.
const SMALL_ROWS: usize = 16;

/// Beyond `±TANH_CLAMP`, `tanh` is ±1 in `f32` (to the last bit); the approximation is
/// evaluated on the clamped input.
const TANH_CLAMP: f32 = 9.0;

/// `tanh(x)` for `f32`, as Eigen computes it (`generic_fast_tanh_float`: a 13/6-degree rational
/// interpolant on `[−9, 9]`, ±1 outside), with the result clamped to `[−1, 1]` so that the
/// derivative `1 − y²` used by the backward pass is never negative.
///
/// Hand-written (ten lines) rather than a SIMD crate: written without branches, the loop in
/// [`tanh_in_place`] is vectorised by the compiler on every target, with no `unsafe` and no
/// dependency. Maximum absolute error against `f32::tanh`: `4.2e-7` (at `x ≈ ±5.77`, 7 ulp of
/// values near 1; stated as `< 5e-7`), measured by the test
/// `tanh_is_within_its_stated_error_everywhere` over every 509th `f32`, a dense sweep of
/// `[−12, 12]` and the extremes. `tanh(±∞) = ±1`, `tanh(NaN)` is NaN, `tanh(−0) = −0`.
#[must_use]
#[inline]
pub fn tanh(x: f32) -> f32 {
    // Eigen's coefficients (MathFunctionsImpl.h), odd numerator and even denominator in x².
    const A: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_5e-4,
        1.485_722_35e-5,
        5.122_297_3e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_4e-16,
    ];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_7e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    // `clamp` keeps NaN (a `max`/`min` pair would turn it into ±9).
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = A[6];
    for a in A[..6].iter().rev() {
        p = p * x2 + a;
    }
    let q = ((B[3] * x2 + B[2]) * x2 + B[1]) * x2 + B[0];
    (x * p / q).clamp(-1.0, 1.0)
}

/// [`tanh`] of every value in `v`, in place (the loop the compiler vectorises; 8 lanes where
/// the CPU has AVX2, same results: no fused multiply-add either way).
#[inline(never)] // its own entry in a profile
pub fn tanh_in_place(v: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        #[allow(unsafe_code)]
        unsafe {
            return tanh_slice_avx2(v);
        }
    }
    tanh_slice(v);
}

// Inlined into each caller so that it is compiled once per target feature set.
#[allow(clippy::inline_always)]
#[inline(always)]
fn tanh_slice(v: &mut [f32]) {
    for x in v.iter_mut() {
        *x = tanh(*x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn tanh_slice_avx2(v: &mut [f32]) {
    tanh_slice(v);
}

/// Offsets of the layers in the flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    input: usize,
    outputs: usize,
    w1: usize,
    b1: usize,
    w2: usize,
    b2: usize,
    w3: usize,
    b3: usize,
    len: usize,
}

impl Layout {
    const fn new(input: usize, outputs: usize) -> Self {
        let w1 = 0;
        let b1 = w1 + input * HIDDEN;
        let w2 = b1 + HIDDEN;
        let b2 = w2 + HIDDEN * HIDDEN;
        let w3 = b2 + HIDDEN;
        let b3 = w3 + HIDDEN * outputs;
        Self {
            input,
            outputs,
            w1,
            b1,
            w2,
            b2,
            w3,
            b3,
            len: b3 + outputs,
        }
    }
}

/// The activations of one forward pass over a batch, kept for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    /// Rows in the batch.
    pub rows: usize,
    h1: Vec<f32>,
    h2: Vec<f32>,
    /// `rows × outputs`: logits then value, per row.
    pub out: Vec<f32>,
    dz: Vec<f32>,
    dh: Vec<f32>,
    scratch: Scratch,
}

/// The MLP's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    layout: Layout,
    /// All weights and biases, flat.
    pub params: Vec<f32>,
}

impl Mlp {
    /// A network for `input` features and `outputs` outputs, initialised as torch-ac does:
    /// each unit's weights drawn from N(0, 1) and scaled to norm 1, biases 0.
    pub fn new(input: usize, outputs: usize, rng: &mut impl Rng) -> Self {
        let layout = Layout::new(input, outputs);
        let mut params = vec![0.0; layout.len];
        for (w, fan_in, fan_out) in [
            (layout.w1, input, HIDDEN),
            (layout.w2, HIDDEN, HIDDEN),
            (layout.w3, HIDDEN, outputs),
        ] {
            // Row-major `fan_in × fan_out`: unit `j`'s weights are column `j`.
            for j in 0..fan_out {
                let col: Vec<f32> = (0..fan_in).map(|_| rng.sample(StandardNormal)).collect();
                let norm = col.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
                for (i, x) in col.iter().enumerate() {
                    params[w + i * fan_out + j] = x / norm;
                }
            }
        }
        Self { layout, params }
    }

    /// Input features.
    pub const fn input(&self) -> usize {
        self.layout.input
    }

    /// Outputs per row.
    pub const fn outputs(&self) -> usize {
        self.layout.outputs
    }

    /// Number of parameters.
    pub const fn len(&self) -> usize {
        self.layout.len
    }

    /// Whether there are no parameters (never, for a built network).
    pub const fn is_empty(&self) -> bool {
        self.layout.len == 0
    }

    /// Forward pass over `rows` rows of `x` (row-major, `input` wide) into `cache`.
    pub fn forward(&self, x: &[f32], rows: usize, cache: &mut Cache) {
        let l = self.layout;
        let p = &self.params;
        cache.rows = rows;
        cache.h1.resize(rows * HIDDEN, 0.0);
        cache.h2.resize(rows * HIDDEN, 0.0);
        cache.out.resize(rows * l.outputs, 0.0);
        if rows <= SMALL_ROWS {
            let x = &x[..rows * l.input];
            dense_rows(x, &p[l.w1..l.b1], &p[l.b1..l.w2], &mut cache.h1);
            tanh_in_place(&mut cache.h1);
            dense_rows(&cache.h1, &p[l.w2..l.b2], &p[l.b2..l.w3], &mut cache.h2);
            tanh_in_place(&mut cache.h2);
            dense_rows(&cache.h2, &p[l.w3..l.b3], &p[l.b3..l.len], &mut cache.out);
            return;
        }
        let s = &mut cache.scratch;
        // The observation's codes are mostly zero; the hidden activations are not.
        let x = (x, true);
        dense_tanh(x, &p[l.w1..l.b1], &p[l.b1..l.w2], rows, &mut cache.h1, s);
        dense_tanh(
            (&cache.h1, false),
            &p[l.w2..l.b2],
            &p[l.b2..l.w3],
            rows,
            &mut cache.h2,
            s,
        );
        fill_bias(&mut cache.out, &p[l.b3..l.len]);
        let (w3, mkn) = (&p[l.w3..l.b3], (rows, HIDDEN, l.outputs));
        gemm(
            mkn,
            (&cache.h2, false, false),
            w3,
            false,
            true,
            &mut cache.out,
            s,
        );
    }

    /// Backward pass: given `d_out` (`rows × outputs`, ∂loss/∂output) for the batch of the last
    /// [`forward`](Self::forward) into `cache`, writes ∂loss/∂params into `grad` (overwritten).
    pub fn backward(&self, x: &[f32], cache: &mut Cache, d_out: &[f32], grad: &mut [f32]) {
        let l = self.layout;
        let p = &self.params;
        let rows = cache.rows;
        let (gw1, rest) = grad.split_at_mut(l.b1);
        let (gb1, rest) = rest.split_at_mut(HIDDEN);
        let (gw2, rest) = rest.split_at_mut(HIDDEN * HIDDEN);
        let (gb2, rest) = rest.split_at_mut(HIDDEN);
        let (gw3, gb3) = rest.split_at_mut(HIDDEN * l.outputs);
        let s = &mut cache.scratch;
        // Output layer.
        gemm(
            (HIDDEN, rows, l.outputs),
            (&cache.h2, true, false),
            d_out,
            false,
            false,
            gw3,
            s,
        );
        column_sums(d_out, l.outputs, gb3);
        cache.dh.resize(rows * HIDDEN, 0.0);
        let (w3, mkn) = (&p[l.w3..l.b3], (rows, l.outputs, HIDDEN));
        gemm(
            mkn,
            (d_out, false, false),
            w3,
            true,
            false,
            &mut cache.dh,
            s,
        );
        // Second hidden layer: through tanh' = 1 − h².
        tanh_back(&cache.h2, &mut cache.dh);
        gemm(
            (HIDDEN, rows, HIDDEN),
            (&cache.h1, true, false),
            &cache.dh,
            false,
            false,
            gw2,
            s,
        );
        column_sums(&cache.dh, HIDDEN, gb2);
        cache.dz.resize(rows * HIDDEN, 0.0);
        let (w2, mkn) = (&p[l.w2..l.b2], (rows, HIDDEN, HIDDEN));
        gemm(
            mkn,
            (&cache.dh, false, false),
            w2,
            true,
            false,
            &mut cache.dz,
            s,
        );
        // First hidden layer.
        tanh_back(&cache.h1, &mut cache.dz);
        gemm(
            (l.input, rows, HIDDEN),
            (x, true, true),
            &cache.dz,
            false,
            false,
            gw1,
            s,
        );
        column_sums(&cache.dz, HIDDEN, gb1);
    }
}

/// `out = tanh(x·w + b)` for `rows` rows of `x` (`sparse`: mostly zeros).
fn dense_tanh(
    (x, sparse): (&[f32], bool),
    w: &[f32],
    b: &[f32],
    rows: usize,
    out: &mut [f32],
    s: &mut Scratch,
) {
    let input = w.len() / b.len();
    fill_bias(out, b);
    gemm(
        (rows, input, b.len()),
        (x, false, sparse),
        w,
        false,
        true,
        out,
        s,
    );
    tanh_in_place(out);
}

/// `out = x·w + b` for row-major `x` (`rows × input`), `w` (`input × n`), `b` (`n`), one row at
/// a time: each input value scales one row of `w` into the output row (a loop over `n` that
/// the compiler vectorises), zero inputs (most of an observation's codes) skipped. No packing:
/// hand-written because sgemm packs both operands on every call (see the module docs). With
/// AVX2 where the CPU has it (the same sums in the same order, so the same results).
#[inline(never)] // its own entry in a profile
fn dense_rows(x: &[f32], w: &[f32], b: &[f32], out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2, checked on the line above.
        #[allow(unsafe_code)]
        unsafe {
            return dense_rows_avx2(x, w, b, out);
        }
    }
    dense_rows_any(x, w, b, out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn dense_rows_avx2(x: &[f32], w: &[f32], b: &[f32], out: &mut [f32]) {
    dense_rows_any(x, w, b, out);
}

// Inlined into each caller so that it is compiled once per target feature set.
#[allow(clippy::inline_always)]
#[inline(always)]
fn dense_rows_any(x: &[f32], w: &[f32], b: &[f32], out: &mut [f32]) {
    let n = b.len();
    let input = w.len() / n.max(1);
    for (xr, or) in x
        .chunks_exact(input.max(1))
        .zip(out.chunks_exact_mut(n.max(1)))
    {
        or.copy_from_slice(b);
        for (&xv, wr) in xr.iter().zip(w.chunks_exact(n)) {
            if xv != 0.0 {
                for (o, &wv) in or.iter_mut().zip(wr) {
                    *o += xv * wv;
                }
            }
        }
    }
}

fn fill_bias(out: &mut [f32], b: &[f32]) {
    for row in out.chunks_exact_mut(b.len()) {
        row.copy_from_slice(b);
    }
}

fn column_sums(m: &[f32], cols: usize, out: &mut [f32]) {
    out.fill(0.0);
    for row in m.chunks_exact(cols) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

fn tanh_back(h: &[f32], d: &mut [f32]) {
    for (d, h) in d.iter_mut().zip(h) {
        *d *= 1.0 - h * h;
    }
}

/// Scales `grad` so its Euclidean norm is at most `max_norm` (torch's `clip_grad_norm_`,
/// with its `1e-6`); returns the norm before clipping.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad.iter().map(|g| g * g).sum::<f32>().sqrt();
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for g in grad.iter_mut() {
            *g *= coef;
        }
    }
    norm
}

/// Adam (Kingma & Ba), with torch's defaults `β = (0.9, 0.999)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    lr: f32,
    eps: f32,
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    const B1: f32 = 0.9;
    const B2: f32 = 0.999;

    /// For `len` parameters.
    pub fn new(len: usize, lr: f32, eps: f32) -> Self {
        Self {
            lr,
            eps,
            m: vec![0.0; len],
            v: vec![0.0; len],
            t: 0,
        }
    }

    /// One update of `params` along `grad`.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32]) {
        self.t = self.t.saturating_add(1);
        let c1 = 1.0 - Self::B1.powi(self.t);
        let c2 = 1.0 - Self::B2.powi(self.t);
        let step = self.lr / c1;
        let c2_sqrt = c2.sqrt();
        for (((p, g), m), v) in params
            .iter_mut()
            .zip(grad)
            .zip(&mut self.m)
            .zip(&mut self.v)
        {
            *m = Self::B1 * *m + (1.0 - Self::B1) * g;
            *v = Self::B2 * *v + (1.0 - Self::B2) * g * g;
            // torch: p −= lr/c1 · m / (√v/√c2 + eps).
            *p -= step * *m / (v.sqrt() / c2_sqrt + self.eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A smooth loss of the outputs: `Σ w_ij · out_ij²`, with fixed weights.
    fn loss(net: &Mlp, x: &[f32], rows: usize, w: &[f32]) -> f64 {
        let mut c = Cache::default();
        net.forward(x, rows, &mut c);
        c.out
            .iter()
            .zip(w)
            .map(|(o, w)| f64::from(*w) * f64::from(*o) * f64::from(*o))
            .sum()
    }

    #[test]
    fn backward_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (input, outputs, rows) = (5, 3, 4);
        let net = Mlp::new(input, outputs, &mut rng);
        let x: Vec<f32> = (0..input * rows)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let w: Vec<f32> = (0..outputs * rows)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut c = Cache::default();
        net.forward(&x, rows, &mut c);
        let d_out: Vec<f32> = c.out.iter().zip(&w).map(|(o, w)| 2.0 * w * o).collect();
        let mut grad = vec![0.0; net.len()];
        net.backward(&x, &mut c, &d_out, &mut grad);
        let h = 1e-2_f32;
        let mut worst = 0.0_f64;
        for (i, &g) in grad.iter().enumerate() {
            let mut plus = net.clone();
            plus.params[i] += h;
            let mut minus = net.clone();
            minus.params[i] -= h;
            let fd =
                (loss(&plus, &x, rows, &w) - loss(&minus, &x, rows, &w)) / (2.0 * f64::from(h));
            let err = (fd - f64::from(g)).abs() / (1e-3 + fd.abs());
            worst = worst.max(err);
        }
        assert!(worst < 2e-2, "worst relative gradient error {worst}");
    }

    /// The error [`tanh`]'s docs state.
    const TANH_MAX_ERROR: f32 = 5e-7;

    #[test]
    fn tanh_is_within_its_stated_error_everywhere() {
        // Every 509th bit pattern (all magnitudes, subnormals to f32::MAX, both signs), a dense
        // linear sweep of [−12, 12] where tanh bends, and the extremes.
        let strided = (0..=u32::MAX).step_by(509).map(f32::from_bits);
        #[allow(clippy::cast_precision_loss)]
        let dense = (-1_200_000..=1_200_000).map(|i| i as f32 * 1e-5);
        let extremes = [
            0.0,
            f32::MIN_POSITIVE,
            1e-30,
            TANH_CLAMP,
            f32::MAX,
            f32::INFINITY,
        ];
        let extremes = extremes.into_iter().flat_map(|x| [x, -x]);
        let mut worst = (0.0_f32, 0.0_f32);
        let mut checked = 0_u64;
        for x in strided.chain(dense).chain(extremes) {
            if x.is_nan() {
                continue;
            }
            let (got, want) = (tanh(x), x.tanh());
            assert!(got.abs() <= 1.0, "tanh({x}) = {got} outside [−1, 1]");
            let err = (got - want).abs();
            if err > worst.0 {
                worst = (err, x);
            }
            checked += 1;
        }
        assert!(checked > 10_000_000, "{checked}");
        assert!(
            worst.0 < TANH_MAX_ERROR,
            "max |tanh − f32::tanh| = {:e} at {}",
            worst.0,
            worst.1
        );
        assert!(tanh(f32::NAN).is_nan() && tanh(-f32::NAN).is_nan());
        assert!(tanh(-0.0).is_sign_negative() && tanh(0.0).is_sign_positive());
        assert!((tanh(f32::INFINITY) - 1.0).abs() < f32::EPSILON);
        assert!((tanh(f32::NEG_INFINITY) + 1.0).abs() < f32::EPSILON);
        // The slice version is the same function.
        let mut v: Vec<f32> = (-40..40).map(|i| i as f32 * 0.3).collect();
        let want: Vec<f32> = v.iter().map(|&x| tanh(x)).collect();
        tanh_in_place(&mut v);
        assert_eq!(v, want);
    }

    #[test]
    fn small_rows_forward_agrees_with_sgemm() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (input, outputs) = (151, 7);
        let net = Mlp::new(input, outputs, &mut rng);
        let rows = SMALL_ROWS + 1;
        // Codes like an observation's: many zeros.
        let x: Vec<f32> = (0..input * rows)
            .map(|_| f32::from(rng.random_range(0_u8..4).saturating_sub(2)) / 10.0)
            .collect();
        let mut big = Cache::default();
        net.forward(&x, rows, &mut big);
        let mut small = Cache::default();
        for r in 0..rows {
            net.forward(&x[r * input..(r + 1) * input], 1, &mut small);
            for (a, b) in small
                .out
                .iter()
                .zip(&big.out[r * outputs..(r + 1) * outputs])
            {
                assert!((a - b).abs() < 1e-5, "row {r}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn adam_minimises_a_quadratic_and_clipping_bounds_the_norm() {
        let mut p = vec![3.0_f32, -2.0];
        let mut adam = Adam::new(2, 0.1, 1e-8);
        for _ in 0..500 {
            let mut g: Vec<f32> = p.iter().map(|x| 2.0 * x).collect();
            clip_grad_norm(&mut g, 0.5);
            let n = g.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!(n <= 0.5 + 1e-5);
            adam.step(&mut p, &g);
        }
        assert!(p.iter().all(|x| x.abs() < 0.05), "{p:?}");
    }
}
