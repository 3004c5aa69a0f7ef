//! Arithmetic of the executors: [`Float`] (f32) and [`Fixed`] (integer fixed point).
//!
//! Both executors are generic over a [`Precision`], which is a [`LifMath`]: every step of
//! every neuron is the one kernel [`Lif::step`] in that arithmetic, so the only difference
//! between executors and precisions is *which* arithmetic they perform, never *how* a step is
//! computed. The event executor's SIMD path runs the same kernel on eight f32 lanes.
//!
//! **Fixed point** ([`Fixed`], `F` fractional bits): values (inputs, weights, biases, β, θ,
//! currents, membranes) are `i32` holding `round(x · 2^F)` (ties away from zero, saturated to
//! the `i32` range). Currents accumulate exactly in `i64` with `2F` fractional bits
//! (`acc = b·2^F + Σ w·x`; a spike adds `w·2^F`), so the order of accumulation cannot matter:
//! the event executor's running sums equal the dense sums bit for bit. [`Fixed::new`] plus the
//! build-time bound check guarantee the accumulator never overflows. A current enters the
//! membrane as `sat_i32(round(acc / 2^F))`. Rounding is to nearest with ties towards +∞
//! (`(x + 2^(F-1)) >> F`); `β u` is rounded the same way (`round(β u / 2^F)`). A step sums in
//! `i64` and saturates once to `i32`: `sat(round(β u) + I - r θ)` (delayed subtract),
//! `sat(round(β ((1 - r) u)) + I)` (delayed zero), `sat(round(β u) + I)` otherwise; with
//! immediate timing the spike test and the reset (`v - θ`, `0`) follow on that saturated `v`.
//! A spike is `u > θ`.

use crate::lif::{F32_TOLERANCE, Horizon, Lif, LifMath, LifParams, may_cross, relative_slack};
use std::fmt::Debug;
use wide::{CmpEq, CmpGt, f32x8, i32x8};

/// Lanes per SIMD chunk of [`Precision::step_lanes`] (one [`wide::f32x8`]): the event
/// executor's [`ActiveSet`](crate::SchedulerKind::ActiveSet) steps neurons in blocks of this
/// many and pads its per-neuron arrays to a multiple of it.
pub const LANES: usize = 8;

/// Relative margin (of `|u| + |I / (1 - β)| + θ`, in f64) within which [`Float`]'s crossing
/// prediction still evaluates a trajectory whose asymptote lies below θ: it covers the
/// rounding of the closed form.
const CLOSED_FORM_MARGIN: f64 = 1e-5;

/// One word (up to 64 neurons, [`LANES`]-padded) of the event executor's state for
/// [`Precision::step_lanes`]; lane `b` is bit `b` of the bit sets.
pub struct Lanes<'a, P: Precision> {
    /// Membranes, updated in the lanes of `stepped`.
    pub u: &'a mut [P::Value],
    /// Held currents.
    pub held: &'a [P::Acc],
    /// This step's spike currents, consumed (zeroed); non-zero in stepped lanes only; `None`
    /// when the population has no spike input (they are all zero).
    pub pulse: Option<&'a mut [P::Acc]>,
    /// Whether each neuron spiked in its previous step.
    pub spiked: u64,
    /// The neurons that step.
    pub stepped: u64,
    /// The stepped neurons whose [`LaneBits::can`] is needed if they do not spike.
    pub bound: u64,
    /// Steps left after this one.
    pub max_k: u32,
}

/// What [`Precision::step_lanes`] found, per lane: valid in the lanes of `stepped`, and `can`
/// in the lanes of `bound` that did not spike.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LaneBits {
    /// `s'`, whether the lane spiked.
    pub spiked: u64,
    /// [`Precision::can_cross`] of the lane's new state under `current(held)`.
    pub can: u64,
}

