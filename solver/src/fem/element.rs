//! Reference elements (thesis §2.5, SPEC §2).
//!
//! * [`q2`]: the conforming biquadratic Lagrange element with 9 nodes on [−1, 1]²: the
//!   vertices, the edge midpoints and the centre. Velocity, B and φ live in Q2, and the cell
//!   map is the Q2 interpolant of the geometry (bilinear on straight cells, isoparametric
//!   where edge midpoints sit on a curved boundary).
//! * [`p1_disc`]: the discontinuous, *non-parametric* P1 pressure: basis 1, x − x_c, y − y_c
//!   in physical coordinates (FEATFLOW's choice; the mapped variant loses the optimal rate
//!   on non-affine cells, SPEC §2). [`PressureBasis`] selects it or, for that comparison
//!   only, the mapped one.

/// Local node order of Q2 on [−1, 1]²: vertices counter-clockwise from (−1, −1), then the
/// midpoints of the edges v0v1, v1v2, v2v3, v3v0, then the centre.
pub const Q2_NODES: [[f64; 2]; 9] = [
    [-1.0, -1.0],
    [1.0, -1.0],
    [1.0, 1.0],
    [-1.0, 1.0],
    [0.0, -1.0],
    [1.0, 0.0],
    [0.0, 1.0],
    [-1.0, 0.0],
    [0.0, 0.0],
];

/// For each local Q2 node, which 1D Lagrange polynomial (0: s = −1, 1: s = 0, 2: s = 1)
/// it uses in the s- and in the t-direction.
const Q2_TENSOR: [[usize; 2]; 9] = [
    [0, 0],
    [2, 0],
    [2, 2],
    [0, 2],
    [1, 0],
    [2, 1],
    [1, 2],
    [0, 1],
    [1, 1],
];

/// Index of the centre node: its basis function vanishes on the cell boundary, so it couples
/// only inside its own cell (the basis of static condensation).
pub const Q2_CENTRE: usize = 8;

/// The 1D quadratic Lagrange polynomials on the nodes −1, 0, 1, and their derivatives.
#[inline]
fn lagrange_1d(s: f64) -> ([f64; 3], [f64; 3]) {
    (
        [0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)],
        [s - 0.5, -2.0 * s, s + 0.5],
    )
}

pub mod q2 {
    use super::*;

    /// Values of the 9 Q2 basis functions at reference point (s, t).
    pub fn values(p: [f64; 2]) -> [f64; 9] {
        let (ls, _) = lagrange_1d(p[0]);
        let (lt, _) = lagrange_1d(p[1]);
        let mut v = [0.0; 9];
        for (k, [i, j]) in Q2_TENSOR.iter().enumerate() {
            v[k] = ls[*i] * lt[*j];
        }
        v
    }

    /// Reference gradients (∂/∂s, ∂/∂t) of the 9 Q2 basis functions.
    pub fn gradients(p: [f64; 2]) -> [[f64; 2]; 9] {
        let (ls, dls) = lagrange_1d(p[0]);
        let (lt, dlt) = lagrange_1d(p[1]);
        let mut g = [[0.0; 2]; 9];
        for (k, [i, j]) in Q2_TENSOR.iter().enumerate() {
            g[k] = [dls[*i] * lt[*j], ls[*i] * dlt[*j]];
        }
        g
    }
}

pub mod p1_disc {
    /// Values of the non-parametric P1 basis 1, x − x_c, y − y_c at physical point `x`,
    /// for a cell with centre `xc` (SPEC §2). The dofs are the value and the two first
    /// derivatives of the pressure at the centre.
    #[inline]
    pub fn values(x: [f64; 2], xc: [f64; 2]) -> [f64; 3] {
        [1.0, x[0] - xc[0], x[1] - xc[1]]
    }

