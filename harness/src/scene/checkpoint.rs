//! Checkpoints: the whole state of a time-dependent run (`NAME.checkpoint` in the output
//! folder), written at every output time and when the run stops (a failed step, a stop
//! signal, the end), and read by `[initial] type = "checkpoint"` to continue the run.
//!
//! A restarted run ends bit-identical to the run that was not stopped: the checkpoint holds
//! every unknown (and φ beside the Newton system for the `thesis` formulation), the time and
//! step count, what the θ-stepper carries into the next step (the state before the last
//! sub-step for the forces, the previous states for the extrapolated Newton start, the inflow
//! nodes of the solid models), the step size of the next step (the adaptive controller's
//! proposal, which is all the controller keeps), the next output time, the time series so
//! far, and the Jacobian whose factorisation Newton keeps for the next step (when
//! `jacobian-reuse` > 0; only in the checkpoint of the run's end, failure or stop signal:
//! at the output times its 30 to 75 values per unknown would dwarf the state). The
//! restarted run factors that same matrix before its first step, so Newton with a reused
//! Jacobian takes the same iterates; without it (a checkpoint of an output time, after a hard kill) the first
//! step's Newton starts with a fresh Jacobian and the run ends within Newton's tolerance of
//! the unbroken one (3e-11 relative in the test's channel), not bit-identical.
//!
//! Bit-identity also needs one linear solve at a time per process: METIS, which orders the
//! default LU, keeps its random generator in a process-wide static (GKlib's `random.c`), so
//! two orderings computed at once on two threads may differ.
//!
//! File format: the 20-byte magic `EULERFSI-CHECKPOINT\n`, the header's length (u64, little
//! endian), the header and the body, both CBOR (RFC 8949, through serde and `ciborium`). Why
//! CBOR and not JSON: it stores an f64 as its IEEE bits (exact by construction, NaN and ±inf
//! included, 9 bytes against ~22 for decimal text), and it is a standard that other tools
//! read (Python's `cbor2`). The header (format version, scene, model, level, mesh, field
//! names, unknowns) is read first, so a checkpoint of another scene is refused with a
//! one-line message before its body is decoded.

use std::io::Write;
use std::path::Path;

use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::linsolve::{LinearSolver, LinearSolverError, SolverTimings};
use eulerfsi::solid::fluid_solid::SavedFluidSolidState;
use eulerfsi::sparse::CscMatrix;
use eulerfsi::time::stepper::SavedTimeState;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The first bytes of every checkpoint file.
pub const MAGIC: &[u8; 20] = b"EULERFSI-CHECKPOINT\n";
/// The layout of header and body; a reader refuses any other.
pub const VERSION: u32 = 1;

/// What identifies the run a checkpoint belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub version: u32,
    /// The scene's name (for messages only: a checkpoint may start a scene of another name).
    pub scene: String,
    /// `navier-stokes`, `stokes`, `elastic (thesis)` …, `transport`.
    pub model: String,
    pub level: usize,
    pub mesh: MeshFingerprint,
    /// The fields of the unknowns in their order (`phi (passive)` last for φ beside the
    /// Newton system).
    pub fields: Vec<String>,
    /// Unknowns of the Newton system.
    pub n_dofs: usize,
    pub t: f64,
    pub steps: usize,
}

/// The refined mesh's sizes and a hash of its vertex coordinates (bits) and cells: two meshes
/// with the same fingerprint have the same unknowns at the same points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshFingerprint {
    pub vertices: usize,
    pub cells: usize,
    pub hash: u64,
}

impl MeshFingerprint {
    /// FNV-1a (64 bit) over the vertex bits and the cells' vertex indices. Hand-written
    /// (eight lines) because the hash must be the same in every build and Rust version,
    /// which `std`'s `DefaultHasher` does not promise.
    pub fn of(mesh: &QuadMesh) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |word: u64| {
            for b in word.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        for v in &mesh.vertices {
            eat(v[0].to_bits());
            eat(v[1].to_bits());
        }
        for c in &mesh.cells {
            for &i in c {
                eat(i as u64);
            }
        }
        Self {
            vertices: mesh.vertices.len(),
            cells: mesh.cells.len(),
            hash: h,
        }
    }
}

/// The state and what the time loop carries between steps.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Body<S> {
    /// The model's state as a retried step restores it.
    pub state: S,
    /// The size of the next step (with `[time.adaptive]` the controller's proposal).
    pub dt_next: f64,
    /// The next output time of `[output] dt` (a sum of the intervals, kept as it is so the
    /// restarted run writes at the same times).
    pub next_output: Option<f64>,
    /// The time series up to the checkpoint's step.
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
    /// The Jacobian of the factorisation Newton keeps for the next step.
    pub jacobian: Option<KeptJacobian>,
}

/// A Jacobian's values (the pattern is the mesh's) and the operator (kᵢ, θᵢ) of its sub-step.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct KeptJacobian {
    pub k: f64,
    pub theta: f64,
    pub values: Vec<f64>,
}