/// [`Precision::step_lanes`] neuron by neuron, over the set bits of `stepped` only.
pub fn step_each<P: Precision>(
    precision: &P,
    lif: &Lif<P::Value>,
    decay: &Decay,
    lanes: Lanes<'_, P>,
) -> LaneBits {
    let Lanes {
        u,
        held,
        mut pulse,
        spiked,
        stepped,
        bound,
        max_k,
    } = lanes;
    let mut out = LaneBits::default();
    for b in Bits(stepped) {
        let pulse = pulse
            .as_deref_mut()
            .map_or(P::Acc::default(), |p| std::mem::take(&mut p[b]));
        let current = precision.current(precision.add(held[b], pulse));
        let (next, s) = lif.step(precision, u[b], spiked >> b & 1 != 0, current);
        u[b] = next;
        out.spiked |= u64::from(s) << b;
        if bound >> b & 1 != 0 && !s {
            let hold = precision.current(held[b]);
            let can = precision.can_cross(lif, decay, next, s, hold, max_k);
            out.can |= u64::from(can) << b;
        }
    }
    out
}

/// [`Float`]'s arithmetic on eight lanes ([`wide::f32x8`], lane masks as spikes), lane for
/// lane bit-identical to it: the kernel of the event executor's SIMD path.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct FloatX8;

impl LifMath for FloatX8 {
    type Value = f32x8;
    type Sum = f32x8;
    type Spike = f32x8;

    #[inline(always)]
    fn leak(&self, beta: f32x8, u: f32x8) -> f32x8 {
        beta * u
    }
    #[inline(always)]
    fn charge(&self, v: f32x8, i: f32x8) -> f32x8 {
        v + i
    }
    /// `v - (r & θ)`: `v - θ` or `v - (+0)`, which is `v` for every `v` (as [`Float`]'s
    /// `v - θ · r`), in two operations where a blend of `v - θ` and `v` takes four.
    #[inline(always)]
    fn subtract(&self, v: f32x8, theta: f32x8, r: f32x8) -> f32x8 {
        v - (r & theta)
    }
    #[inline(always)]
    fn keep(&self, u: f32x8, r: f32x8) -> f32x8 {
        r.blend(f32x8::ZERO, u)
    }
    #[inline(always)]
    fn settle(&self, v: f32x8) -> f32x8 {
        v
    }
    #[inline(always)]
    fn widen(&self, u: f32x8) -> f32x8 {
        u
    }
    #[inline(always)]
    fn fires(&self, u: f32x8, theta: f32x8) -> f32x8 {
        u.cmp_gt(theta)
    }
}

/// [`Float`]'s [`Precision::step_lanes`]: the kernel on [`FloatX8`] chunks.
#[inline(always)]
fn float_lanes(lif: &Lif<f32>, decay: &Decay, lanes: Lanes<'_, Float>) -> LaneBits {
    let Lanes {
        u,
        held,
        mut pulse,
        spiked,
        stepped,
        bound,
        max_k,
    } = lanes;
    let lif8 = lif.map(f32x8::splat);
    let tolerance = f32x8::splat(F32_TOLERANCE);
    let horizon = decay.horizon(max_k);
    let horizon = Horizon {
        pow: f32x8::splat(horizon.pow),
        sum: f32x8::splat(horizon.sum),
    };
    let mut out = LaneBits::default();
    let u = &mut u[..held.len()];
    for c in 0..held.len() / LANES {
        let shift = c * LANES;
        let step_bits = (stepped >> shift) as u8;
        if step_bits == 0 {
            continue;
        }
        let lanes = shift..shift + LANES;
        let (u_old, hold) = (load(&u[lanes.clone()]), load(&held[lanes.clone()]));
        let pulse = match pulse.as_deref_mut() {
            Some(p) => {
                let p = &mut p[lanes.clone()];
                let v = load(p);
                p.fill(0.0);
                v
            }
            None => f32x8::ZERO,
        };
        let (next, s) = match (spiked >> shift) as u8 {
            // No lane of the chunk has a reset: with a constant mask the reset folds away.
            0 => lif8.step(&FloatX8, u_old, f32x8::ZERO, hold + pulse),
            reset => lif8.step(&FloatX8, u_old, lane_mask(reset), hold + pulse),
        };
        let s_bits = s.move_mask() as u8;
        let stored = if step_bits == u8::MAX {
            next
        } else {
            lane_mask(step_bits).blend(next, u_old)
        };
        u[lanes].copy_from_slice(&stored.to_array());
        out.spiked |= u64::from(s_bits) << shift;
        if max_k > 0 && (bound >> shift) as u8 & !s_bits != 0 {
            let slack = relative_slack(tolerance, lif8.theta);
            let can = may_cross(next, hold, lif8.theta, horizon, hold, slack);
            out.can |= u64::from(can.move_mask() as u8) << shift;
        }
    }
    out
}

