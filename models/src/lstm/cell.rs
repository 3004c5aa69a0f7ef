//! One LSTM cell update and its local derivative, for one window (vectorisable loops over `H`).

use crate::numeric::Real;

/// Splits a gate row `[i | f | g | o]` into its four `H`-long parts.
#[inline(always)]
fn split4<T>(row: &mut [T]) -> (&mut [T], &mut [T], &mut [T], &mut [T]) {
    let h = row.len() / 4;
    let (i, rest) = row.split_at_mut(h);
    let (f, rest) = rest.split_at_mut(h);
    let (g, o) = rest.split_at_mut(h);
    (i, f, g, o)
}

/// `v ← σ(v)` elementwise (a separate loop per slice, so that it vectorises).
#[inline(always)]
fn sigmoid_in_place<T: Real>(v: &mut [T]) {
    for a in v.iter_mut() {
        *a = a.sigmoid();
    }
}

/// Turns pre-activations `a` into gates `i = σ(a_i), f = σ(a_f), g = tanh(a_g), o = σ(a_o)` in
/// place, then `c = f ⊙ c_prev + i ⊙ g` (`c_prev = 0` at the first step), `tanh_c = tanh(c)`,
/// `h = o ⊙ tanh_c`.
#[inline(always)]
pub(super) fn forward<T: Real>(
    gates: &mut [T],
    c_prev: Option<&[T]>,
    c: &mut [T],
    tanh_c: &mut [T],
    h: &mut [T],
) {
    let (gi, gf, gg, go) = split4(gates);
    sigmoid_in_place(gi);
    sigmoid_in_place(gf);
    sigmoid_in_place(go);
    for v in gg.iter_mut() {
        *v = v.fast_tanh();
    }
    let n = c.len();
    let (gi, gf, gg, go) = (&gi[..n], &gf[..n], &gg[..n], &go[..n]);
    let (tanh_c, h) = (&mut tanh_c[..n], &mut h[..n]);
    match c_prev {
        Some(cp) => {
            let cp = &cp[..n];
            for j in 0..n {
                c[j] = gf[j] * cp[j] + gi[j] * gg[j];
            }
        }
        None => {
            for j in 0..n {
                c[j] = gi[j] * gg[j];
            }
        }
    }
    for j in 0..n {
        tanh_c[j] = c[j].fast_tanh();
        h[j] = go[j] * tanh_c[j];
    }
}

/// Given the gates of [`forward`] and `∂L/∂h_t` (`dh`) and `∂L/∂c_t` from later steps (`dc`),
/// overwrites the gates with `∂L/∂a_t` and `dc` with `∂L/∂c_{t−1}`:
/// ```text
/// ∂c = dc + dh ⊙ o ⊙ (1 − tanh²c)       ∂a_o = dh ⊙ tanh c ⊙ o (1 − o)
/// ∂a_i = ∂c ⊙ g ⊙ i (1 − i)             ∂a_f = ∂c ⊙ c_{t−1} ⊙ f (1 − f)
/// ∂a_g = ∂c ⊙ i ⊙ (1 − g²)              ∂c_{t−1} = ∂c ⊙ f
/// ```
#[inline(always)]
pub(super) fn backward<T: Real>(
    gates: &mut [T],
    c_prev: Option<&[T]>,
    tanh_c: &[T],
    dh: &[T],
    dc: &mut [T],
) {
    let n = dc.len();
    let (gi, gf, gg, go) = split4(gates);
    let (gi, gf, gg, go) = (&mut gi[..n], &mut gf[..n], &mut gg[..n], &mut go[..n]);
    let (tanh_c, dh) = (&tanh_c[..n], &dh[..n]);
    let one = T::ONE;
    for j in 0..n {
        let (i, f, g, o, tc) = (gi[j], gf[j], gg[j], go[j], tanh_c[j]);
        let d_c = dc[j] + dh[j] * o * (one - tc * tc);
        go[j] = dh[j] * tc * o * (one - o);
        gi[j] = d_c * g * i * (one - i);
        gg[j] = d_c * i * (one - g * g);
        gf[j] = match c_prev {
            Some(cp) => d_c * cp[j] * f * (one - f),
            None => T::ZERO,
        };
        dc[j] = d_c * f;
    }
}
