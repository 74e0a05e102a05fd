//! The MLP's matrix products: BLAS's `sgemm` (`C = A·B + β·C`, `β ∈ {0, 1}`), with a kernel of
//! our own for the PPO minibatches on CPUs with AVX-512 (issue 22) and `matrixmultiply`
//! elsewhere.
//!
//! `matrixmultiply` packs both operands into panels on every call (16% of a training run's
//! time here, besides its kernel's 34%). The kernel here works on the operands as they are
//! stored: a block of `R` rows of `C` and 64 columns is held in registers, and for every `p`
//! the `R` values `A[i, p]` are broadcast against the row `B[p, j..j + 64]` in fused
//! multiply-adds, with the step skipped when all `R` values are zero (for the observation,
//! most of whose codes are).
//!
//! **Same results as `matrixmultiply`**, bit for bit, on the CPUs where this kernel runs
//! (`matrixmultiply` picks its AVX-512 kernel there; its FMA kernel sums alike): each element of `C` is
//! one fused multiply-add chain over `p` in increasing order starting from 0, restarted every
//! [`KC`] values of `p` and added to `C` (`acc + C` for the first block when `β = 1`, for the
//! following blocks always), as `matrixmultiply`'s `gemm_loop` and its fused kernels do.
//! Skipping `A[i, p] = 0` leaves such a chain unchanged (`fma(0, b, acc) = acc` for a finite
//! `b`), so seeded training runs are unchanged. The test
//! `kernel_is_sgemm_bit_for_bit_and_close_to_a_triple_loop` checks both on odd shapes (on a CPU
//! without AVX-512 it checks the sgemm path against the triple loop only).

/// `matrixmultiply`'s `sgemm` depth block (`S_KC`): its fused chains restart every `KC` values
/// of `p`, so ours do too.
const KC: usize = 256;

/// An operand `A` (`m × k`) read in place: element `(i, p)` at `data[i·rs + p·cs]`.
#[derive(Debug, Clone, Copy)]
struct Strided<'a> {
    data: &'a [f32],
    rs: usize,
    cs: usize,
    /// Many values are zero (an observation's codes): a step whose `R` values are all zero is
    /// skipped (for dense operands the test costs more than it saves).
    sparse: bool,
}

/// Scratch buffers of the products (a transposed `B`, a zero-padded column tail), kept
/// between calls so that a training step allocates nothing.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    b_t: Vec<f32>,
    tail: Vec<f32>,
    /// `Cᵀ` of a narrow product computed transposed.
    c_t: Vec<f32>,
}

/// A product `Aᵀ·B` with fewer columns than this (the output layer's gradient, 7) and at least
/// as many rows is computed transposed, `Cᵀ = Bᵀ·A` (`A` as stored), so that its long side
/// fills the vector lanes (the same chains: `fma(a, b, s) = fma(b, a, s)`).
const NARROW: usize = 16;

/// `C = A·B + β·C` for row-major `C` (`m×n`), `A` (`m×k`, stored `k×m` when `a_t`) and `B`
/// (`k×n`, stored `n×k` when `b_t`); `accumulate` is `β = 1`, else `β = 0`. `a_sparse` says
/// that most of `A`'s values are zero (a hint: the results are the same either way).
#[allow(clippy::too_many_arguments, clippy::many_single_char_names)]
pub(crate) fn gemm(
    (m, k, n): (usize, usize, usize),
    (a, a_t, a_sparse): (&[f32], bool, bool),
    b: &[f32],
    b_t: bool,
    accumulate: bool,
    c: &mut [f32],
    scratch: &mut Scratch,
) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    if m == 0 || n == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    // A narrow `A·B` (the output layer's forward pass) is as fast through `sgemm`.
    if let Some(kernel) = fused_kernel().filter(|_| a_t || n >= NARROW) {
        // SAFETY: `fused_kernel` returns a kernel only if the CPU has its features.
        #[allow(unsafe_code)]
        unsafe {
            with_kernel(
                kernel,
                (m, k, n),
                (a, a_t, a_sparse),
                b,
                b_t,
                accumulate,
                c,
                scratch,
            );
        }
        return;
    }
    let _ = scratch;
    sgemm((m, k, n), a, a_t, b, b_t, accumulate, c);
}