/// Lane `b` of the result is all ones when bit `b` of `bits` is set.
#[inline(always)]
fn lane_mask(bits: u8) -> f32x8 {
    const BITS: [i32; LANES] = [1, 2, 4, 8, 16, 32, 64, 128];
    let lane_bits = i32x8::from(BITS);
    let set = (i32x8::splat(i32::from(bits)) & lane_bits).cmp_eq(lane_bits);
    bytemuck::cast(set)
}

/// The set bits of a word, ascending.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bits(pub u64);

impl Iterator for Bits {
    type Item = usize;
    #[inline(always)]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let b = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(b)
    }
}

/// A chunk of [`LANES`] values.
#[inline(always)]
fn load(chunk: &[f32]) -> f32x8 {
    let array: [f32; LANES] = chunk.try_into().expect("a chunk of LANES lanes");
    f32x8::from(array)
}

/// Closed-form decay tables `pow[k] = β^k`, `sum[k] = Σ_{m<k} β^m` (computed in f64, stored f32),
/// used by [`Float`] to advance a neuron `k` steps under a constant current in O(1):
/// `u_{t+k} = pow[k] u_t + sum[k] I`.
#[derive(Clone, Debug, Default)]
pub struct Decay {
    pow: Vec<f32>,
    sum: Vec<f32>,
    /// `1 / (1 - β)` (the asymptote of a constant current `I` is `I / (1 - β)`); `None` for β = 1.
    gain: Option<f64>,
}

impl Decay {
    /// Tables for `k = 0..=steps`.
    pub fn new(beta: f32, steps: usize) -> Self {
        let mut decay = Self::default();
        decay.extend(beta, steps);
        decay
    }

    /// Grows the tables to cover `k = 0..=steps` (no-op when already long enough).
    pub fn extend(&mut self, beta: f32, steps: usize) {
        if self.pow.len() > steps {
            return;
        }
        let beta = f64::from(beta);
        self.gain = (beta < 1.0).then(|| 1.0 / (1.0 - beta));
        self.pow.clear();
        self.sum.clear();
        let (mut pow, mut sum) = (1.0f64, 0.0f64);
        for _ in 0..=steps {
            self.pow.push(pow as f32);
            self.sum.push(sum as f32);
            sum = sum * beta + 1.0;
            pow *= beta;
        }
    }

    /// `β^k` and `Σ_{m<k} β^m`.
    #[inline(always)]
    fn horizon(&self, k: u32) -> Horizon<f32> {
        Horizon {
            pow: self.pow[k as usize],
            sum: self.sum[k as usize],
        }
    }
}

