//! The meshes of the unit square the MMS suites and the command line name: uniform,
//! smoothly distorted, trapezoidal.

use eulerfsi::fem::mesh::QuadMesh;

/// The meshes of the unit square the suites run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshKind {
    /// 2^L × 2^L squares.
    Uniform,
    /// A smooth map of the uniform grid (`QuadMesh::distorted_unit_square`): non-affine
    /// cells that become parallelograms under refinement.
    Distorted,
    /// Trapezoids of one fixed shape at every level (`QuadMesh::trapezoidal_unit_square`,
    /// after Arnold, Boffi & Falk 2002): non-affine at every level.
    Trapezoid,
}

impl MeshKind {
    pub const ALL: [MeshKind; 3] = [MeshKind::Uniform, MeshKind::Distorted, MeshKind::Trapezoid];

    pub fn name(self) -> &'static str {
        match self {
            MeshKind::Uniform => "uniform",
            MeshKind::Distorted => "distorted",
            MeshKind::Trapezoid => "trapezoid",
        }
    }
    pub fn mesh(self, level: usize) -> QuadMesh {
        match self {
            MeshKind::Uniform => QuadMesh::unit_square(level),
            MeshKind::Distorted => QuadMesh::distorted_unit_square(level),
            MeshKind::Trapezoid => QuadMesh::trapezoidal_unit_square(level),
        }
    }
}

impl std::str::FromStr for MeshKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == s.trim())
            .ok_or_else(|| format!("unknown mesh `{s}`; expected uniform, distorted or trapezoid"))
    }
}
