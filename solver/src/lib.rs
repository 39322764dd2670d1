//! # eulerfsi
//!
//! A finite-element solver for flows carrying elastic (neo-Hookean) particles, all described
//! on one fixed Eulerian mesh, after M. K. Mishra's master thesis (TU Dortmund, 2010); see
//! `shared/SPEC.md` for the model and the readings this code fixes.
//!
//! One module per idea: [`mesh`] (quadrilateral meshes and hierarchical refinement),
//! [`quadrature`] and [`element`] (reference elements Q2 and non-parametric P1disc),
//! [`dofmap`], [`assembly`], the physics terms, [`newton`], [`linsolve`] (sparse LU back
//! ends behind one trait).

pub mod linsolve;
pub mod sparse;