    /// Values of the *mapped* P1 basis at the point with reference coordinates ξ, given
    /// `tangent_offset` = J(0) ξ (J(0) the Jacobian of the cell map at the reference
    /// centre): 1, (J(0) ξ)₁, (J(0) ξ)₂, i.e. 1, ŝ, t̂ composed with the inverse cell map
    /// and scaled by J(0). The span is that of 1, ŝ, t̂; the scaling makes the dofs mean
    /// the same as the non-parametric ones (value and gradient at the centre), and on a
    /// parallelogram, where F(ξ) = x_c + J(0) ξ, the two bases are identical.
    #[inline]
    pub fn mapped_values(tangent_offset: [f64; 2]) -> [f64; 3] {
        [1.0, tangent_offset[0], tangent_offset[1]]
    }
}

/// Which basis spans the discontinuous P1 pressure of a cell.
///
/// The two agree on parallelograms. On a general (non-affine) quadrilateral the mapped
/// space {1, ŝ, t̂} ∘ F⁻¹ contains the constants but not the linear functions of x, y, so
/// its L2 approximation order drops from h² to h (Arnold, Boffi & Falk 2002, Math. Comp.
/// 71: order r + 1 needs the reference space to contain Q_r; for Stokes with Q2/P1disc
/// see Arnold, Boffi, Falk & Gastaldi 2001, Commun. Numer. Meth. Engng 17). SPEC §2 uses
/// the non-parametric basis, as FEATFLOW does; the mapped one is kept to show that loss on
/// meshes that stay non-affine under refinement (`QuadMesh::trapezoidal_unit_square`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureBasis {
    /// 1, x − x_c, y − y_c in physical coordinates (SPEC §2).
    #[default]
    NonParametric,
    /// P1 on the reference square composed with the cell map ([`p1_disc::mapped_values`]).
    /// Evaluated by the flow kernel, the zero-mean shift and the error norms only; VTK
    /// output, probes and the DFG pressure evaluate the non-parametric basis.
    Mapped,
}

impl PressureBasis {
    pub const ALL: [PressureBasis; 2] = [PressureBasis::NonParametric, PressureBasis::Mapped];

    /// The name used on the command line and in result rows.
    pub fn name(self) -> &'static str {
        match self {
            PressureBasis::NonParametric => "non-parametric",
            PressureBasis::Mapped => "mapped",
        }
    }
}

