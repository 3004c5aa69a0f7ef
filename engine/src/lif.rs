//! The leaky integrate-and-fire neuron (snnTorch `Leaky` semantics): its parameters and the one
//! step function that the trainer, both executors and every precision run ([`Lif::step`]).
//!
//! Discrete time, `H(x) = 1 if x > 0`, `u_{-1} = 0`. With the default (delayed, subtractive) reset:
//!
//! ```text
//! reset_t = H(u_{t-1} - θ)            (= s_{t-1})
//! u_t     = β u_{t-1} + I_t - reset_t θ
//! s_t     = H(u_t - θ)
//! ```
//!
//! Reset to zero (delayed) follows snnTorch's `_base_zero`: `u_t = β (1 - reset_t) u_{t-1} + I_t`.
//! No reset: `u_t = β u_{t-1} + I_t`. The immediate reset (snnTorch `reset_delay=False`) applies
//! the reset in the step that spiked: `v_t = β u_{t-1} + I_t`, `s_t = H(v_t - θ)`,
//! `u_t = v_t - s_t θ` (subtract) or `(1 - s_t) v_t` (zero).
//!
//! The kernel is written once over a [`LifMath`], which says what `β u`, `+ I`, `- r θ`,
//! `(1 - r) u` and `H` mean in one number type at one lane width: f32 and fixed point
//! ([`Float`](crate::Float), [`Fixed`](crate::Fixed)), eight f32 lanes
//! ([`wide::f32x8`]), and f32 or f64 with graded spikes `r ∈ [0, 1]` ([`Graded`], the trainer).
//! The operation order is fixed by the kernel: `(β u + I) - θ`, no fused multiply-add. The
//! crossing bound of the event executor is written once too ([`may_cross`]).

use serde::{Deserialize, Serialize};
use std::marker::PhantomData;
use std::ops::{Add, BitAnd, BitOr, Mul};
use wide::{CmpGt, f32x8};

/// The f32 tolerance, relative to `max(1, θ, max_t |u_t|)`, within which the event executor's
/// membranes agree with the dense executor's; also the relative rounding margin of the f32
/// crossing bound (`F32_TOLERANCE · (|u| + |I Σβ^m| + θ)`).
pub const F32_TOLERANCE: f32 = 1e-4;

/// What a spike does to the membrane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ResetMode {
    /// `u ← u - θ` (snnTorch `reset_mechanism="subtract"`, the default).
    #[default]
    Subtract,
    /// `u ← 0` (snnTorch `reset_mechanism="zero"`).
    Zero,
    /// The membrane is left alone (snnTorch `reset_mechanism="none"`).
    None,
}

/// When the reset of a spike at step `t` is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum ResetTiming {
    /// In step `t + 1`, computed from `u_t` (snnTorch `reset_delay=True`, the default).
    #[default]
    Delayed,
    /// In step `t` itself, after the spike is emitted (snnTorch `reset_delay=False`).
    Immediate,
}

/// Parameters of one LIF population. Valid when `0 ≤ β ≤ 1` and `θ > 0`, both finite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LifParams {
    /// Membrane decay per step, `β`.
    pub beta: f32,
    /// Firing threshold, `θ`.
    pub threshold: f32,
    /// Reset mechanism.
    pub reset: ResetMode,
    /// Reset timing.
    pub timing: ResetTiming,
}

impl Default for LifParams {
    /// The paper's and snnTorch's defaults: β = 0.9, θ = 1, delayed reset by subtraction.
    fn default() -> Self {
        Self {
            beta: 0.9,
            threshold: 1.0,
            reset: ResetMode::Subtract,
            timing: ResetTiming::Delayed,
        }
    }
}

impl LifParams {
    /// Parameters with the given β and θ and the default (delayed, subtractive) reset.
    pub fn new(beta: f32, threshold: f32) -> Self {
        Self {
            beta,
            threshold,
            ..Self::default()
        }
    }

    /// The same parameters with another reset mechanism.
    pub fn with_reset(self, reset: ResetMode) -> Self {
        Self { reset, ..self }
    }

    /// The same parameters with another reset timing.
    pub fn with_timing(self, timing: ResetTiming) -> Self {
        Self { timing, ..self }
    }

    /// The kernel's parameters, with β and θ converted by `value` (identity for f32).
    pub fn lif<V>(&self, value: impl Fn(f32) -> V) -> Lif<V> {
        Lif {
            beta: value(self.beta),
            theta: value(self.threshold),
            reset: self.reset,
            timing: self.timing,
        }
    }
}

/// The arithmetic the kernel runs in: one number type at one lane width. Every operation
/// acts lane by lane; `β` and `θ` come as `Value`s (splatted where there are lanes).
pub trait LifMath {
    /// Membranes, currents, β and θ.
    type Value: Copy;
    /// `β u + I` before it becomes a membrane (`i64` in fixed point, else `Value`).
    type Sum: Copy;
    /// A reset or spike indicator `r`: 0 or 1 (`bool`, a SIMD lane mask), or a graded value in
    /// `[0, 1]` ([`Graded`]).
    type Spike: Copy;