/// Number arithmetic of an executor: a scalar [`LifMath`] with `bool` spikes (the neuron
/// kernel's arithmetic), plus currents, crossing predictions and the closed-form advance.
pub trait Precision:
    LifMath<Spike = bool, Value: PartialOrd + Default + Debug + Send + Sync + 'static>
    + Clone
    + Debug
    + Send
    + Sync
    + 'static
{
    /// Current accumulators.
    type Acc: Copy + Default + Debug + Send + Sync + 'static;
    /// Input changes `Δx`.
    type Delta: Copy + Debug + Send + Sync + 'static;
    /// Whether event and dense executors agree bit for bit in this precision.
    const EXACT: bool;

    /// `x` in this precision.
    fn value(&self, x: f32) -> Self::Value;
    /// `v` as f32.
    fn to_f32(&self, v: Self::Value) -> f32;
    /// The spike value 1.
    fn one(&self) -> Self::Value;
    /// Whether `v` is exactly zero.
    fn is_zero(v: Self::Value) -> bool;
    /// An accumulator holding the bias `b`.
    fn bias(&self, b: Self::Value) -> Self::Acc;
    /// `a + b`.
    fn add(&self, a: Self::Acc, b: Self::Acc) -> Self::Acc;
    /// `acc + w x`.
    fn mac(&self, acc: Self::Acc, w: Self::Value, x: Self::Value) -> Self::Acc;
    /// `new - old` of a held input that changed.
    fn delta(&self, new: Self::Value, old: Self::Value) -> Self::Delta;
    /// `acc + w Δx`, the event update of a held input that changed.
    fn mac_delta(&self, acc: Self::Acc, w: Self::Value, delta: Self::Delta) -> Self::Acc;
    /// `acc + w`, the accumulate of one spike.
    fn accumulate(&self, acc: Self::Acc, w: Self::Value) -> Self::Acc;
    /// The current that enters the membrane.
    fn current(&self, acc: Self::Acc) -> Self::Value;
    /// Largest magnitude a projection can add to an accumulator (for overflow checks).
    fn accumulator_bound(
        &self,
        fan_in: usize,
        weights: &[Self::Value],
        bias: &[Self::Value],
    ) -> f64;
    /// LIF parameters in this precision.
    fn lif(&self, params: &LifParams) -> Lif<Self::Value> {
        params.lif(|x| self.value(x))
    }
    /// [`Lif::step`] for a whole population: `(u_i, s_i) <- step(u_i, s_i, current(acc_i))`.
    fn step_all(
        &self,
        lif: &Lif<Self::Value>,
        u: &mut [Self::Value],
        spiked: &mut [bool],
        acc: &[Self::Acc],
    ) {
        for ((u, s), &a) in u.iter_mut().zip(spiked.iter_mut()).zip(acc) {
            (*u, *s) = lif.step(self, *u, *s, self.current(a));
        }
    }
    /// The state `k ≥ 1` steps after `(u0, spiked0)` under the constant current `i`, assuming
    /// no spike before step `k` (guaranteed by [`next_crossing`](Self::next_crossing)).
    fn advance(
        &self,
        lif: &Lif<Self::Value>,
        decay: &Decay,
        u0: Self::Value,
        spiked0: bool,
        i: Self::Value,
        k: u32,
    ) -> (Self::Value, bool);
    /// Whether a neuron in state `(u, spiked)` under the constant current `i` might cross θ
    /// within the next `max_k` steps: `false` only when no crossing is possible (a conservative
    /// O(1) bound, [`may_cross`]; a neuron that just spiked always counts as able to).
    fn can_cross(
        &self,
        lif: &Lif<Self::Value>,
        decay: &Decay,
        u: Self::Value,
        spiked: bool,
        i: Self::Value,
        max_k: u32,
    ) -> bool;
    /// Steps one word of lanes, the event executor's whole-word path: for every lane `b` of
    /// `stepped`, `(u', s') = step(u_b, spiked_b, current(held_b + pulse_b))` is stored and
    /// reported, and for the lanes of `bound`, `can_cross(u', s', current(held_b), max_k)`;
    /// pulses are consumed (zeroed). Slices are [`LANES`]-padded (see [`Lanes`]). The default
    /// is [`step_each`]; an override must give the same results bit for bit.
    fn step_lanes(
        &self,
        lif: &Lif<Self::Value>,
        decay: &Decay,
        lanes: Lanes<'_, Self>,
    ) -> LaneBits {
        step_each(self, lif, decay, lanes)
    }
    /// Membrane updates that [`advance`](Self::advance) by `k` steps costs.
    fn advance_cost(k: u32) -> u64;
    /// The smallest `k` in `1..=max_k` at which [`advance`](Self::advance) spikes, and the number
    /// of trajectory evaluations spent finding it.
    fn next_crossing(
        &self,
        lif: &Lif<Self::Value>,
        decay: &Decay,
        u0: Self::Value,
        spiked0: bool,
        i: Self::Value,
        max_k: u32,
    ) -> (Option<u32>, u64);
}

