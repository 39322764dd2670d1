//! # eulerfsi
//!
//! A finite-element solver for flows carrying elastic (neo-Hookean) particles, all described
//! on one fixed Eulerian mesh, after M. K. Mishra's master thesis (TU Dortmund, 2010); see
//! `shared/SPEC.md` for the model and the readings this code fixes.
//!
//! The modules, by layer (each depends only on the ones above it):
//!
//! * [`threads`] — the number of threads of assembly and factorisation (one by default);
//! * [`sparse`] — the compressed-column matrix the assembly fills and the solvers factor;
//! * [`fem`] — meshes and their refinement, coarse meshes, quadrature, the Q2 and P1disc
//!   elements, the cell map, the fields of a model and their dof map, assembly, error norms,
//!   point evaluation;
//! * [`linsolve`] — sparse LU back ends behind one trait, fill-reducing orderings, static
//!   condensation;
//! * [`discretisation`] — one model's fields on a mesh with their constraints, set up in one
//!   place for every model, and the linear solver for them;
//! * [`newton`] — the damped Newton method with Jacobian reuse;
//! * [`time`] — θ-schemes, the θ-stepper every time-dependent problem shares, the
//!   Newton-driven step control;
//! * [`flow`] — incompressible (Navier–)Stokes: the cell kernel, boundary conditions, the
//!   steady and unsteady problems, forces;
//! * [`solid`] — the Eulerian elastic particle: the B-tensor and neo-Hookean terms, the level
//!   set (transport, reinitialisation), its zero level (area, shape), the coupled
//!   fluid–solid problem;
//! * [`io`] — Gmsh meshes in, VTK files for ParaView out.

// Index loops mirror the indices of the formulas they implement (a, b over basis functions,
// i, j over components); iterator chains would hide that correspondence.
#![allow(clippy::needless_range_loop)]

pub mod discretisation;
pub mod fem;
pub mod flow;
pub mod io;
pub mod linsolve;
pub mod newton;
pub mod solid;
pub mod sparse;
pub mod threads;
pub mod time;