    /// `β u`.
    fn leak(&self, beta: Self::Value, u: Self::Value) -> Self::Sum;
    /// `v + I`.
    fn charge(&self, v: Self::Sum, i: Self::Value) -> Self::Sum;
    /// `v - r θ`.
    fn subtract(&self, v: Self::Sum, theta: Self::Value, r: Self::Spike) -> Self::Sum;
    /// `(1 - r) u`.
    fn keep(&self, u: Self::Value, r: Self::Spike) -> Self::Value;
    /// `v` as a membrane (saturated to the value range in fixed point).
    fn settle(&self, v: Self::Sum) -> Self::Value;
    /// `u` as a sum.
    fn widen(&self, u: Self::Value) -> Self::Sum;
    /// `H(u - θ)`: 1 exactly when `u > θ`.
    fn fires(&self, u: Self::Value, theta: Self::Value) -> Self::Spike;
}

/// LIF parameters in one number type, and the neuron kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lif<V> {
    /// `β`.
    pub beta: V,
    /// `θ`.
    pub theta: V,
    /// Reset mechanism.
    pub reset: ResetMode,
    /// Reset timing.
    pub timing: ResetTiming,
}

impl<V: Copy> Lif<V> {
    /// The same parameters with β and θ converted by `f` (e.g. splatted into lanes).
    pub fn map<W>(&self, f: impl Fn(V) -> W) -> Lif<W> {
        Lif {
            beta: f(self.beta),
            theta: f(self.theta),
            reset: self.reset,
            timing: self.timing,
        }
    }

    /// `f(self)` with the reset mode and timing as constants: with an `#[inline(always)]`
    /// closure, each of the six combinations gets its own copy of `f` with the kernel's
    /// branches on them folded away (for a loop that steps many lanes with one parameter set).
    #[inline(always)]
    pub fn specialise<R>(&self, f: impl FnOnce(Self) -> R) -> R {
        use ResetMode::{None, Subtract, Zero};
        use ResetTiming::{Delayed, Immediate};
        let with = |timing, reset| Lif {
            timing,
            reset,
            ..*self
        };
        match (self.timing, self.reset) {
            (Delayed, Subtract) => f(with(Delayed, Subtract)),
            (Delayed, Zero) => f(with(Delayed, Zero)),
            (Delayed, None) => f(with(Delayed, None)),
            (Immediate, Subtract) => f(with(Immediate, Subtract)),
            (Immediate, Zero) => f(with(Immediate, Zero)),
            (Immediate, None) => f(with(Immediate, None)),
        }
    }

    /// Whether a spike changes the next step's update (delayed timing, a reset other than `None`).
    pub fn delayed_reset(&self) -> bool {
        self.timing == ResetTiming::Delayed && self.reset != ResetMode::None
    }

    /// The membrane before this step's spike, from `u_{t-1}`, the reset `r_t = s_{t-1}` and
    /// `I_t`: with delayed timing `(β u + I) - r θ`, `β ((1 - r) u) + I` or `β u + I` by reset
    /// mode; with immediate timing `β u + I` (`r` is not used).
    #[inline(always)]
    pub fn integrate<M: LifMath<Value = V>>(&self, m: &M, u: V, r: M::Spike, i: V) -> V {
        let (beta, theta) = (self.beta, self.theta);
        match (self.timing, self.reset) {
            (ResetTiming::Delayed, ResetMode::Subtract) => {
                m.settle(m.subtract(m.charge(m.leak(beta, u), i), theta, r))
            }
            (ResetTiming::Delayed, ResetMode::Zero) => {
                m.settle(m.charge(m.leak(beta, m.keep(u, r)), i))
            }
            _ => m.settle(m.charge(m.leak(beta, u), i)),
        }
    }

    /// The end of a step from `v` = [`integrate`](Self::integrate): `s_t = H(v - θ)`, and
    /// `u_t = v - s θ` or `(1 - s) v` with immediate timing, else `u_t = v`.
    #[inline(always)]
    pub fn fire<M: LifMath<Value = V>>(&self, m: &M, v: V) -> (V, M::Spike) {
        let s = m.fires(v, self.theta);
        let u = match (self.timing, self.reset) {
            (ResetTiming::Immediate, ResetMode::Subtract) => {
                m.settle(m.subtract(m.widen(v), self.theta, s))
            }
            (ResetTiming::Immediate, ResetMode::Zero) => m.keep(v, s),
            _ => v,
        };
        (u, s)
    }

    /// One step `(u_{t-1}, s_{t-1}, I_t) -> (u_t, s_t)`.
    #[inline(always)]
    pub fn step<M: LifMath<Value = V>>(&self, m: &M, u: V, s: M::Spike, i: V) -> (V, M::Spike) {
        self.fire(m, self.integrate(m, u, s, i))
    }
}