/// The size checks of a saved state against the state it is restored into.
pub trait SavedState: Serialize + DeserializeOwned {
    fn n_dofs(&self) -> usize;
    /// Values of φ beside the Newton system.
    fn n_passive(&self) -> Option<usize> {
        None
    }
}

impl SavedState for SavedTimeState {
    fn n_dofs(&self) -> usize {
        SavedTimeState::n_dofs(self)
    }
}

impl SavedState for SavedFluidSolidState {
    fn n_dofs(&self) -> usize {
        self.time_state().n_dofs()
    }
    fn n_passive(&self) -> Option<usize> {
        SavedFluidSolidState::n_passive(self)
    }
}

/// The transport model's saved state: the time state and the inflow nodes.
impl SavedState for (SavedTimeState, Vec<usize>) {
    fn n_dofs(&self) -> usize {
        self.0.n_dofs()
    }
}

/// Writes a checkpoint atomically (beside it, then renamed; a symlink at the temporary name
/// is removed, not written through).
pub fn write<S: Serialize>(path: &Path, header: &Header, body: &Body<S>) -> std::io::Result<()> {
    let mut head = Vec::new();
    ciborium::into_writer(header, &mut head).map_err(std::io::Error::other)?;
    let tmp = path.with_extension("checkpoint.tmp");
    if tmp.symlink_metadata().is_ok() {
        std::fs::remove_file(&tmp)?;
    }
    let mut f = std::io::BufWriter::new(
        std::fs::File::options()
            .write(true)
            .create_new(true)
            .open(&tmp)?,
    );
    f.write_all(MAGIC)?;
    f.write_all(&(head.len() as u64).to_le_bytes())?;
    f.write_all(&head)?;
    ciborium::into_writer(body, &mut f).map_err(std::io::Error::other)?;
    f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    std::fs::rename(&tmp, path)
}

/// A checkpoint file's header and the bytes of its body.
pub struct Loaded {
    pub header: Header,
    body: Vec<u8>,
}

/// Reads a checkpoint's header; the error is one line.
pub fn read(path: &Path) -> Result<Loaded, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let not_ours = || "not an eulerfsi checkpoint (no EULERFSI-CHECKPOINT header)".to_string();
    let rest = bytes.strip_prefix(MAGIC.as_slice()).ok_or_else(not_ours)?;
    if rest.len() < 8 {
        return Err(not_ours());
    }
    let (len, rest) = rest.split_at(8);
    let len = u64::from_le_bytes(len.try_into().expect("8 bytes")) as usize;
    if len > rest.len() {
        return Err("the file is truncated (header)".into());
    }
    let (head, body) = rest.split_at(len);
    #[derive(Deserialize)]
    struct Version {
        version: u32,
    }
    let v: Version = ciborium::from_reader(head).map_err(|e| format!("bad header: {e}"))?;
    if v.version != VERSION {
        return Err(format!(
            "a checkpoint of format version {}, this eulerfsi reads version {VERSION}",
            v.version
        ));
    }
    let header: Header = ciborium::from_reader(head).map_err(|e| format!("bad header: {e}"))?;
    Ok(Loaded {
        header,
        body: body.to_vec(),
    })
}

impl Loaded {
    /// The body, as the state type of the header's model.
    pub fn body<S: DeserializeOwned>(&self) -> Result<Body<S>, String> {
        ciborium::from_reader(self.body.as_slice())
            .map_err(|e| format!("the file is damaged or truncated: {e}"))
    }
}

/// What the scene expects of a checkpoint before anything is built: the model, the level and
/// the mesh. The message names what differs.
pub fn check_scene(
    h: &Header,
    model: &str,
    level: usize,
    mesh: &MeshFingerprint,
) -> Result<(), String> {
    if h.model != model {
        return Err(format!(
            "a checkpoint of model \"{}\", the scene's model is \"{model}\"",
            h.model
        ));
    }
    if h.level != level {
        return Err(format!(
            "a checkpoint of level {}, the scene's level is {level}",
            h.level
        ));
    }
    if h.mesh != *mesh {
        return Err(format!(
            "a checkpoint of another mesh ({} vertices, {} cells, fingerprint {:016x}; the scene's: {} vertices, {} cells, {:016x})",
            h.mesh.vertices, h.mesh.cells, h.mesh.hash, mesh.vertices, mesh.cells, mesh.hash
        ));
    }
    Ok(())
}

/// What the built state expects: the same fields and sizes.
pub fn check_state<S: SavedState>(
    h: &Header,
    body: &Body<S>,
    fields: &[String],
    n_dofs: usize,
    n_passive: Option<usize>,
) -> Result<(), String> {
    if h.fields != fields {
        return Err(format!(
            "a checkpoint of the fields [{}], the scene's are [{}]",
            h.fields.join(", "),
            fields.join(", ")
        ));
    }
    if h.n_dofs != n_dofs || body.state.n_dofs() != n_dofs || body.state.n_passive() != n_passive {
        return Err(format!(
            "a checkpoint of {} unknowns, the scene has {n_dofs}",
            body.state.n_dofs()
        ));
    }
    Ok(())
}