/// IEEE f32 arithmetic, in the trainer's operation order. Between events the event executor
/// advances neurons in closed form (`β^k u + I Σβ^m`), so its membranes differ from the dense
/// executor's step-by-step values by rounding only (within [`F32_TOLERANCE`], see the crate
/// docs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Float;

impl LifMath for Float {
    type Value = f32;
    type Sum = f32;
    type Spike = bool;

    #[inline(always)]
    fn leak(&self, beta: f32, u: f32) -> f32 {
        beta * u
    }
    #[inline(always)]
    fn charge(&self, v: f32, i: f32) -> f32 {
        v + i
    }
    /// `v - θ · r` with `r` as 0.0 or 1.0: for a finite θ bit-identical to
    /// `if r { v - θ } else { v }`, without a branch.
    #[inline(always)]
    fn subtract(&self, v: f32, theta: f32, r: bool) -> f32 {
        v - theta * f32::from(u8::from(r))
    }
    #[inline(always)]
    fn keep(&self, u: f32, r: bool) -> f32 {
        if r { 0.0 } else { u }
    }
    #[inline(always)]
    fn settle(&self, v: f32) -> f32 {
        v
    }
    #[inline(always)]
    fn widen(&self, u: f32) -> f32 {
        u
    }
    #[inline(always)]
    fn fires(&self, u: f32, theta: f32) -> bool {
        u > theta
    }
}

impl Float {
    /// `pow[k] base + sum[k] i`.
    #[inline(always)]
    fn closed_form(decay: &Decay, base: f32, i: f32, k: u32) -> f32 {
        let Horizon { pow, sum } = decay.horizon(k);
        pow * base + sum * i
    }

    /// The closed form's starting point: after a spike with delayed reset the first step is
    /// taken explicitly (it subtracts θ or zeroes the membrane), then the closed form runs.
    #[inline(always)]
    fn origin(lif: &Lif<f32>, u0: f32, spiked0: bool, i: f32) -> (f32, u32) {
        if spiked0 && lif.delayed_reset() {
            (lif.step(&Float, u0, true, i).0, 1)
        } else {
            (u0, 0)
        }
    }
}

impl Precision for Float {
    type Acc = f32;
    type Delta = f32;
    const EXACT: bool = false;

    fn value(&self, x: f32) -> f32 {
        x
    }
    fn to_f32(&self, v: f32) -> f32 {
        v
    }
    fn one(&self) -> f32 {
        1.0
    }
    fn is_zero(v: f32) -> bool {
        v == 0.0
    }
    fn bias(&self, b: f32) -> f32 {
        b
    }
    fn add(&self, a: f32, b: f32) -> f32 {
        a + b
    }
    #[inline(always)]
    fn mac(&self, acc: f32, w: f32, x: f32) -> f32 {
        acc + w * x
    }
    fn delta(&self, new: f32, old: f32) -> f32 {
        new - old
    }
    #[inline(always)]
    fn mac_delta(&self, acc: f32, w: f32, delta: f32) -> f32 {
        acc + w * delta
    }
    #[inline(always)]
    fn accumulate(&self, acc: f32, w: f32) -> f32 {
        acc + w
    }
    fn current(&self, acc: f32) -> f32 {
        acc
    }
    fn accumulator_bound(&self, _fan_in: usize, _weights: &[f32], _bias: &[f32]) -> f64 {
        0.0
    }

    /// The closed form from [`origin`](Float::origin), then the end of a step
    /// ([`Lif::fire`]: the spike test and an immediate reset).
    #[inline(always)]
    fn advance(
        &self,
        lif: &Lif<f32>,
        decay: &Decay,
        u0: f32,
        spiked0: bool,
        i: f32,
        k: u32,
    ) -> (f32, bool) {
        let (base, offset) = Self::origin(lif, u0, spiked0, i);
        lif.fire(self, Self::closed_form(decay, base, i, k - offset))
    }

