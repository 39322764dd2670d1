//! Time discretisation: one-step θ-schemes and the Fractional-Step-θ scheme (thesis §2.7,
//! SPEC §2).
//!
//! Every scheme is a sequence of one-step θ sub-steps (kᵢ, θᵢ): from (uⁿ, tⁿ) to
//! tⁿ + kᵢ with the implicit weight θᵢ on the new state and 1 − θᵢ on the old one.
//!
//! * backward Euler: (k, 1) — first order, strongly A-stable;
//! * Crank–Nicolson: (k, ½) — second order, the thesis' default, only A-stable;
//! * Fractional-Step-θ (Glowinski 1985; Turek 1999, "Efficient Solvers for Incompressible
//!   Flow Problems", §3.2): θ = 1 − √2/2, θ′ = 1 − 2θ, α = (1 − 2θ)/(1 − θ), β = 1 − α;
//!   sub-steps (θk, α), (θ′k, β), (θk, α) — second order and strongly A-stable.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimeScheme {
    BackwardEuler,
    CrankNicolson,
    /// A one-step θ-scheme with the given θ ∈ [½, 1].
    Theta(f64),
    FractionalStep,
}

impl TimeScheme {
    /// The sub-steps (kᵢ, θᵢ) of one macro step of size `k`.
    pub fn substeps(self, k: f64) -> Vec<(f64, f64)> {
        match self {
            TimeScheme::BackwardEuler => vec![(k, 1.0)],
            TimeScheme::CrankNicolson => vec![(k, 0.5)],
            TimeScheme::Theta(theta) => vec![(k, theta)],
            TimeScheme::FractionalStep => {
                let theta = 1.0 - std::f64::consts::FRAC_1_SQRT_2;
                let theta_p = 1.0 - 2.0 * theta;
                let alpha = theta_p / (1.0 - theta);
                let beta = 1.0 - alpha;
                vec![(theta * k, alpha), (theta_p * k, beta), (theta * k, alpha)]
            }
        }
    }

    /// The sub-steps of a macro step of size `k` that starts at a discontinuity of the data
    /// (an incompatible initial state, a boundary condition switched off): for the schemes
    /// that are not strongly A-stable (θ = ½), Rannacher's start-up, two backward Euler
    /// steps of k/2 (Rannacher 1984, Luskin & Rannacher 1982; with two half steps the global
    /// error stays O(k²), Giles & Carter 2006); the stiff error components such a
    /// discontinuity excites are then damped instead of oscillating with period 2k. Strongly
    /// A-stable schemes (backward Euler, θ > ½, Fractional-Step-θ) keep their own sub-steps.
    pub fn substeps_after_discontinuity(self, k: f64) -> Vec<(f64, f64)> {
        match self {
            TimeScheme::CrankNicolson => vec![(0.5 * k, 1.0), (0.5 * k, 1.0)],
            TimeScheme::Theta(t) if t <= 0.5 => vec![(0.5 * k, 1.0), (0.5 * k, 1.0)],
            other => other.substeps(k),
        }
    }

    /// The short name used in tables and scene files.
    pub fn name(self) -> String {
        match self {
            TimeScheme::BackwardEuler => "be".into(),
            TimeScheme::CrankNicolson => "cn".into(),
            TimeScheme::Theta(t) => format!("theta-{t}"),
            TimeScheme::FractionalStep => "fs".into(),
        }
    }

    /// The formal order of accuracy.
    pub fn order(self) -> f64 {
        match self {
            TimeScheme::BackwardEuler => 1.0,
            TimeScheme::Theta(t) if (t - 0.5).abs() > 1e-12 => 1.0,
            _ => 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substeps_add_up_to_the_macro_step() {
        for s in [
            TimeScheme::BackwardEuler,
            TimeScheme::CrankNicolson,
            TimeScheme::Theta(0.6),
            TimeScheme::FractionalStep,
        ] {
            let total: f64 = s.substeps(0.3).iter().map(|(k, _)| k).sum();
            assert!((total - 0.3).abs() < 1e-15);
        }
    }

    /// On y′ = λy the schemes' amplification factors give their orders: the error of one
    /// step is O(k^{p+1}).
    #[test]
    fn amplification_factors_have_the_formal_order() {
        let lambda = -1.3;
        for s in [
            TimeScheme::BackwardEuler,
            TimeScheme::CrankNicolson,
            TimeScheme::FractionalStep,
        ] {
            let err = |k: f64| {
                let mut y = 1.0;
                for (ki, th) in s.substeps(k) {
                    // (1 − θ k λ) y⁺ = (1 + (1 − θ) k λ) y
                    y *= (1.0 + (1.0 - th) * ki * lambda) / (1.0 - th * ki * lambda);
                }
                (y - (lambda * k).exp()).abs()
            };
            let order_local = (err(0.01) / err(0.005)).log2();
            assert!(
                (order_local - (s.order() + 1.0)).abs() < 0.1,
                "{s:?}: local order {order_local}"
            );
        }
    }
}