/// A linear solver that keeps a copy of the last matrix it factored: the Jacobian whose
/// factorisation Newton keeps, for the checkpoint. (A copy of the values, O(nnz), beside a
/// factorisation that costs far more.)
pub struct RecordingSolver<'s> {
    inner: &'s mut dyn LinearSolver,
    record: bool,
    pub last_factored: Option<Vec<f64>>,
}

impl<'s> RecordingSolver<'s> {
    /// `record`: whether to keep the copy (only Newton with Jacobian reuse keeps a
    /// factorisation across steps).
    pub fn new(inner: &'s mut dyn LinearSolver, record: bool) -> Self {
        Self {
            inner,
            record,
            last_factored: None,
        }
    }
}

impl LinearSolver for RecordingSolver<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        if self.record {
            match &mut self.last_factored {
                Some(v) => v.clone_from(&a.values),
                None => self.last_factored = Some(a.values.clone()),
            }
        }
        self.inner.factor(a)
    }
    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        self.inner.solve_in_place(rhs)
    }
    fn timings(&self) -> SolverTimings {
        self.inner.timings()
    }
    // the rest of the trait forwarded too: the defaults would make an iterative solver
    // (multigrid) look direct to Newton, which then neither passes it a forcing term nor
    // counts its iterations, and would replace its one-cycle preconditioner by whole solves
    fn iterations(&self) -> usize {
        self.inner.iterations()
    }
    fn set_target_residual(&mut self, target: Option<f64>) {
        self.inner.set_target_residual(target)
    }
    fn is_iterative(&self) -> bool {
        self.inner.is_iterative()
    }
    fn precondition(&mut self, v: &mut [f64]) -> Result<(), LinearSolverError> {
        self.inner.precondition(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An iterative solver that records what it was asked.
    #[derive(Default)]
    struct Iterative {
        target: Option<f64>,
        preconditioned: bool,
    }

    impl LinearSolver for Iterative {
        fn name(&self) -> &'static str {
            "iterative"
        }
        fn factor(&mut self, _a: &CscMatrix) -> Result<(), LinearSolverError> {
            Ok(())
        }
        fn solve_in_place(&mut self, _rhs: &mut [f64]) -> Result<(), LinearSolverError> {
            Ok(())
        }
        fn timings(&self) -> SolverTimings {
            SolverTimings::default()
        }
        fn iterations(&self) -> usize {
            7
        }
        fn set_target_residual(&mut self, target: Option<f64>) {
            self.target = target;
        }
        fn is_iterative(&self) -> bool {
            true
        }
        fn precondition(&mut self, _v: &mut [f64]) -> Result<(), LinearSolverError> {
            self.preconditioned = true;
            Ok(())
        }
    }

    /// The recording wrapper is the solver it wraps to Newton: an iterative one stays
    /// iterative, gets Newton's target residual, reports its iterations and preconditions
    /// by its own rule (a scene with the multigrid asked it for 1e-10 at every step).
    #[test]
    fn the_recording_solver_forwards_the_iterative_solvers_interface() {
        let mut inner = Iterative::default();
        {
            let mut rec = RecordingSolver::new(&mut inner, true);
            assert!(rec.is_iterative());
            assert_eq!(rec.iterations(), 7);
            rec.set_target_residual(Some(3e-9));
            rec.precondition(&mut [1.0]).unwrap();
        }
        assert_eq!(inner.target, Some(3e-9));
        assert!(inner.preconditioned);
    }

    #[test]
    fn f64_bits_survive_the_file() {
        // awkward values: signed zeros, subnormals, the extremes, values exact in f16/f32
        // (which CBOR may store shorter) and values that are not
        let mut values = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::MAX,
            f64::MIN,
            1.0,
            0.5,
            1.0 / 3.0,
            0.1,
            65504.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..1000 {
            // a xorshift sweep over bit patterns (finite ones)
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                values.push(v);
            }
        }
        let header = Header {
            version: VERSION,
            scene: "s".into(),
            model: "stokes".into(),
            level: 1,
            mesh: MeshFingerprint {
                vertices: 4,
                cells: 1,
                hash: 7,
            },
            fields: vec!["u1".into()],
            n_dofs: values.len(),
            t: 0.1,
            steps: 3,
        };
        let body = Body {
            state: values.clone(),
            dt_next: 0.1,
            next_output: None,
            columns: vec![],
            rows: vec![values.clone()],
            jacobian: None,
        };
        let dir = std::env::temp_dir().join(format!("eulerfsi-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.checkpoint");
        write(&path, &header, &body).unwrap();
        let loaded = read(&path).unwrap();
        assert_eq!(loaded.header, header);
        let back: Body<Vec<f64>> = loaded.body().unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.state), bits(&values));
        assert_eq!(bits(&back.rows[0]), bits(&values));
        // a truncated file is an error, not a panic
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
        let err = read(&path).unwrap().body::<Vec<f64>>().unwrap_err();
        assert!(err.contains("damaged or truncated"), "{err}");
        std::fs::write(&path, b"{\"t\": 1}").unwrap();
        assert!(read(&path)
            .err()
            .unwrap()
            .contains("not an eulerfsi checkpoint"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
