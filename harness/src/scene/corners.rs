//! Nodes shared by two boundary parts (the corners of a cavity, where an inflow meets a
//! wall) and the one rule for their Dirichlet value, which does not depend on the order of
//! the parts in the mesh:
//!
//! * a `no-slip` part at the node wins: the value is 0 (a wall at rest holds its corners,
//!   so a lid `u = ["1", "0"]` between no-slip sides is the symmetric cavity);
//! * otherwise the value is the mean of the Dirichlet parts' data at the node;
//! * a do-nothing part has no say (the node is a Dirichlet node of the other part).
//!
//! Where the parts' data disagree at the first time, the scene carries a warning naming
//! the parts, the node and the value used. The shared nodes of a refined mesh are vertices
//! of its coarse mesh (every boundary part is a union of coarse edges), so they are found
//! once, on the coarse mesh.

use eulerfsi::fem::mesh::QuadMesh;

use super::formula::VectorFormula;
use super::{BoundaryCondition, BoundaryTable, Scene};

/// A coarse vertex on the edges of two or more boundary parts.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedNode {
    pub point: [f64; 2],
    /// The parts (indices into the mesh's boundary parts), ascending.
    pub parts: Vec<usize>,
}

/// The coarse vertices shared by boundary parts.
pub fn shared_nodes(mesh: &QuadMesh) -> Vec<SharedNode> {
    let mut parts_of: Vec<Vec<usize>> = vec![Vec::new(); mesh.vertices.len()];
    for (e, &[a, b]) in mesh.edges.iter().enumerate() {
        if let Some(part) = mesh.edge_boundary[e] {
            for v in [a, b] {
                if !parts_of[v].contains(&part) {
                    parts_of[v].push(part);
                }
            }
        }
    }
    parts_of
        .into_iter()
        .enumerate()
        .filter(|(_, p)| p.len() >= 2)
        .map(|(v, mut parts)| {
            parts.sort_unstable();
            SharedNode {
                point: mesh.vertices[v],
                parts,
            }
        })
        .collect()
}

/// The value of a shared node by the rule of the module doc.
#[derive(Debug, Clone)]
pub enum CornerValue {
    /// A no-slip part holds the node at rest.
    Wall,
    /// The mean of these parts' data.
    Mean(Vec<VectorFormula>),
}

impl CornerValue {
    pub fn eval(&self, p: [f64; 2], t: f64) -> [f64; 2] {
        match self {
            Self::Wall => [0.0, 0.0],
            Self::Mean(data) => {
                let mut u = [0.0; 2];
                for g in data {
                    let v = g.eval(p, t);
                    u[0] += v[0];
                    u[1] += v[1];
                }
                let n = data.len() as f64;
                [u[0] / n, u[1] / n]
            }
        }
    }
}

/// The shared nodes with two or more Dirichlet parts and their value.
pub fn corner_values(scene: &Scene) -> Vec<([f64; 2], CornerValue)> {
    let mut out = Vec::new();
    for node in shared_nodes(&scene.coarse_mesh) {
        let dirichlet: Vec<(usize, &VectorFormula)> = node
            .parts
            .iter()
            .filter_map(|&i| match &scene.boundary.get(i)?.1 {
                BoundaryCondition::Dirichlet(g) => Some((i, g)),
                BoundaryCondition::DoNothing => None,
            })
            .collect();
        if dirichlet.len() < 2 {
            continue;
        }
        let wall = dirichlet.iter().any(|(i, _)| {
            matches!(
                scene.file.boundary.get(&scene.boundary[*i].0),
                Some(BoundaryTable::NoSlip {})
            )
        });
        let value = if wall {
            CornerValue::Wall
        } else {
            CornerValue::Mean(dirichlet.iter().map(|(_, g)| (*g).clone()).collect())
        };
        out.push((node.point, value));
    }
    out
}

/// Whether a node at `p` is the shared node at `q` (the refined meshes keep the coarse
/// vertices; the tolerance absorbs the round-off of mapped nodes).
pub fn same_point(p: [f64; 2], q: [f64; 2]) -> bool {
    let scale = 1.0 + q[0].abs().max(q[1].abs());
    (p[0] - q[0]).abs() <= 1e-12 * scale && (p[1] - q[1]).abs() <= 1e-12 * scale
}

/// The warnings of the shared nodes where the Dirichlet data of the parts disagree at `t`.
pub fn disagreements(scene: &Scene, t: f64) -> Vec<String> {
    let fmt = |v: [f64; 2]| format!("({}, {})", v[0], v[1]);
    let mut out = Vec::new();
    for node in shared_nodes(&scene.coarse_mesh) {
        let values: Vec<(&str, [f64; 2])> = node
            .parts
            .iter()
            .filter_map(|&i| match &scene.boundary.get(i)?.1 {
                BoundaryCondition::Dirichlet(g) => {
                    Some((scene.boundary[i].0.as_str(), g.eval(node.point, t)))
                }
                BoundaryCondition::DoNothing => None,
            })
            .collect();
        let Some(&(_, first)) = values.first() else {
            continue;
        };
        let tol = 1e-12 * (1.0 + first[0].abs().max(first[1].abs()));
        let differ = values
            .iter()
            .any(|(_, v)| (v[0] - first[0]).abs() > tol || (v[1] - first[1]).abs() > tol);
        if !differ {
            continue;
        }
        let used = corner_values(scene)
            .into_iter()
            .find(|(q, _)| same_point(node.point, *q))
            .map(|(_, c)| {
                let kind = match c {
                    CornerValue::Wall => "the no-slip wall's",
                    CornerValue::Mean(_) => "the mean",
                };
                format!("{kind} {} is used", fmt(c.eval(node.point, t)))
            })
            .unwrap_or_default();
        let listed: Vec<String> = values
            .iter()
            .map(|(name, v)| format!("{name} {}", fmt(*v)))
            .collect();
        out.push(format!(
            "{}: boundary parts disagree at the shared node {} at t = {t}: {}; {used}",
            scene.source,
            fmt(node.point),
            listed.join(", ")
        ));
    }
    out
}
