//! What a problem will cost before anything is built: its unknowns from the coarse mesh
//! and the refinement level, the memory of its direct solve from that, against the memory
//! of this machine. A run that cannot fit is refused with a one-line message naming the
//! key and the largest level that fits, instead of aborting after allocating (or being
//! killed by the kernel).

/// The unknowns per Q2 node and per cell of a model: the flow models carry u₁, u₂ at the
/// Q2 nodes and the three P1disc pressure coefficients per cell (SPEC §2); the elastic
/// model adds B₁₁, B₁₂, B₂₂ and φ at the nodes (SPEC §1); the transport model is φ alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fields {
    pub per_node: f64,
    pub per_cell: f64,
}

pub const FLOW: Fields = Fields {
    per_node: 2.0,
    per_cell: 3.0,
};
pub const ELASTIC: Fields = Fields {
    per_node: 6.0,
    per_cell: 3.0,
};
pub const TRANSPORT: Fields = Fields {
    per_node: 1.0,
    per_cell: 0.0,
};

/// The unknowns of `fields` on a coarse mesh of `coarse_cells` cells refined `level` times
/// (each refinement splits a cell into four). A conforming quad mesh of C cells and E_b
/// boundary edges has V + E + C = 4C + E_b + 1 − (holes) Q2 nodes (Euler's formula with
/// 4C = 2E − E_b); 4C is used, a slight underestimate, so that nothing that fits is
/// refused. In f64: 4^L overflows no integer here.
pub fn unknowns(coarse_cells: f64, level: usize, fields: Fields) -> f64 {
    let cells = coarse_cells * 4f64.powi(level.min(10_000) as i32);
    fields.per_node * 4.0 * cells + fields.per_cell * cells
}

/// Peak memory of a steady Newton solve with n unknowns (assembly, the Jacobian, its
/// sparse LU with the METIS ordering, the vectors), fitted to the maximum resident size
/// measured on this machine (`/usr/bin/time -f %M eulerfsi run channel --level L`, faer+sc):
/// 45,698 unknowns 0.42 GB, 181,506 1.98 GB, 723,458 9.5 GB, i.e. 9.3, 11.2 and 13.4 kB per
/// unknown, growing by about 1.04 kB per doubling of n as a nested-dissection fill does
/// (n log n in 2D).
pub fn solve_bytes(n: f64) -> f64 {
    let per_unknown = (1040.0 * n.max(1.0).log2() - 6800.0).max(2000.0);
    n * per_unknown
}

/// The memory of this machine in bytes (`MemTotal` of /proc/meminfo), None where it cannot
/// be read (then nothing is refused).
pub fn machine_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

fn gigabytes(b: f64) -> String {
    if b < 1e12 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.1e} GB", b / 1e9)
    }
}

/// Refuses a problem of `coarse_cells` cells at `level` that would need more memory than
/// the machine has; the message says how many unknowns, how much memory, and the largest
/// level that fits (or that the coarse mesh alone is too large).
pub fn check_level(coarse_cells: f64, level: usize, fields: Fields) -> Result<(), String> {
    let Some(available) = machine_bytes() else {
        return Ok(());
    };
    check_level_against(coarse_cells, level, fields, available)
}

/// [`check_level`] against a given memory size.
pub fn check_level_against(
    coarse_cells: f64,
    level: usize,
    fields: Fields,
    available: f64,
) -> Result<(), String> {
    let n = unknowns(coarse_cells, level, fields);
    let need = solve_bytes(n);
    if need.is_finite() && need <= available {
        return Ok(());
    }
    let fits = (0..=level.min(64))
        .rev()
        .find(|&l| solve_bytes(unknowns(coarse_cells, l, fields)) <= available);
    let hint = match fits {
        Some(l) => format!("at most level {l} on this mesh"),
        None => format!(
            "the coarse mesh of {coarse_cells:.3e} cells alone does not fit; use fewer cells"
        ),
    };
    Err(format!(
        "level {level} of {coarse_cells} coarse cells gives {n:.3e} unknowns, about {} for \
         the solve, beyond this machine's {} ({hint})",
        gigabytes(need),
        gigabytes(available)
    ))
}

/// The cells of the DFG channel's coarse mesh with these parameters, counted without
/// building it (the count of `DfgChannelMesh::build`: a grid of columns and rows with the
/// box around the cylinder cut out, plus the O-grid layers), saturating at 1e12 cells so
/// that `max-dx = 1e-9` is answered at once.
pub fn dfg_coarse_cells(m: &eulerfsi::fem::coarse_meshes::DfgChannelMesh) -> f64 {
    let n = m.per_side.max(1) as f64;
    let a = 0.1;
    let x_box_end = 0.3;
    let mut dx = 2.0 * a / n;
    let mut x = x_box_end;
    let mut downstream = 0.0;
    // as in `build`: the columns grow by `growth` up to `max-dx`; past the growth phase
    // the rest is counted at once
    while x < 2.2 - 1e-9 {
        if dx >= m.max_dx || m.growth <= 1.0 {
            downstream += ((2.2 - 1e-9 - x) / dx.min(m.max_dx)).ceil();
            break;
        }
        x += dx;
        downstream += 1.0;
        dx = (dx * m.growth).min(m.max_dx);
        if downstream > 1e12 {
            break;
        }
    }
    let nx = m.left_cols.max(1) as f64 + n + 1.0 + downstream;
    let ny = m.wall_rows[0].max(1) as f64 + n + m.wall_rows[1].max(1) as f64 + 1.0;
    ((nx - 1.0) * (ny - 1.0) - n * n + 4.0 * n * m.layers.max(1) as f64).min(1e12)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unknowns_are_those_of_the_meshes_slightly_under() {
        // unit square, level 3: 17² Q2 nodes, 64 cells: 2·289 + 3·64 = 770
        let n = unknowns(1.0, 3, FLOW);
        assert!(n <= 770.0 && n > 0.9 * 770.0, "{n}");
        let real = eulerfsi::fem::coarse_meshes::DfgChannelMesh::default()
            .build()
            .unwrap()
            .n_cells();
        assert_eq!(
            dfg_coarse_cells(&Default::default()),
            real as f64,
            "the count of DfgChannelMesh::build"
        );
        let other = eulerfsi::fem::coarse_meshes::DfgChannelMesh {
            per_side: 8,
            layers: 3,
            max_dx: 0.1,
            growth: 1.1,
            ..Default::default()
        };
        assert_eq!(
            dfg_coarse_cells(&other),
            other.build().unwrap().n_cells() as f64
        );
    }

    #[test]
    fn a_level_beyond_the_memory_is_refused_with_the_level_that_fits() {
        let gb24 = 24.0 * 1024f64.powi(3);
        // the unit square at level 8 (723k unknowns, 9.5 GB measured) fits, level 9 does not
        assert!(check_level_against(1.0, 8, FLOW, gb24).is_ok());
        let e = check_level_against(1.0, 9, FLOW, gb24).unwrap_err();
        assert!(e.contains("at most level 8"), "{e}");
        let e = check_level_against(1e10, 1, FLOW, gb24).unwrap_err();
        assert!(
            e.contains("coarse mesh") && e.contains("does not fit"),
            "{e}"
        );
        let e = check_level_against(1.0, 1_000_000, FLOW, gb24).unwrap_err();
        assert!(e.contains("at most level 8"), "{e}");
    }
}
