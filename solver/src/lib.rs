//! # eulerfsi
//!
//! A finite-element solver for flows carrying elastic (neo-Hookean) particles, all described
//! on one fixed Eulerian mesh, after M. K. Mishra's master thesis (TU Dortmund, 2010); see
//! `shared/SPEC.md` for the model and the readings this code fixes.
//!
//! One module per idea: [`mesh`] (quadrilateral meshes and hierarchical refinement),
//! [`quadrature`], [`element`] (Q2 and non-parametric P1disc) and [`geometry`] (the cell
//! map), [`dofmap`] and [`assembly`], the physics terms ([`navier_stokes`]), [`newton`],
//! [`linsolve`] (sparse LU back ends behind one trait), [`flow`] (a steady flow problem),
//! [`unsteady`] with [`time_scheme`] and [`step_control`] (Newton-driven adaptive Δt),
//! [`forces`] (drag and lift), [`elastic`] (the B-tensor and neo-Hookean solid terms) with
//! [`fluid_solid`] (the coupled fluid–elastic time stepping), [`level_set`] (the level set
//! φ: transport, reinitialisation) and [`interface`] (its zero level: polylines, solid area,
//! shape measures)
//! and [`norms`] (error norms for verification); input and output: [`gmsh`] (quadrilateral
//! meshes from Gmsh `.msh` files) and [`vtk`] (`.vtu`/`.pvd` files for ParaView).

// Index loops mirror the indices of the formulas they implement (a, b over basis functions,
// i, j over components); iterator chains would hide that correspondence.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod dofmap;
pub mod elastic;
pub mod element;
pub mod flow;
pub mod fluid_solid;
pub mod forces;
pub mod geometries;
pub mod geometry;
pub mod gmsh;
pub mod interface;
pub mod level_set;
pub mod linsolve;
pub mod mesh;
pub mod navier_stokes;
pub mod newton;
pub mod norms;
pub mod probe;
pub mod quadrature;
pub mod sparse;
pub mod step_control;
pub mod time_scheme;
pub mod unsteady;
pub mod vtk;