/// f32 or f64 arithmetic with graded spikes `r ∈ [0, 1]` in the same type: `v - r θ`,
/// `(1 - r) u`, and `H` as 0 or 1. The trainer's forward pass (its smooth spike function feeds
/// graded resets back). With the spikes `H` gives (`r = 1` only after `u > θ > 0`) and finite
/// membranes it computes what [`Float`](crate::Float) does, bit for bit.
#[derive(Debug)]
pub struct Graded<T>(PhantomData<T>);

impl<T> Graded<T> {
    /// The arithmetic.
    pub const fn new() -> Self {
        Self(PhantomData)
    }
}

impl<T> Default for Graded<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T> Clone for Graded<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Graded<T> {}

impl<T: num_traits::Float> LifMath for Graded<T> {
    type Value = T;
    type Sum = T;
    type Spike = T;

    #[inline(always)]
    fn leak(&self, beta: T, u: T) -> T {
        beta * u
    }
    #[inline(always)]
    fn charge(&self, v: T, i: T) -> T {
        v + i
    }
    #[inline(always)]
    fn subtract(&self, v: T, theta: T, r: T) -> T {
        v - r * theta
    }
    #[inline(always)]
    fn keep(&self, u: T, r: T) -> T {
        (T::one() - r) * u
    }
    #[inline(always)]
    fn settle(&self, v: T) -> T {
        v
    }
    #[inline(always)]
    fn widen(&self, u: T) -> T {
        u
    }
    #[inline(always)]
    fn fires(&self, u: T, theta: T) -> T {
        if u > theta { T::one() } else { T::zero() }
    }
}

/// Lanes of the crossing bound [`may_cross`]: `f32`, `f64` and [`wide::f32x8`].
pub trait BoundLane: Copy + Add<Output = Self> + Mul<Output = Self> {
    /// Per-lane truth values.
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask>;
    /// `0`.
    const ZERO: Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `max(x, y)`.
    fn max(self, other: Self) -> Self;
    /// `x > y`.
    fn gt(self, other: Self) -> Self::Mask;
}

macro_rules! scalar_bound_lane {
    ($($t:ty),*) => {$(
        impl BoundLane for $t {
            type Mask = bool;
            const ZERO: Self = 0.0;
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                <$t>::max(self, other)
            }
            #[inline(always)]
            fn gt(self, other: Self) -> bool {
                self > other
            }
        }
    )*};
}
scalar_bound_lane!(f32, f64);

impl BoundLane for f32x8 {
    type Mask = f32x8;
    const ZERO: Self = f32x8::ZERO;
    #[inline(always)]
    fn abs(self) -> Self {
        f32x8::abs(self)
    }
    /// `fast_max`: the same as `f32::max` unless a lane is NaN, where the bound is false anyway.
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        self.fast_max(other)
    }
    #[inline(always)]
    fn gt(self, other: Self) -> f32x8 {
        self.cmp_gt(other)
    }
}

/// `β^K` and `Σ_{m<K} β^m` for a horizon of `K` steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon<L> {
    /// `β^K`.
    pub pow: L,
    /// `Σ_{m<K} β^m`.
    pub sum: L,
}

/// Whether a neuron that did not just spike, at `u` under the constant current `i`, may cross
/// θ within the `K ≥ 1` steps of `horizon`. Without a spike `u_k = A + β^k (u - A)` with
/// `A = I / (1 - β)` moves monotonically from `u` towards `A` (for β = 1 it moves by `I` per
/// step), so with `per_step ≥ I` the largest input a step can add (more than `I` where products
/// are rounded), `max_{1≤k≤K} u_k ≤ max(u, end)`, `end = β^K u + Σ_{m<K} β^m per_step`. The
/// answer is `false` (no crossing possible) when `u ≤ θ ∧ I ≤ 0`, or when
/// `max(u, end) + slack(u, drive) ≤ θ` with `drive = Σ_{m<K} β^m per_step` and `slack` the
/// arithmetic's rounding allowance.
#[inline(always)]
pub fn may_cross<L: BoundLane>(
    u: L,
    i: L,
    theta: L,
    horizon: Horizon<L>,
    per_step: L,
    slack: impl FnOnce(L, L) -> L,
) -> L::Mask {
    let drive = horizon.sum * per_step;
    let end = horizon.pow * u + drive;
    let slack = slack(u, drive);
    let reachable = u.gt(theta) | i.gt(L::ZERO);
    reachable & (u.max(end) + slack).gt(theta)
}

/// The f32 crossing bound's slack: `tolerance · (|u| + |drive| + θ)`.
#[inline(always)]
pub fn relative_slack<L: BoundLane>(tolerance: L, theta: L) -> impl Fn(L, L) -> L {
    move |u, drive| tolerance * (u.abs() + drive.abs() + theta)
}
