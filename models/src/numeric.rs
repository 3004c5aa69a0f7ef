//! The floating-point scalar of every model: a [`Real`] trait over `f32` (what the models train
//! in) and `f64` (what the gradient checks run in, so that central finite differences can be
//! compared at tight tolerances), the models' [`softmax`], a bounds-checked wrapper around
//! matrixmultiply's GEMM, and activations that the compiler can vectorise.
//!
//! # The softmax and the argmax are the engine's
//! One softmax serves the workspace: `spikelane_engine::softmax_in_place`, generic over the float
//! type (the SNN's gradient checks run in `f64`) and allocation-free; [`softmax`] is its
//! fixed-size-row form. The models decide classes exactly as the engine's
//! `RunRecord::predicted_class` does: [`crate::metrics::argmax`] is `spikelane_engine::argmax`.
//!
//! # Why this module holds `unsafe`
//! matrixmultiply (the well-kept GEMM crate DESIGN §1 names) only exposes raw-pointer entry points.
//! [`gemm`] is the single place that calls them; it first checks that every element the strides
//! can reach lies inside the given slices, so callers stay in safe code. Everything else in the
//! baselines is `#![forbid(unsafe_code)]`.

use num_traits::{ConstOne, ConstZero, Float};
use std::fmt::Debug;

/// A real scalar: `f32` or `f64`.
///
/// It is num-traits' [`Float`] (whose `exp`, `ln`, `max`, ... are std's own, so generic code
/// computes exactly what `f32` code does) with `ZERO`/`ONE` constants, exact conversion from
/// `f32`, and what the models add below. It has no compound-assignment bounds: generic code
/// writes `a = a + b`, as the SNN kernel does (the same operation; with `AddAssign` in the
/// bounds, clippy would ask for `+=` on every such line).
pub trait Real:
    Float + ConstZero + ConstOne + From<f32> + Default + Debug + Send + Sync + 'static
{
    /// Conversion from `f64` (rounding to nearest for `f32`).
    fn from_f64(v: f64) -> Self;
    /// Conversion to `f64` (exact). `v.to_f64()` on a value calls this; on a reference it calls
    /// num-traits' `ToPrimitive::to_f64`, which returns an `Option` (a type error, not a silent
    /// difference).
    fn to_f64(self) -> f64;
    /// The hyperbolic tangent the models use. `f32` uses [`tanh_f32`] (a rational approximation,
    /// max abs error below 1e-6, vectorisable); `f64` uses the exact `f64::tanh`. (`Float::tanh`
    /// is std's exact one in both.)
    fn fast_tanh(self) -> Self;
    /// The logistic function `σ(x) = 1 / (1 + e^{−x}) = ½ + ½ tanh(x / 2)` (with
    /// [`Real::fast_tanh`]).
    #[inline(always)]
    fn sigmoid(self) -> Self {
        let half = Self::from_f64(0.5);
        half + half * (self * half).fast_tanh()
    }
    /// `C ← α A B + β C` through matrixmultiply (see [`gemm`]).
    #[allow(clippy::too_many_arguments)]
    fn gemm_raw(
        m: usize,
        k: usize,
        n: usize,
        alpha: Self,
        a: MatRef<Self>,
        b: MatRef<Self>,
        beta: Self,
        c: MatMut<Self>,
    );
}

/// A read-only strided matrix view: element `(r, c)` is `data[r * rs + c * cs]`.
#[derive(Debug, Clone, Copy)]
pub struct MatRef<'a, T> {
    pub data: &'a [T],
    pub rs: usize,
    pub cs: usize,
}

/// A mutable strided matrix view: element `(r, c)` is `data[r * rs + c * cs]`.
#[derive(Debug)]
pub struct MatMut<'a, T> {
    pub data: &'a mut [T],
    pub rs: usize,
    pub cs: usize,
}

impl<'a, T> MatRef<'a, T> {
    /// A row-major view with `cols` columns (`rs = cols`, `cs = 1`).
    pub fn rows(data: &'a [T], cols: usize) -> Self {
        MatRef {
            data,
            rs: cols,
            cs: 1,
        }
    }
    /// The transpose of a row-major matrix with `cols` columns (`rs = 1`, `cs = cols`).
    pub fn transposed(data: &'a [T], cols: usize) -> Self {
        MatRef {
            data,
            rs: 1,
            cs: cols,
        }
    }
}

