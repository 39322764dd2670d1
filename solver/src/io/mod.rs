//! Input and output: [`gmsh`] (quadrilateral meshes from Gmsh `.msh` files) and [`vtk`]
//! (`.vtu`/`.pvd` files for ParaView).

pub mod gmsh;
pub mod vtk;