    /// [`may_cross`] with the decay tables and the slack `F32_TOLERANCE (|u| + |I Σβ^m| + θ)`,
    /// far above the f32 rounding (~1e-7 relative) of the bound's few operations.
    #[inline(always)]
    fn can_cross(
        &self,
        lif: &Lif<f32>,
        decay: &Decay,
        u: f32,
        spiked: bool,
        i: f32,
        max_k: u32,
    ) -> bool {
        spiked
            || max_k > 0 && {
                let slack = relative_slack(F32_TOLERANCE, lif.theta);
                may_cross(u, i, lif.theta, decay.horizon(max_k), i, slack)
            }
    }

    /// [`float_lanes`]: eight lanes at a time in [`wide::f32x8`], the kernel's operations in
    /// the kernel's order (no fused multiply-add), so every lane equals [`Lif::step`] and
    /// [`can_cross`](Precision::can_cross) bit for bit. A chunk with no stepped lane is
    /// skipped, and the bound only evaluated where it is needed.
    fn step_lanes(&self, lif: &Lif<f32>, decay: &Decay, lanes: Lanes<'_, Self>) -> LaneBits {
        lif.specialise(
            #[inline(always)]
            |lif| float_lanes(&lif, decay, lanes),
        )
    }

    fn advance_cost(_k: u32) -> u64 {
        1
    }

    fn next_crossing(
        &self,
        lif: &Lif<f32>,
        decay: &Decay,
        u0: f32,
        spiked0: bool,
        i: f32,
        max_k: u32,
    ) -> (Option<u32>, u64) {
        if max_k == 0 {
            return (None, 0);
        }
        let theta = lif.theta;
        let (base, offset) = Self::origin(lif, u0, spiked0, i);
        let mut work = u64::from(offset);
        if offset == 1 && base > theta {
            return (Some(1), work);
        }
        // No crossing is possible when the trajectory stays below θ: with I ≤ 0 every
        // closed-form value is ≤ max(base, 0); with β < 1 it stays between base and the
        // asymptote I/(1-β) (the margin covers the closed form's rounding).
        if base <= theta && i <= 0.0 {
            return (None, work);
        }
        if let Some(gain) = decay.gain {
            let (b, asymptote) = (f64::from(base), f64::from(i) * gain);
            let margin = CLOSED_FORM_MARGIN * (b.abs() + asymptote.abs() + f64::from(theta));
            if b.max(asymptote) + margin < f64::from(theta) {
                return (None, work);
            }
        }
        for k in (1 + offset)..=max_k {
            work += 1;
            if Self::closed_form(decay, base, i, k - offset) > theta {
                return (Some(k), work);
            }
        }
        (None, work)
    }
}

/// Fixed-point arithmetic with `frac_bits` fractional bits (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fixed {
    frac_bits: u32,
}

impl Fixed {
    /// Largest supported number of fractional bits.
    pub const MAX_FRAC_BITS: u32 = 30;

    /// Fixed point with `frac_bits` (0 to 30) fractional bits.
    pub fn new(frac_bits: u32) -> Result<Self, crate::BuildError> {
        if frac_bits > Self::MAX_FRAC_BITS {
            return Err(crate::BuildError::FixedPoint(format!(
                "{frac_bits} fractional bits requested, at most {} are supported",
                Self::MAX_FRAC_BITS
            )));
        }
        Ok(Self { frac_bits })
    }

    /// Number of fractional bits.
    pub fn frac_bits(&self) -> u32 {
        self.frac_bits
    }

    /// `round(x / 2^F)`, ties towards +∞.
    fn round_shift(&self, x: i64) -> i64 {
        match self.frac_bits {
            0 => x,
            f => x.saturating_add(1 << (f - 1)) >> f,
        }
    }

    fn saturate(x: i64) -> i32 {
        x.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32
    }
}

impl LifMath for Fixed {
    type Value = i32;
    type Sum = i64;
    type Spike = bool;

