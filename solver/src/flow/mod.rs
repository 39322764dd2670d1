//! Incompressible (Navier–)Stokes flow (thesis §2.1, §2.5–2.8; SPEC §2).
//!
//! [`navier_stokes`] (the cell kernel with its analytic Jacobian), [`boundary`] (velocity
//! conditions per boundary part), [`steady`] (the steady problem), [`unsteady`] (the θ-scheme flow problem) and
//! [`forces`] (drag and lift by the volume formulation).

pub mod boundary;
pub mod forces;
pub mod navier_stokes;
pub mod steady;
pub mod unsteady;
