//! Levenberg–Marquardt regularisation: the μ added to the diagonal of a
//! Hessian block (ILQR's and DDP's `Q_uu`, ODE's `H_uu`) until it is
//! positive definite, and its schedule.

use crate::options::Options;

/// How μ grows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Schedule {
    /// Tassa, Erez & Todorov (2012): μ grows and shrinks geometrically with
    /// an accelerating factor δ (`δ ← max(f, δ f)`, `μ ← max(μ_min, μ δ)`).
    Accelerating,
    /// Plain doubling-type growth `μ ← max(μ_min, f μ)`, no memory.
    Geometric,
}

/// The regularisation μ and its schedule.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Regularization {
    /// The current μ, relative to `scale`.
    pub mu: f64,
    /// What μ is relative to: the diagonal added is `μ · scale`.
    scale: f64,
    delta: f64,
    factor: f64,
    min: f64,
    max: f64,
    schedule: Schedule,
}

impl Regularization {
    /// ILQR's and DDP's: Tassa's schedule with the options' μ settings.
    pub(crate) fn from_options(opts: &Options) -> Self {
        Self::new(
            opts.mu_init,
            opts.mu_min,
            opts.mu_max,
            opts.mu_factor,
            Schedule::Accelerating,
        )
    }

    /// μ starting at `init`, growing by `factor` from at least `min` up to
    /// `max`.
    pub(crate) fn new(init: f64, min: f64, max: f64, factor: f64, schedule: Schedule) -> Self {
        Self {
            mu: init,
            scale: 1.0,
            delta: 1.0,
            factor,
            min,
            max,
            schedule,
        }
    }

    /// Makes μ relative to the control cost of the solve (`control_scale`,
    /// fixed by its first linearisation,
    /// [`control_cost_scale`](crate::stages::linearize::control_cost_scale);
    /// NaN before it), so that the options' μ are relative and scaling the
    /// cost scales nothing else.
    pub(crate) fn relative_to_control_cost(&mut self, control_scale: f64) {
        self.scale = if control_scale.is_nan() {
            1.0
        } else {
            control_scale
        };
    }

    /// The value added to the Hessian's diagonal, `μ · scale`.
    pub(crate) fn added(&self) -> f64 {
        self.mu * self.scale
    }

    /// Increases μ; returns false once it exceeds its maximum.
    pub(crate) fn increase(&mut self) -> bool {
        self.delta = match self.schedule {
            Schedule::Accelerating => self.factor.max(self.delta * self.factor),
            Schedule::Geometric => self.factor,
        };
        self.mu = self.min.max(self.mu * self.delta);
        self.mu <= self.max
    }

    /// Decreases μ after a step whose actual reduction was `ratio` times
    /// the predicted one, by Nielsen's rule (Madsen, Nielsen & Tingleff,
    /// *Methods for non-linear least squares problems*, 2004, eq. 2.21):
    /// `μ ← μ · max(1/3, 1 − (2ρ − 1)³)` (never up; to 0 below its
    /// minimum) — a step the model predicted well (ρ ≈ 1) cuts μ by 3, a
    /// poorly predicted one barely — and restarts the growth factor.
    pub(crate) fn decrease_by_ratio(&mut self, ratio: f64) {
        let factor = (1.0 - (2.0 * ratio - 1.0).powi(3)).clamp(1.0 / 3.0, 1.0);
        self.delta = 1.0;
        self.mu *= if factor.is_nan() { 1.0 / 3.0 } else { factor };
        if self.mu < self.min {
            self.mu = 0.0;
        }
    }

    /// Decreases μ (to 0 below its minimum).
    pub(crate) fn decrease(&mut self) {
        self.delta = (1.0 / self.factor).min(self.delta / self.factor);
        self.mu *= self.delta;
        if self.mu < self.min {
            self.mu = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules() {
        let mut tassa = Regularization::new(0.0, 1e-6, 1e-3, 2.0, Schedule::Accelerating);
        let mut seen = Vec::new();
        while tassa.increase() {
            seen.push(tassa.mu);
        }
        // μ_min, then ×4, ×8, ×16, … until past μ_max
        assert_eq!(seen, [1e-6, 4e-6, 3.2e-5, 5.12e-4]);
        let mut plain = Regularization::new(0.0, 1.0, 8.0, 2.0, Schedule::Geometric);
        let mut seen = Vec::new();
        while plain.increase() {
            seen.push(plain.mu);
        }
        assert_eq!(seen, [1.0, 2.0, 4.0, 8.0]);
    }
}