impl std::fmt::Display for PressureBasis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for PressureBasis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|b| b.name() == s.trim())
            .ok_or_else(|| {
                format!("unknown pressure basis `{s}`; expected non-parametric or mapped")
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::quadrature::QuadratureRule;

    #[test]
    fn q2_is_nodal_and_a_partition_of_unity() {
        for (a, node) in Q2_NODES.iter().enumerate() {
            let v = q2::values(*node);
            for (b, vb) in v.iter().enumerate() {
                let expect = if a == b { 1.0 } else { 0.0 };
                assert!((vb - expect).abs() < 1e-15);
            }
        }
        for p in [[0.3, -0.7], [0.91, 0.12], [-0.5, 0.5]] {
            let s: f64 = q2::values(p).iter().sum();
            assert!((s - 1.0).abs() < 1e-14);
            let g = q2::gradients(p);
            let gs: f64 = g.iter().map(|g| g[0]).sum();
            let gt: f64 = g.iter().map(|g| g[1]).sum();
            assert!(gs.abs() < 1e-14 && gt.abs() < 1e-14);
        }
    }

    #[test]
    fn q2_gradients_match_finite_differences() {
        let p = [0.37, -0.21];
        let g = q2::gradients(p);
        let eps = 1e-6;
        for k in 0..9 {
            let ds = (q2::values([p[0] + eps, p[1]])[k] - q2::values([p[0] - eps, p[1]])[k])
                / (2.0 * eps);
            let dt = (q2::values([p[0], p[1] + eps])[k] - q2::values([p[0], p[1] - eps])[k])
                / (2.0 * eps);
            assert!((ds - g[k][0]).abs() < 1e-9 && (dt - g[k][1]).abs() < 1e-9);
        }
    }

    #[test]
    fn q2_interpolates_biquadratics_exactly() {
        let f = |p: [f64; 2]| {
            let (s, t) = (p[0], p[1]);
            1.0 - 2.0 * s + 0.5 * t + 3.0 * s * t - s * s + 0.7 * t * t + 1.1 * s * s * t
                - 0.4 * s * t * t
                + 0.9 * s * s * t * t
        };
        let nodal: Vec<f64> = Q2_NODES.iter().map(|n| f(*n)).collect();
        for p in [[0.3, -0.7], [0.91, 0.12], [-0.5, 0.5], [1.0, -0.25]] {
            let v = q2::values(p);
            let interp: f64 = v.iter().zip(&nodal).map(|(a, b)| a * b).sum();
            assert!((interp - f(p)).abs() < 1e-13);
        }
    }

    #[test]
    fn q2_mass_integrals_are_exact_with_3x3_gauss() {
        // ∫ φ_a φ_b over [−1,1]² is a product of 1D integrals of degree ≤ 4: exact with 3
        // Gauss points, and the total ∫ Σ φ_a = 4.
        let q = QuadratureRule::gauss_square(3);
        let q_fine = QuadratureRule::gauss_square(6);
        let mass = |q: &QuadratureRule| {
            let mut m = [[0.0; 9]; 9];
            for (p, w) in q.points.iter().zip(&q.weights) {
                let v = q2::values(*p);
                for a in 0..9 {
                    for b in 0..9 {
                        m[a][b] += w * v[a] * v[b];
                    }
                }
            }
            m
        };
        let (m3, m6) = (mass(&q), mass(&q_fine));
        let total: f64 = m3.iter().flatten().sum();
        assert!((total - 4.0).abs() < 1e-14);
        for a in 0..9 {
            for b in 0..9 {
                assert!((m3[a][b] - m6[a][b]).abs() < 1e-14);
            }
        }
        // centre-centre entry: (∫(1−s²)²)² = (16/15)²
        assert!((m3[8][8] - (16.0f64 / 15.0).powi(2)).abs() < 1e-14);
    }

    #[test]
    fn mapped_p1_equals_the_non_parametric_basis_on_parallelograms_only() {
        use crate::fem::cell_map::CellGeometry;
        use crate::fem::mesh::QuadMesh;
        let rule = QuadratureRule::gauss_square(3);
        // a sheared and stretched uniform mesh: parallelograms
        let mut par = QuadMesh::unit_square(2);
        for p in &mut par.vertices {
            *p = [1.5 * p[0] + 0.4 * p[1], 0.2 * p[0] + 0.8 * p[1]];
        }
        let trap = QuadMesh::trapezoidal_unit_square(2);
        for (mesh, affine) in [(par, true), (trap, false)] {
            let geo = CellGeometry::new(&mesh, rule.clone());
            let mut worst: f64 = 0.0;
            for c in 0..mesh.n_cells() {
                for pg in geo.cell(c) {
                    let np = pg.pressure_values(PressureBasis::NonParametric, geo.centres[c]);
                    let mp = pg.pressure_values(PressureBasis::Mapped, geo.centres[c]);
                    for k in 0..3 {
                        worst = worst.max((np[k] - mp[k]).abs());
                    }
                }
            }
            if affine {
                assert!(worst < 1e-15, "parallelograms: bases differ by {worst}");
            } else {
                // the bilinear term of the map: |x − x_c − J(0)ξ| = O(h) on a trapezoid
                assert!(worst > 1e-3, "trapezoids: bases differ by only {worst}");
            }
        }
        assert_eq!("mapped".parse::<PressureBasis>(), Ok(PressureBasis::Mapped));
        assert_eq!(
            "non-parametric".parse::<PressureBasis>(),
            Ok(PressureBasis::NonParametric)
        );
        assert!("affine".parse::<PressureBasis>().is_err());
    }

    #[test]
    fn p1_disc_reproduces_linear_functions() {
        let xc = [0.25, -1.5];
        let lin = |x: [f64; 2]| 2.0 + 3.0 * x[0] - 0.5 * x[1];
        // dofs: value and derivatives at the centre
        let dofs = [lin(xc), 3.0, -0.5];
        for x in [[0.1, 0.2], [1.0, -2.0]] {
            let v = p1_disc::values(x, xc);
            let ph: f64 = v.iter().zip(&dofs).map(|(a, b)| a * b).sum();
            assert!((ph - lin(x)).abs() < 1e-14);
        }
    }
}