    /// `round(β u / 2^F)`.
    #[inline(always)]
    fn leak(&self, beta: i32, u: i32) -> i64 {
        self.round_shift(i64::from(beta) * i64::from(u))
    }
    #[inline(always)]
    fn charge(&self, v: i64, i: i32) -> i64 {
        v + i64::from(i)
    }
    #[inline(always)]
    fn subtract(&self, v: i64, theta: i32, r: bool) -> i64 {
        if r { v - i64::from(theta) } else { v }
    }
    #[inline(always)]
    fn keep(&self, u: i32, r: bool) -> i32 {
        if r { 0 } else { u }
    }
    #[inline(always)]
    fn settle(&self, v: i64) -> i32 {
        Self::saturate(v)
    }
    #[inline(always)]
    fn widen(&self, u: i32) -> i64 {
        i64::from(u)
    }
    #[inline(always)]
    fn fires(&self, u: i32, theta: i32) -> bool {
        u > theta
    }
}

impl Precision for Fixed {
    type Acc = i64;
    type Delta = i64;
    const EXACT: bool = true;

    fn value(&self, x: f32) -> i32 {
        let scaled = (f64::from(x) * f64::from(1u32 << self.frac_bits)).round();
        scaled.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
    fn to_f32(&self, v: i32) -> f32 {
        (f64::from(v) / f64::from(1u32 << self.frac_bits)) as f32
    }
    fn one(&self) -> i32 {
        1 << self.frac_bits
    }
    fn is_zero(v: i32) -> bool {
        v == 0
    }
    fn bias(&self, b: i32) -> i64 {
        i64::from(b) << self.frac_bits
    }
    fn add(&self, a: i64, b: i64) -> i64 {
        a + b
    }
    #[inline(always)]
    fn mac(&self, acc: i64, w: i32, x: i32) -> i64 {
        acc + i64::from(w) * i64::from(x)
    }
    fn delta(&self, new: i32, old: i32) -> i64 {
        i64::from(new) - i64::from(old)
    }
    #[inline(always)]
    fn mac_delta(&self, acc: i64, w: i32, delta: i64) -> i64 {
        acc + i64::from(w) * delta
    }
    #[inline(always)]
    fn accumulate(&self, acc: i64, w: i32) -> i64 {
        acc + (i64::from(w) << self.frac_bits)
    }
    fn current(&self, acc: i64) -> i32 {
        Self::saturate(self.round_shift(acc))
    }
    /// `fan_in · max|w| · 2^31 + max|b| · 2^F` (inputs saturate to `i32`).
    fn accumulator_bound(&self, fan_in: usize, weights: &[i32], bias: &[i32]) -> f64 {
        let max_abs = |v: &[i32]| v.iter().map(|x| f64::from(*x).abs()).fold(0.0, f64::max);
        fan_in as f64 * max_abs(weights) * 2f64.powi(31)
            + max_abs(bias) * f64::from(1u32 << self.frac_bits)
    }

    /// Replays [`Lif::step`] `k` times: fixed point has no exact closed form.
    fn advance(
        &self,
        lif: &Lif<i32>,
        _decay: &Decay,
        u0: i32,
        spiked0: bool,
        i: i32,
        k: u32,
    ) -> (i32, bool) {
        let (mut u, mut spiked) = (u0, spiked0);
        for _ in 0..k {
            (u, spiked) = lif.step(self, u, spiked, i);
        }
        (u, spiked)
    }

    /// `round(β u) ≤ b u + 1/2` with `b = β·2^-F ∈ [0, 1]`, so [`may_cross`] (in f64, raw
    /// units) holds with the per-step input `I + 1/2`, `b^K` and `Σ_{m<K} b^m`, and the
    /// slack 1 for the f64 arithmetic of the bound.
    fn can_cross(
        &self,
        lif: &Lif<i32>,
        _decay: &Decay,
        u: i32,
        spiked: bool,
        i: i32,
        max_k: u32,
    ) -> bool {
        if spiked {
            return true;
        }
        if max_k == 0 {
            return false;
        }
        let b = f64::from(lif.beta) / f64::from(1u32 << self.frac_bits);
        let k = max_k.min(i32::MAX as u32) as i32;
        let pow = b.powi(k);
        let sum = if b < 1.0 {
            (1.0 - pow) / (1.0 - b)
        } else {
            f64::from(k)
        };
        let i = f64::from(i);
        let horizon = Horizon { pow, sum };
        may_cross(
            f64::from(u),
            i,
            f64::from(lif.theta),
            horizon,
            i + 0.5,
            |_, _| 1.0,
        )
    }

    fn advance_cost(k: u32) -> u64 {
        u64::from(k)
    }

    fn next_crossing(
        &self,
        lif: &Lif<i32>,
        _decay: &Decay,
        u0: i32,
        spiked0: bool,
        i: i32,
        max_k: u32,
    ) -> (Option<u32>, u64) {
        let (mut u, mut spiked) = (u0, spiked0);
        for k in 1..=max_k {
            let prev = u;
            (u, spiked) = lif.step(self, u, spiked, i);
            if spiked {
                return (Some(k), u64::from(k));
            }
            // Below θ with I ≤ 0 (β ≤ 1 so round(β u) ≤ max(u, 0)), or at a fixed point: never.
            if (i <= 0 && u <= lif.theta) || (k > 1 && u == prev) {
                return (None, u64::from(k));
            }
        }
        (None, u64::from(max_k))
    }
}

#[cfg(test)]
mod tests {
    //! [`Float`]'s SIMD [`Precision::step_lanes`] against the neuron-by-neuron [`step_each`].