impl<'a, T> MatMut<'a, T> {
    /// A row-major view with `cols` columns.
    pub fn rows(data: &'a mut [T], cols: usize) -> Self {
        MatMut {
            data,
            rs: cols,
            cs: 1,
        }
    }
}

/// The largest index a `rows × cols` view with strides `(rs, cs)` touches, plus one.
fn extent(rows: usize, cols: usize, rs: usize, cs: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        (rows - 1) * rs + (cols - 1) * cs + 1
    }
}

/// `C ← α A B + β C` with `A` m×k, `B` k×n, `C` m×n (strided views; single-threaded).
///
/// Panics when a view is too short for its shape and strides (a programming error, never a data
/// error: all shapes are fixed by the model).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn gemm<T: Real>(
    m: usize,
    k: usize,
    n: usize,
    alpha: T,
    a: MatRef<T>,
    b: MatRef<T>,
    beta: T,
    c: MatMut<T>,
) {
    assert!(
        extent(m, k, a.rs, a.cs) <= a.data.len(),
        "gemm: A view too short for {m}x{k}"
    );
    assert!(
        extent(k, n, b.rs, b.cs) <= b.data.len(),
        "gemm: B view too short for {k}x{n}"
    );
    assert!(
        extent(m, n, c.rs, c.cs) <= c.data.len(),
        "gemm: C view too short for {m}x{n}"
    );
    if m == 0 || n == 0 {
        return;
    }
    T::gemm_raw(m, k, n, alpha, a, b, beta, c);
}

fn stride(s: usize) -> isize {
    isize::try_from(s).expect("gemm: stride overflows isize")
}

macro_rules! gemm_impl {
    ($f:ident) => {
        #[inline]
        fn gemm_raw(
            m: usize,
            k: usize,
            n: usize,
            alpha: Self,
            a: MatRef<Self>,
            b: MatRef<Self>,
            beta: Self,
            c: MatMut<Self>,
        ) {
            // SAFETY: `gemm` checked that every element (r, c) reachable through the strides of
            // each view lies inside its slice; `c` is a unique borrow, so it aliases neither input.
            unsafe {
                matrixmultiply::$f(
                    m,
                    k,
                    n,
                    alpha,
                    a.data.as_ptr(),
                    stride(a.rs),
                    stride(a.cs),
                    b.data.as_ptr(),
                    stride(b.rs),
                    stride(b.cs),
                    beta,
                    c.data.as_mut_ptr(),
                    stride(c.rs),
                    stride(c.cs),
                )
            }
        }
    };
}

impl Real for f32 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn fast_tanh(self) -> Self {
        tanh_f32(self)
    }
    gemm_impl!(sgemm);
}

impl Real for f64 {
    #[inline(always)]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn fast_tanh(self) -> Self {
        f64::tanh(self)
    }
    gemm_impl!(dgemm);
}

pub use spikelane_engine::softmax_in_place;

/// The softmax of a fixed-size row of logits (see [`softmax_in_place`]).
#[inline]
pub fn softmax<T: Real, const N: usize>(z: &[T; N]) -> [T; N] {
    let mut p = *z;
    softmax_in_place(&mut p);
    p
}

