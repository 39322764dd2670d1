//! Error norms of discrete fields against exact functions, with a quadrature finer than the
//! assembly's so that the quadrature error stays below the discretisation error.

use crate::fem::cell_map::CellGeometry;
use crate::fem::dofmap::{DofMap, FieldKind};
use crate::fem::element::PressureBasis;

/// An exact scalar field with its gradient.
pub struct ExactScalar<'a> {
    pub value: &'a (dyn Fn([f64; 2]) -> f64 + Sync),
    pub gradient: Option<&'a (dyn Fn([f64; 2]) -> [f64; 2] + Sync)>,
}

/// ‖e‖_L2 and |e|_H1 of one field (H1 is 0 for P1disc / when no gradient is given).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FieldError {
    pub l2: f64,
    pub h1_semi: f64,
}

/// Error of field `name` of `x` against `exact`, with geometry `geo` (built with a fine rule
/// on the same mesh).
pub fn field_error(
    dofs: &DofMap,
    geo: &CellGeometry,
    x: &[f64],
    name: &str,
    exact: &ExactScalar,
) -> FieldError {
    field_error_in(dofs, geo, x, name, exact, PressureBasis::NonParametric)
}

/// [`field_error`] with a P1disc field evaluated in the basis `basis`.
pub fn field_error_in(
    dofs: &DofMap,
    geo: &CellGeometry,
    x: &[f64],
    name: &str,
    exact: &ExactScalar,
    basis: PressureBasis,
) -> FieldError {
    let field = dofs.field(name).expect("field exists");
    let (mut l2, mut h1) = (0.0, 0.0);
    for c in 0..dofs.n_cells {
        let points = geo.cell(c);
        match field.kind {
            FieldKind::Q2 => {
                let nodes = dofs.cell_q2_nodes[c];
                for (q, pg) in points.iter().enumerate() {
                    let phi = &geo.tables.values[q];
                    let (mut v, mut g) = (0.0, [0.0; 2]);
                    for a in 0..9 {
                        let xa = x[field.offset + nodes[a]];
                        v += xa * phi[a];
                        g[0] += xa * pg.grad[a][0];
                        g[1] += xa * pg.grad[a][1];
                    }
                    l2 += pg.jxw * ((exact.value)(pg.x) - v).powi(2);
                    if let Some(grad) = exact.gradient {
                        let ge = grad(pg.x);
                        h1 += pg.jxw * ((ge[0] - g[0]).powi(2) + (ge[1] - g[1]).powi(2));
                    }
                }
            }
            FieldKind::P1Disc => {
                let centre = geo.centres[c];
                for pg in points {
                    let psi = pg.pressure_values(basis, centre);
                    let v: f64 = (0..3).map(|k| psi[k] * x[field.offset + 3 * c + k]).sum();
                    l2 += pg.jxw * ((exact.value)(pg.x) - v).powi(2);
                }
            }
        }
    }
    FieldError {
        l2: l2.sqrt(),
        h1_semi: h1.sqrt(),
    }
}
