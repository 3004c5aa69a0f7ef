//! Tracking noise: what a drone tracker's estimate adds to the true state.
//!
//! Position errors along and across the road follow a stationary first-order Gauss–Markov
//! (AR(1)) process per vehicle, `n_{k+1} = ρ n_k + √(1 − ρ²) σ ε_k`, `ρ = exp(−Δt / τ)`,
//! `n_0 ~ N(0, σ²)`: a few centimetres that drift slowly, as the error of a smoothed track does,
//! so that the estimated centre crosses a lane marking once rather than chattering. Speed and
//! acceleration estimates get white Gaussian noise.

use super::config::{FRAME_PERIOD, SynthConfig};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// The noise model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TrackingNoise {
    /// `σ` of the position error (m).
    position: f64,
    /// `ρ = exp(−Δt / τ)`.
    rho: f64,
    /// Standard deviations of the speed and acceleration errors.
    velocity: f64,
    acceleration: f64,
}

/// One vehicle's position error, along and across the road (m).
pub(crate) type PositionError = [f64; 2];

impl TrackingNoise {
    /// The model of `cfg`.
    pub fn new(cfg: &SynthConfig) -> Self {
        TrackingNoise {
            position: cfg.position_noise,
            rho: (-FRAME_PERIOD / cfg.position_noise_correlation_seconds).exp(),
            velocity: cfg.velocity_noise,
            acceleration: cfg.acceleration_noise,
        }
    }

    /// The next position error after `previous` (the stationary draw when there is none).
    pub fn position_error(
        &self,
        rng: &mut impl Rng,
        previous: Option<PositionError>,
    ) -> PositionError {
        let mut draw = || -> f64 { StandardNormal.sample(rng) };
        match previous {
            None => [self.position * draw(), self.position * draw()],
            Some(p) => {
                let q = (1.0 - self.rho * self.rho).sqrt() * self.position;
                [self.rho * p[0] + q * draw(), self.rho * p[1] + q * draw()]
            }
        }
    }

    /// A speed error (m/s).
    pub fn velocity_error(&self, rng: &mut impl Rng) -> f64 {
        let e: f64 = StandardNormal.sample(rng);
        self.velocity * e
    }

    /// An acceleration error (m/s²).
    pub fn acceleration_error(&self, rng: &mut impl Rng) -> f64 {
        let e: f64 = StandardNormal.sample(rng);
        self.acceleration * e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn position_error_is_stationary_with_the_stated_deviation_and_correlation() {
        let cfg = SynthConfig::default();
        let noise = TrackingNoise::new(&cfg);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 200_000;
        let mut e = noise.position_error(&mut rng, None);
        let (mut sum2, mut lag1) = (0.0, 0.0);
        for _ in 0..n {
            let next = noise.position_error(&mut rng, Some(e));
            sum2 += next[1] * next[1];
            lag1 += next[1] * e[1];
            e = next;
        }
        let sd = (sum2 / n as f64).sqrt();
        let rho = lag1 / sum2;
        assert!((sd - cfg.position_noise).abs() < 0.002, "sd {sd}");
        let expected = (-FRAME_PERIOD / cfg.position_noise_correlation_seconds).exp();
        assert!((rho - expected).abs() < 0.005, "rho {rho} vs {expected}");
        // Frame-to-frame steps are far smaller than the error itself.
        let step = (2.0 * (1.0 - expected)).sqrt() * cfg.position_noise;
        assert!(step < 0.3 * cfg.position_noise);
    }
}