/// Runs `f` compiled for the widest vector unit this CPU has (AVX-512F, else AVX2 + FMA, else
/// the x86-64 baseline SSE2), chosen at run time.
///
/// The crate is built for the portable baseline, so the elementwise loops of the reservoir and
/// the LSTM cells otherwise run 4 lanes wide. Code that `f` inlines (mark the hot loops
/// `#[inline(always)]`) is compiled again inside functions with the wider target features
/// enabled. Calling such a function is `unsafe` only because the CPU must support the features,
/// which `is_x86_feature_detected!` checks first. On the reservoir it cut the time by about a
/// fifth to a third (`benches/esn_ridge.rs`). Results are the same bit for bit on every path:
/// Rust never fuses `a * b + c` into an FMA on its own, so each lane does the same operations.
#[inline(always)]
pub fn with_widest_simd<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { simd_avx512(f) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { simd_avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn simd_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn simd_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `tanh(x)` for `f32` as the odd rational function `x P(x²) / Q(x²)` (degrees 13 / 6) on
/// `x ∈ [−7.905, 7.905]`, clamped outside (where `|tanh x| > 1 − 3e-7`). The coefficients are
/// those of Eigen's `generic_fast_tanh_float`. Branch-free, so loops over slices vectorise; the
/// libm call it replaces would dominate the reservoir and LSTM cell updates. NaN propagates.
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_671e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347_1e-4;
    const B6: f32 = 1.198_258_4e-6;
    let x = x.clamp(-CLAMP, CLAMP); // NaN passes through `clamp`
    let x2 = x * x;
    let mut p = x2 * A13 + A11;
    p = x2 * p + A9;
    p = x2 * p + A7;
    p = x2 * p + A5;
    p = x2 * p + A3;
    p = x2 * p + A1;
    p *= x;
    let mut q = x2 * B6 + B4;
    q = x2 * q + B2;
    q = x2 * q + B0;
    p / q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_f32_matches_libm_within_1e_6() {
        let mut worst = 0.0f64;
        let mut i = -200_000i32;
        while i <= 200_000 {
            let x = i as f32 * 1e-4; // [−20, 20]
            let err = (f64::from(tanh_f32(x)) - f64::from(x).tanh()).abs();
            worst = worst.max(err);
            i += 1;
        }
        assert!(worst < 1e-6, "worst abs error {worst}");
        assert_eq!(tanh_f32(0.0), 0.0);
        assert!(tanh_f32(f32::NAN).is_nan());
        assert!((tanh_f32(1e30) - 1.0).abs() < 1e-6 && (tanh_f32(-1e30) + 1.0).abs() < 1e-6);
        assert!(tanh_f32(1e-20) > 0.0 && (tanh_f32(1e-20) / 1e-20 - 1.0).abs() < 1e-6);
    }

    #[test]
    fn softmax_of_hand_computed_rows() {
        // softmax([ln 3, 0]) = [3/4, 1/4]; a shift leaves it unchanged.
        let p = softmax(&[3f64.ln(), 0.0]);
        assert!((p[0] - 0.75).abs() < 1e-15 && (p[1] - 0.25).abs() < 1e-15);
        let q = softmax(&[3f64.ln() + 500.0, 500.0]);
        assert!((q[0] - 0.75).abs() < 1e-12 && (q[1] - 0.25).abs() < 1e-12);
        assert_eq!(softmax(&[1000.0f32, 0.0, -1000.0]), [1.0, 0.0, 0.0]);
        let p = softmax(&[2.0f64, 0.0, -2.0]);
        let total = 2f64.exp() + 1.0 + (-2f64).exp();
        assert!(
            (p[0] - 2f64.exp() / total).abs() < 1e-15
                && (p[2] - (-2f64).exp() / total).abs() < 1e-15
        );
    }

    #[test]
    fn sigmoid_matches_definition() {
        for i in -100..=100 {
            let x = i as f64 * 0.2;
            let exact = 1.0 / (1.0 + (-x).exp());
            assert!((x.sigmoid() - exact).abs() < 1e-15);
            assert!((f64::from((x as f32).sigmoid()) - exact).abs() < 1e-6);
        }
    }

    #[test]
    fn gemm_matches_naive_product_with_strides() {
        // A 3x4 stored transposed (column-major), B 4x2 row-major, C 3x2 row-major with beta.
        let (m, k, n) = (3, 4, 2);
        let a_rm: Vec<f64> = (0..m * k).map(|v| v as f64 * 0.5 - 2.0).collect();
        let mut a_cm = vec![0.0; m * k];
        for r in 0..m {
            for c in 0..k {
                a_cm[c * m + r] = a_rm[r * k + c];
            }
        }
        let b: Vec<f64> = (0..k * n).map(|v| 1.0 - v as f64 * 0.25).collect();
        let mut c = vec![1.0; m * n];
        gemm(
            m,
            k,
            n,
            2.0,
            MatRef::transposed(&a_cm, m),
            MatRef::rows(&b, n),
            3.0,
            MatMut::rows(&mut c, n),
        );
        for r in 0..m {
            for j in 0..n {
                let dot: f64 = (0..k).map(|q| a_rm[r * k + q] * b[q * n + j]).sum();
                assert!((c[r * n + j] - (2.0 * dot + 3.0)).abs() < 1e-12);
            }
        }
    }

    #[test]
    #[should_panic(expected = "B view too short")]
    fn gemm_rejects_short_views() {
        let a = [1.0f32; 6];
        let b = [1.0f32; 5];
        let mut c = [0.0f32; 6];
        gemm(
            3,
            2,
            3,
            1.0,
            MatRef::rows(&a, 2),
            MatRef::rows(&b, 3),
            0.0,
            MatMut::rows(&mut c, 3),
        );
    }
}