    use super::*;
    use crate::lif::{ResetMode, ResetTiming};
    use proptest::prelude::*;

    fn lif() -> impl Strategy<Value = LifParams> {
        let reset = prop_oneof![
            Just(ResetMode::Subtract),
            Just(ResetMode::Zero),
            Just(ResetMode::None)
        ];
        let timing = prop_oneof![Just(ResetTiming::Delayed), Just(ResetTiming::Immediate)];
        (0.0f32..=1.0, 0.2f32..2.0, reset, timing).prop_map(|(beta, theta, reset, timing)| {
            LifParams::new(beta, theta)
                .with_reset(reset)
                .with_timing(timing)
        })
    }

    /// Membranes and currents around θ (so that both sides of every comparison occur).
    fn values(n: usize) -> impl Strategy<Value = Vec<f32>> {
        proptest::collection::vec(
            prop_oneof![-3.0f32..3.0, Just(0.0), Just(1.0), Just(-0.0)],
            n,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn simd_lanes_equal_the_scalar_steps(
            params in lif(),
            chunks in 1usize..=8,
            seed in any::<[u64; 4]>(),
            max_k in 0u32..=20,
            with_pulse in any::<bool>(),
            u in values(64),
            held in values(64),
            pulse in values(64),
        ) {
            let n = chunks * LANES;
            let valid = u64::MAX >> (64 - n);
            let [spiked, stepped, bound, _] = seed.map(|s| s & valid);
            let bound = bound & stepped;
            let (float, lif) = (Float, Float.lif(&params));
            let decay = Decay::new(params.beta, 20);
            // As in the executor, only stepped neurons have a pulse.
            let pulse: Vec<f32> = (0..n)
                .map(|b| if stepped >> b & 1 != 0 { pulse[b] } else { 0.0 })
                .collect();
            let run = |simd: bool| {
                let (mut u, mut pulse) = (u[..n].to_vec(), pulse.clone());
                let lanes = Lanes::<Float> {
                    u: &mut u,
                    held: &held[..n],
                    pulse: with_pulse.then_some(&mut pulse[..]),
                    spiked,
                    stepped,
                    bound,
                    max_k,
                };
                let bits = if simd {
                    float.step_lanes(&lif, &decay, lanes)
                } else {
                    step_each(&float, &lif, &decay, lanes)
                };
                let spiked = bits.spiked & stepped;
                let can = bits.can & bound & !spiked;
                let u: Vec<u32> = u.iter().map(|v| v.to_bits()).collect();
                (u, pulse, spiked, can)
            };
            prop_assert_eq!(run(true), run(false));
        }
    }
}
