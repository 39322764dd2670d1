//! Time discretisation (thesis §2.7–2.8; SPEC §2): [`scheme`] (one-step θ-schemes and the
//! Fractional-Step-θ scheme), [`stepper`] (the θ-stepper every time-dependent problem
//! shares) and [`step_control`] (the Newton-driven adaptive Δt, for any of them).

pub mod scheme;
pub mod step_control;
pub mod stepper;
