//! What suites and scenes both set up, so that neither depends on the other: the elastic
//! formulations by name, the cylinder-shear scene of the elastic suites, the meshes of the
//! unit square.

pub mod cylinder_shear;
pub mod formulation;
pub mod unit_square;