/// [`gemm`] through `kernel`.
///
/// # Safety
/// The CPU has the features `kernel` is compiled for.
#[cfg(target_arch = "x86_64")]
#[allow(
    clippy::too_many_arguments,
    clippy::many_single_char_names,
    unsafe_code
)]
unsafe fn with_kernel(
    kernel: Kernel,
    (m, k, n): (usize, usize, usize),
    (a, a_t, a_sparse): (&[f32], bool, bool),
    b: &[f32],
    b_t: bool,
    accumulate: bool,
    c: &mut [f32],
    scratch: &mut Scratch,
) {
    if n < NARROW && m >= NARROW && a_t {
        // Cᵀ (n×m) = Bᵀ·A: `Bᵀ` read in place, `A` as stored (`k×m`, row-major).
        let bt = Strided {
            data: b,
            rs: if b_t { k } else { 1 },
            cs: if b_t { 1 } else { n },
            sparse: false,
        };
        let at = &a[..k * m];
        let mut c_t = std::mem::take(&mut scratch.c_t);
        if accumulate {
            transpose(c, m, n, &mut c_t);
        } else {
            c_t.clear();
            c_t.resize(n * m, 0.0);
        }
        // SAFETY: as the caller promises.
        unsafe {
            kernel((n, k, m), bt, at, accumulate, &mut c_t, &mut scratch.tail);
        }
        for (i, row) in c.chunks_exact_mut(n).take(m).enumerate() {
            for (j, o) in row.iter_mut().enumerate() {
                *o = c_t[j * m + i];
            }
        }
        scratch.c_t = c_t;
        return;
    }
    let a = Strided {
        data: a,
        rs: if a_t { 1 } else { k },
        cs: if a_t { m } else { 1 },
        sparse: a_sparse,
    };
    let b = if b_t {
        transpose(b, n, k, &mut scratch.b_t);
        &scratch.b_t[..]
    } else {
        &b[..k * n]
    };
    // SAFETY: as the caller promises.
    unsafe {
        kernel(
            (m, k, n),
            a,
            b,
            accumulate,
            &mut c[..m * n],
            &mut scratch.tail,
        );
    }
}

/// The kernel, compiled for AVX-512.
#[cfg(target_arch = "x86_64")]
type Kernel = unsafe fn((usize, usize, usize), Strided, &[f32], bool, &mut [f32], &mut Vec<f32>);

#[cfg(target_arch = "x86_64")]
fn fused_kernel() -> Option<Kernel> {
    // AVX2+FMA alone (8 lanes, 16 registers): a variant of this kernel executed 1.6× the
    // instructions of `matrixmultiply`'s FMA kernel under callgrind, so those CPUs keep sgemm.
    std::arch::is_x86_feature_detected!("avx512f").then_some(avx512::kernel as Kernel)
}

/// Columns `j0..j0 + chunk` of a row-major `B` with row stride `ld`, written to `C`'s columns
/// `jc..jc + width` (`width ≤ chunk`; the rest of the chunk is padding).
#[derive(Debug, Clone, Copy)]
struct Panel<'a> {
    b: &'a [f32],
    ld: usize,
    j0: usize,
    jc: usize,
    width: usize,
}

