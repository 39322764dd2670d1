//! The formulations of the elastic model (SPEC §1) by name, as scene files, the command
//! line and the suites name them, and how each is set up for the solver.

use eulerfsi::solid::elastic::Formulation;
use serde::Deserialize;

/// The formulations of the elastic model (SPEC §1), as the cylinder-shear set-up and the
/// scene files name them: `thesis` (B = I in the solid, 0 in the fluid, the initial jump
/// smoothed over ε = epsilon-cells·h), `thesis-sharp` (the same with the thesis' sharp
/// nodal jump),
/// `blended` (Sugiyama et al.: σ_s = H_ε(φ) G (B − I), ε = epsilon-cells·h, B relaxed to I
/// with a fixed time τ_r where the fluid is more than ε from the interface).
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FormulationName {
    #[default]
    Thesis,
    ThesisSharp,
    Blended,
}

impl FormulationName {
    /// By the name used in scene files and on the command line.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "thesis" => Some(Self::Thesis),
            "thesis-sharp" => Some(Self::ThesisSharp),
            "blended" => Some(Self::Blended),
            _ => None,
        }
    }

    /// The solver's formulation and the width of the initial B transition, for the
    /// smoothing width `epsilon` (blended H_ε), the initial-B width `initial_b_width` of
    /// `thesis` (0 for `thesis-sharp`: the thesis' nodal jump) and the fluid relaxation time
    /// of `blended` (None: no relaxation; module doc of `eulerfsi::solid::elastic`).
    pub fn setup(
        self,
        epsilon: f64,
        initial_b_width: f64,
        relax_time: Option<f64>,
    ) -> (Formulation, f64) {
        match self {
            Self::Thesis => (Formulation::Thesis, initial_b_width),
            Self::ThesisSharp => (Formulation::Thesis, 0.0),
            Self::Blended => (
                Formulation::Blended {
                    epsilon,
                    relax_time,
                },
                initial_b_width,
            ),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::ThesisSharp => "thesis-sharp",
            Self::Blended => "blended",
        }
    }
}

/// The fluid relaxation time τ_r of `blended` by default. B is relaxed only where the fluid
/// is more than ε from the interface, so τ_r does not touch the solid; it only has to keep
/// the fluid's B bounded over the scene's shear (γ = 0.5 for 2 time units), and a τ_r of
/// the order of the shear time does so while CN stays well damped at Δt = 0.1 (kλ = 0.5).
pub const DEFAULT_RELAX_TIME: Option<f64> = Some(0.2);
