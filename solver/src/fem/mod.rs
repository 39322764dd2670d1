//! The finite-element layer: geometry, elements, fields and assembly.
//!
//! [`mesh`] (quadrilateral meshes, hierarchical refinement, curved boundary parts),
//! [`coarse_meshes`] (the coarse meshes of the benchmarks), [`quadrature`], [`element`] (Q2
//! and the non-parametric P1disc), [`cell_map`] (the isoparametric map of a cell and its
//! derivatives at the quadrature points), [`dofmap`] (the fields of a model and which global
//! unknown each local basis function is), [`assembly`] (cell kernels, the sparsity pattern
//! and scatter table, residuals and Jacobians), [`norms`] (error norms for verification),
//! [`periodic`] (boundary parts identified by a translation) and [`probe`] (a field's value
//! at a point).

pub mod assembly;
pub mod cell_map;
pub mod coarse_meshes;
pub mod dofmap;
pub mod element;
pub mod mesh;
pub mod norms;
pub mod periodic;
pub mod probe;
pub mod quadrature;