/// The kernel for one instruction set: `R` rows of `C` by `NV` vectors of `$lanes` columns
/// held in registers (AVX-512: 32 registers, 4 × 4 accumulators), so each `B` row chunk
/// loaded is used `R` times (a macro so that another set is one more invocation). Written with intrinsics: the compiler did not
/// vectorise the same loops written over arrays (scalar `vfmadd231ss`, 1.4× the instructions
/// of `matrixmultiply`).
#[cfg(target_arch = "x86_64")]
macro_rules! fused_kernel {
    ($isa:ident, $feature:literal, $lanes:literal, $rows:literal, $narrow_rows:literal,
     $zero:ident, $splat:ident, $load:ident, $store:ident, $fma:ident, $add:ident) => {
        mod $isa {
            use super::{KC, Panel, Strided};
            use std::arch::x86_64::{$add, $fma, $load, $splat, $store, $zero};

            /// Vectors per column chunk (`4 × $lanes` columns).
            const NV: usize = 4;

            /// The driver: column chunks of `NV` vectors (the last, narrower one through a
            /// zero-padded copy of `B`'s columns), depth blocks of [`KC`], row blocks of
            /// `$rows`, then single rows.
            #[target_feature(enable = $feature)]
            pub(super) fn kernel(
                (m, k, n): (usize, usize, usize),
                a: Strided,
                b: &[f32],
                accumulate: bool,
                c: &mut [f32],
                tail: &mut Vec<f32>,
            ) {
                let chunk = NV * $lanes;
                let full = n - n % chunk;
                for j0 in (0..full).step_by(chunk) {
                    let panel = Panel {
                        b,
                        ld: n,
                        j0,
                        jc: j0,
                        width: chunk,
                    };
                    depth_blocks::<NV>((m, k), a, panel, accumulate, c, n);
                }
                let width = n - full;
                if width == 0 {
                    return;
                }
                let nv = width.div_ceil($lanes);
                let tw = nv * $lanes;
                tail.clear();
                tail.resize(k * tw, 0.0);
                for (row, src) in tail.chunks_exact_mut(tw).zip(b.chunks_exact(n)) {
                    row[..width].copy_from_slice(&src[full..]);
                }
                let panel = Panel {
                    b: tail,
                    ld: tw,
                    j0: 0,
                    jc: full,
                    width,
                };
                match nv {
                    1 => depth_blocks::<1>((m, k), a, panel, accumulate, c, n),
                    2 => depth_blocks::<2>((m, k), a, panel, accumulate, c, n),
                    3 => depth_blocks::<3>((m, k), a, panel, accumulate, c, n),
                    _ => depth_blocks::<NV>((m, k), a, panel, accumulate, c, n),
                }
            }

            #[target_feature(enable = $feature)]
            #[inline]
            fn depth_blocks<const V: usize>(
                (m, k): (usize, usize),
                a: Strided,
                panel: Panel,
                accumulate: bool,
                c: &mut [f32],
                ldc: usize,
            ) {
                for p0 in (0..k.max(1)).step_by(KC) {
                    let depth = p0..(p0 + KC).min(k);
                    let add = accumulate || p0 > 0;
                    // One vector per row leaves registers for more rows, and each `B` load
                    // is then shared by more fused multiply-adds.
                    let rows = if V == 1 { $narrow_rows } else { $rows };
                    let blocked = m - m % rows;
                    for i0 in (0..blocked).step_by(rows) {
                        if V == 1 {
                            block::<$narrow_rows, V>(i0, depth.clone(), a, panel, add, c, ldc);
                        } else {
                            block::<$rows, V>(i0, depth.clone(), a, panel, add, c, ldc);
                        }
                    }
                    for i0 in blocked..m {
                        block::<1, V>(i0, depth.clone(), a, panel, add, c, ldc);
                    }
                }
            }

            /// Rows `i0..i0 + R` of `C` over one depth block: one fused chain per element.
            #[target_feature(enable = $feature)]
            #[inline]
            fn block<const R: usize, const V: usize>(
                i0: usize,
                depth: std::ops::Range<usize>,
                a: Strided,
                panel: Panel,
                add: bool,
                c: &mut [f32],
                ldc: usize,
            ) {
                let mut acc = [[$zero(); V]; R];
                let (p0, len) = (depth.start, depth.len());
                let b_rows = panel.b[p0 * panel.ld + panel.j0..]
                    .chunks(panel.ld)
                    .take(len);
                // One step: `R` values of `A` against one row chunk of `B`.
                let mut step = |av: [f32; R], row: &[f32]| {
                    // Zero tested on the bits without the sign: one `or` per value.
                    if a.sparse && av.iter().fold(0, |z, v| z | (v.to_bits() << 1)) == 0 {
                        return;
                    }
                    let row = &row[..V * $lanes];
                    // SAFETY: `row` holds `V · $lanes` values, so each unaligned load of
                    // `$lanes` values starting at `v · $lanes` stays inside it.
                    #[allow(unsafe_code)]
                    let bv: [_; V] =
                        std::array::from_fn(|v| unsafe { $load(row.as_ptr().add(v * $lanes)) });
                    for (acc, &x) in acc.iter_mut().zip(&av) {
                        let x = $splat(x);
                        for (s, &y) in acc.iter_mut().zip(&bv) {
                            *s = $fma(x, y, *s);
                        }
                    }
                };
                if len == 0 {
                    // Nothing to add (`k = 0`).
                } else if a.rs == 1 {
                    // `A` stored transposed: the `R` values of a step are adjacent.
                    let cols = a.data[p0 * a.cs + i0..].chunks(a.cs).take(len);
                    for (col, row) in cols.zip(b_rows) {
                        step(std::array::from_fn(|r| col[r]), row);
                    }
                } else {
                    // `R` rows of `A`, each `len` long, so indexing them by `q < len` needs
                    // no check.
                    let rows: [&[f32]; R] = std::array::from_fn(|r| {
                        let start = (i0 + r) * a.rs + p0 * a.cs;
                        &a.data[start..start + (len - 1) * a.cs + 1]
                    });
                    for (q, row) in (0..len).zip(b_rows) {
                        step(std::array::from_fn(|r| rows[r][q * a.cs]), row);
                    }
                }
                for (r, acc) in acc.iter().enumerate() {
                    let start = (i0 + r) * ldc + panel.jc;
                    let out = &mut c[start..start + panel.width];
                    if out.len() == V * $lanes {
                        for (v, &s) in acc.iter().enumerate() {
                            let o = &mut out[v * $lanes..(v + 1) * $lanes];
                            // SAFETY: `o` holds `$lanes` values.
                            #[allow(unsafe_code)]
                            unsafe {
                                let s = if add { $add(s, $load(o.as_ptr())) } else { s };
                                $store(o.as_mut_ptr(), s);
                            }
                        }
                        continue;
                    }
                    let mut tmp = [0.0_f32; 64];
                    for (v, &s) in acc.iter().enumerate() {
                        // SAFETY: `tmp` holds 64 ≥ `V · $lanes` values.
                        #[allow(unsafe_code)]
                        unsafe {
                            $store(tmp.as_mut_ptr().add(v * $lanes), s);
                        }
                    }
                    for (o, &s) in out.iter_mut().zip(&tmp) {
                        *o = if add { s + *o } else { s };
                    }
                }
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
fused_kernel!(
    avx512,
    "avx512f",
    16,
    4,
    16,
    _mm512_setzero_ps,
    _mm512_set1_ps,
    _mm512_loadu_ps,
    _mm512_storeu_ps,
    _mm512_fmadd_ps,
    _mm512_add_ps
);

/// `out` (`cols × rows`) = the transpose of row-major `m` (`rows × cols`).
fn transpose(m: &[f32], rows: usize, cols: usize, out: &mut Vec<f32>) {
    out.clear();
    out.resize(rows * cols, 0.0);
    for (i, row) in m.chunks_exact(cols).take(rows).enumerate() {
        for (j, &v) in row.iter().enumerate() {
            out[j * rows + i] = v;
        }
    }
}

/// The same product through `matrixmultiply`'s `sgemm` (packing both operands).
#[allow(clippy::many_single_char_names)]
fn sgemm(
    (m, k, n): (usize, usize, usize),
    a: &[f32],
    a_t: bool,
    b: &[f32],
    b_t: bool,
    accumulate: bool,
    c: &mut [f32],
) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    let (rsa, csa) = if a_t { (1, m) } else { (k, 1) };
    let (rsb, csb) = if b_t { (1, k) } else { (n, 1) };
    #[allow(clippy::cast_possible_wrap)]
    let s = |x: usize| x as isize;
    let beta = if accumulate { 1.0 } else { 0.0 };
    // SAFETY: the assert above bounds every index sgemm reads or writes: A's largest is
    // (m−1)·rsa + (k−1)·csa < m·k, B's < k·n, C's (m−1)·n + n−1 < m·n; the slices do not alias
    // (C is the only `&mut`).
    #[allow(unsafe_code)]
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            s(rsa),
            s(csa),
            b.as_ptr(),
            s(rsb),
            s(csb),
            beta,
            c.as_mut_ptr(),
            s(n),
            1,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `A·B + β·C` by the triple loop, in `f64`.
    #[allow(clippy::many_single_char_names, clippy::too_many_arguments)]
    fn naive(
        (m, k, n): (usize, usize, usize),
        a: &[f32],
        a_t: bool,
        b: &[f32],
        b_t: bool,
        accumulate: bool,
        c: &[f32],
    ) -> Vec<f64> {
        let mut out = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                let mut s = if accumulate {
                    f64::from(c[i * n + j])
                } else {
                    0.0
                };
                for p in 0..k {
                    let x = if a_t { a[p * m + i] } else { a[i * k + p] };
                    let y = if b_t { b[j * k + p] } else { b[p * n + j] };
                    s += f64::from(x) * f64::from(y);
                }
                out[i * n + j] = s;
            }
        }
        out
    }

    #[test]
    #[allow(clippy::float_cmp)]
    fn kernel_is_sgemm_bit_for_bit_and_close_to_a_triple_loop() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        // The fused kernel, if this CPU runs it, checked against sgemm bit for bit.
        #[cfg(target_arch = "x86_64")]
        let kernels: Vec<(&str, Kernel)> =
            fused_kernel().map(|k| ("avx512", k)).into_iter().collect();
        let mut scratch = Scratch::default();
        let mut checked = 0;
        for &(m, k, n) in &[
            (1, 1, 1),
            (3, 5, 7),
            (5, 151, 64),
            (17, 64, 65),
            (256, 158, 64),
            (64, 256, 7),
            (7, 300, 130),
            (9, 513, 33),
            (2, 7, 9),
            (6, 40, 63),
            (3, 2, 31),
            (40, 33, 5),
            (16, 300, 15),
        ] {
            for (a_t, b_t, accumulate) in [
                (false, false, true),
                (true, false, false),
                (false, true, false),
                (true, true, true),
            ] {
                // Half of A's values zero (as in an observation), B and C dense.
                let a: Vec<f32> = (0..m * k)
                    .map(|_| {
                        if rng.random_bool(0.5) {
                            0.0
                        } else {
                            rng.random_range(-1.0..1.0)
                        }
                    })
                    .collect();
                let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let c0: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let mut c = c0.clone();
                let sparse = rng.random_bool(0.5);
                gemm(
                    (m, k, n),
                    (&a, a_t, sparse),
                    &b,
                    b_t,
                    accumulate,
                    &mut c,
                    &mut scratch,
                );
                let want = naive((m, k, n), &a, a_t, &b, b_t, accumulate, &c0);
                for (idx, (&got, &want)) in c.iter().zip(&want).enumerate() {
                    let tol = 1e-5 * (1.0 + k as f64).sqrt();
                    assert!(
                        (f64::from(got) - want).abs() < tol,
                        "{m}×{k}×{n} a_t {a_t} b_t {b_t}: C[{idx}] = {got} vs {want}"
                    );
                }
                let mut reference = c0.clone();
                sgemm((m, k, n), &a, a_t, &b, b_t, accumulate, &mut reference);
                #[cfg(target_arch = "x86_64")]
                for &(name, kernel) in &kernels {
                    let mut c = c0.clone();
                    let args = (a_t, b_t, accumulate);
                    // SAFETY: the CPU has the kernel's features (the filter above).
                    #[allow(unsafe_code)]
                    unsafe {
                        with_kernel(
                            kernel,
                            (m, k, n),
                            (&a, args.0, sparse),
                            &b,
                            args.1,
                            args.2,
                            &mut c,
                            &mut scratch,
                        );
                    }
                    assert_eq!(c, reference, "{name}: {m}×{k}×{n} a_t {a_t} b_t {b_t}");
                }
                checked += 1;
            }
        }
        assert_eq!(checked, 52);
    }

    #[test]
    #[allow(clippy::float_cmp, clippy::many_single_char_names)] // small integers: exact in f32
    fn transposes_agree_with_hand_sums() {
        let s = &mut Scratch::default();
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]; // 2×3
        let b = [1.0, 0.0, -1.0, 2.0, 0.5, 1.0]; // 3×2
        let mut c = [0.0; 4];
        gemm((2, 3, 2), (&a, false, false), &b, false, false, &mut c, s);
        assert_eq!(c, [1.0 - 2.0 + 1.5, 4.0 + 3.0, 4.0 - 5.0 + 3.0, 10.0 + 6.0]);
        // Aᵀ·A with A stored 2×3: a 3×3 result.
        let mut d = [0.0; 9];
        gemm((3, 2, 3), (&a, true, false), &a, false, false, &mut d, s);
        assert_eq!(d[0], 1.0 + 16.0);
        assert_eq!(d[5], 2.0 * 3.0 + 5.0 * 6.0);
        // A·Aᵀ: 2×2, added to C.
        let mut e = [1.0; 4];
        gemm((2, 3, 2), (&a, false, false), &a, true, true, &mut e, s);
        assert_eq!(e, [15.0, 33.0, 33.0, 78.0]);
    }
}
