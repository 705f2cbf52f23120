//! [`Petsc`]: the initialised PETSc/SLEPc library, tied to the rsmpi [`mpi::environment::Universe`].
//!
//! Order (see `shared/docs/platform.md`): `mpi::initialize()`, then `SlepcInitialize` (which sees MPI
//! initialised and leaves it to rsmpi); on drop of the last handle, `SlepcFinalize`, then the
//! Universe (`MPI_Finalize`). Every PETSc object holds a handle, so it is destroyed before finalize.
use super::error::{check, record_error, Error, Result};
use super::ffi;
use mpi::collective::{CommunicatorCollectives, Root, SystemOperation};
use mpi::environment::Universe;
use mpi::raw::AsRaw;
use mpi::topology::{Communicator, SimpleCommunicator};
use std::ffi::{c_char, CString};
use std::rc::Rc;

/// Owns the library state: argv (PETSc keeps pointers into it) and the MPI Universe.
struct Session {
    _args: Vec<CString>,
    _argv: Vec<*mut c_char>,
    universe: Option<Universe>,
}

impl Drop for Session {
    fn drop(&mut self) {
        // SAFETY: every PETSc object holds a `Petsc` handle, so all are destroyed by now; the
        // handler pushed in `initialize` is popped (PETSc would report it as leaked).
        let code = unsafe {
            ffi::PetscPopErrorHandler();
            ffi::SlepcFinalize()
        };
        if let Err(e) = check(code) {
            eprintln!("restube: SlepcFinalize failed: {e}");
        }
        drop(self.universe.take()); // MPI_Finalize, after PETSc is done.
    }
}

/// A handle on initialised PETSc/SLEPc and the communicator objects are created on.
/// Cheap to clone; PETSc is finalised when the last handle (and so the last object) is dropped.
#[derive(Clone)]
pub struct Petsc {
    // Declared (so dropped) before `session`: a communicator from `on` is freed before MPI_Finalize.
    comm: Rc<SimpleCommunicator>,
    session: Rc<Session>,
}

/// The words after the first `--` of a command line: PETSc options such as
/// `-snes_monitor -ksp_view -log_view`, for [`Petsc::initialize`].
pub fn options_after_dashdash<I: IntoIterator<Item = String>>(args: I) -> Vec<String> {
    args.into_iter().skip_while(|a| a != "--").skip(1).collect()
}

impl Petsc {
    /// Initialises MPI (rsmpi) and then SLEPc/PETSc with `options` as the PETSc command line
    /// (e.g. `["-ksp_view", "-malloc_dump"]`). Objects are created on `MPI_COMM_WORLD`.
    /// Fails if MPI was already initialised in this process.
    pub fn initialize(options: &[String]) -> Result<Petsc> {
        let universe =
            mpi::initialize().ok_or_else(|| Error::Usage("MPI was already initialised".into()))?;
        Petsc::with_universe(universe, options)
    }

    /// Initialises SLEPc/PETSc on an rsmpi Universe the caller made; the Universe is kept and
    /// dropped (MPI_Finalize) after PETSc is finalised.
    pub fn with_universe(universe: Universe, options: &[String]) -> Result<Petsc> {
        let program = std::env::args().next().unwrap_or_else(|| "restube".into());
        let args = std::iter::once(program.as_str())
            .chain(options.iter().map(String::as_str))
            .map(|a| {
                CString::new(a).map_err(|_| Error::Usage(format!("option {a:?} contains NUL")))
            })
            .collect::<Result<Vec<_>>>()?;
        let mut argv: Vec<*mut c_char> = args.iter().map(|a| a.as_ptr() as *mut c_char).collect();
        argv.push(std::ptr::null_mut());
        let mut argc = args.len() as i32;
        let mut argv_ptr = argv.as_mut_ptr();
        // SAFETY: argc/argv describe `args`, kept alive in the Session until SlepcFinalize.
        check(unsafe {
            ffi::SlepcInitialize(&mut argc, &mut argv_ptr, std::ptr::null(), std::ptr::null())
        })?;
        // SAFETY: PETSc is initialised; the handler never panics and passes the code on.
        check(unsafe { ffi::PetscPushErrorHandler(Some(record_error), std::ptr::null_mut()) })?;
        let comm = universe.world();
        let session = Session {
            _args: args,
            _argv: argv,
            universe: Some(universe),
        };
        Ok(Petsc {
            comm: Rc::new(comm),
            session: Rc::new(session),
        })
    }

    /// [`Petsc::initialize`] with the PETSc options after `--` on this process's command line
    /// (`restube eigen ... -- -eps_view -log_view`).
    pub fn from_command_line() -> Result<Petsc> {
        Petsc::initialize(&options_after_dashdash(std::env::args()))
    }

    /// A handle that creates objects on `comm` (a sub-communicator from rsmpi) instead.
    pub fn on(&self, comm: SimpleCommunicator) -> Petsc {
        Petsc {
            comm: Rc::new(comm),
            session: self.session.clone(),
        }
    }

    /// The rsmpi communicator objects are created on: use it for restube's own MPI
    /// (gathers, reductions).
    pub fn comm(&self) -> &SimpleCommunicator {
        &self.comm
    }

    /// This process's rank in [`Petsc::comm`].
    pub fn rank(&self) -> i32 {
        self.comm.rank()
    }

    /// The number of ranks in [`Petsc::comm`].
    pub fn size(&self) -> i32 {
        self.comm.size()
    }

    /// The sum of `x` over all ranks (rsmpi `all_reduce_into`). Collective.
    pub fn sum(&self, x: f64) -> f64 {
        let mut total = 0.0;
        self.comm
            .all_reduce_into(&x, &mut total, SystemOperation::sum());
        total
    }

    /// The maximum of `x` over all ranks. Collective.
    pub fn max(&self, x: f64) -> f64 {
        let mut m = 0.0;
        self.comm
            .all_reduce_into(&x, &mut m, SystemOperation::max());
        m
    }

    /// Every rank's `values`, concatenated in rank order, on every rank (`all` true) or on rank 0
    /// only (empty elsewhere). Collective.
    pub fn gather(&self, values: &[f64], all: bool) -> Vec<f64> {
        use mpi::datatype::PartitionMut;
        let comm = &*self.comm;
        let n = values.len() as mpi::Count;
        let mut counts = vec![0 as mpi::Count; comm.size() as usize];
        comm.all_gather_into(&n, &mut counts[..]);
        let displs = offsets(&counts);
        let total = counts.iter().map(|&c| c as usize).sum();
        let root = comm.process_at_rank(0);
        if all || comm.rank() == 0 {
            let mut out = vec![0.0; total];
            let mut recv = PartitionMut::new(&mut out[..], &counts[..], &displs[..]);
            if all {
                comm.all_gather_varcount_into(values, &mut recv);
            } else {
                root.gather_varcount_into_root(values, &mut recv);
            }
            out
        } else {
            root.gather_varcount_into(values);
            Vec::new()
        }
    }

    /// Rank 0's `values` (`None` elsewhere) cut in rank order into pieces of each rank's `local`
    /// length: this rank's piece. The lengths must sum to `values.len()` (an error on every rank
    /// otherwise, nothing sent). The inverse of [`Petsc::gather`] to rank 0. Collective.
    pub fn scatter(
        &self,
        values: Option<&[f64]>,
        local: usize,
    ) -> std::result::Result<Vec<f64>, String> {
        use mpi::datatype::Partition;
        let comm = &*self.comm;
        let root = comm.process_at_rank(0);
        let counts: Vec<f64> = self.gather(&[local as f64], false);
        let total: usize = counts.iter().map(|&c| c as usize).sum();
        let fits = match (comm.rank(), values) {
            (0, Some(v)) if v.len() == total => Ok(()),
            (0, Some(v)) => Err(format!(
                "{} values for {total} entries on the ranks",
                v.len()
            )),
            (0, None) => Err("rank 0 has no values to scatter".into()),
            _ => Ok(()),
        };
        if let Some((_, why)) = self.agree(fits) {
            return Err(why);
        }
        let mut out = vec![0.0; local];
        if comm.rank() == 0 {
            let counts: Vec<mpi::Count> = counts.iter().map(|&c| c as mpi::Count).collect();
            let displs = offsets(&counts);
            let send = Partition::new(values.unwrap_or_default(), &counts[..], &displs[..]);
            root.scatter_varcount_into_root(&send, &mut out[..]);
        } else {
            root.scatter_varcount_into(&mut out[..]);
        }
        Ok(out)
    }

    /// Rank 0's `values` on every rank (the length too). Collective.
    pub fn broadcast(&self, values: &mut Vec<f64>) {
        let root = self.comm.process_at_rank(0);
        let mut len = values.len() as u64;
        root.broadcast_into(&mut len);
        values.resize(len as usize, 0.0);
        if len > 0 {
            root.broadcast_into(&mut values[..]);
        }
    }

    /// Rank 0's `text` on every rank. Collective.
    pub fn broadcast_text(&self, text: &mut String) {
        let root = self.comm.process_at_rank(0);
        let mut bytes = std::mem::take(text).into_bytes();
        let mut len = bytes.len() as u64;
        root.broadcast_into(&mut len);
        bytes.resize(len as usize, 0);
        if len > 0 {
            root.broadcast_into(&mut bytes[..]);
        }
        *text = String::from_utf8_lossy(&bytes).into_owned();
    }

    /// Agrees over the communicator whether any rank failed: `None` if none did, else the first
    /// failing rank and its message, the same on every rank. Collective.
    pub fn agree(&self, local: std::result::Result<(), String>) -> Option<(i32, String)> {
        let comm = &*self.comm;
        let mine = if local.is_err() {
            comm.rank()
        } else {
            comm.size()
        };
        let mut first = 0;
        comm.all_reduce_into(&mine, &mut first, SystemOperation::min());
        if first == comm.size() {
            return None;
        }
        let mut bytes = local.err().unwrap_or_default().into_bytes();
        let mut len = bytes.len() as u64;
        let root = comm.process_at_rank(first);
        root.broadcast_into(&mut len);
        bytes.resize(len as usize, 0);
        root.broadcast_into(&mut bytes[..]);
        Some((first, String::from_utf8_lossy(&bytes).into_owned()))
    }

    /// Ends a collective step in which some ranks may have kept an error (`pending`): `Ok` on
    /// every rank, or `Err` on every rank (the rank's own error, or where the first one was).
    pub(crate) fn agree_pending(&self, pending: Option<Error>) -> Result<()> {
        match self.agree(pending.as_ref().map_or(Ok(()), |e| Err(e.to_string()))) {
            None => Ok(()),
            Some((rank, message)) => {
                Err(pending.unwrap_or(Error::Usage(format!("rank {rank} failed: {message}"))))
            }
        }
    }

    /// This rank's share of `global` entries by PETSc's rule (`PetscSplitOwnership`): the first
    /// `global % size` ranks get one extra.
    pub fn split_ownership(&self, global: usize) -> usize {
        let (size, rank) = (self.size() as usize, self.rank() as usize);
        global / size + usize::from(rank < global % size)
    }

    /// Adds options to PETSc's database (`PetscOptionsInsertString`), e.g. `"-ksp_type cg"`.
    /// They apply to objects configured afterwards.
    pub fn insert_options(&self, options: &str) -> Result<()> {
        let c = CString::new(options).map_err(|_| Error::Usage("options contain NUL".into()))?;
        // SAFETY: PETSc is initialised; the string is copied by PETSc.
        check(unsafe { ffi::PetscOptionsInsertString(std::ptr::null_mut(), c.as_ptr()) })
    }

    /// Whether an option is set in PETSc's database (`PetscOptionsHasName`).
    pub fn has_option(&self, name: &str) -> Result<bool> {
        let c = CString::new(name).map_err(|_| Error::Usage("option contains NUL".into()))?;
        let mut set = ffi::PETSC_FALSE;
        // SAFETY: PETSc is initialised; `set` is a valid out-pointer.
        check(unsafe {
            ffi::PetscOptionsHasName(std::ptr::null_mut(), std::ptr::null(), c.as_ptr(), &mut set)
        })?;
        Ok(set == ffi::PETSC_TRUE)
    }

    /// An integer option of PETSc's database (`PetscOptionsGetInt`), None if not set. The query
    /// marks it used.
    pub fn option_int(&self, name: &str) -> Result<Option<i64>> {
        let c = CString::new(name).map_err(|_| Error::Usage("option contains NUL".into()))?;
        let (mut value, mut set): (ffi::PetscInt, _) = (0, ffi::PETSC_FALSE);
        // SAFETY: PETSc is initialised; `value` and `set` are valid out-pointers.
        check(unsafe {
            ffi::PetscOptionsGetInt(
                std::ptr::null_mut(),
                std::ptr::null(),
                c.as_ptr(),
                &mut value,
                &mut set,
            )
        })?;
        Ok((set == ffi::PETSC_TRUE).then_some(value as i64))
    }

    /// The names of every option in PETSc's database (`PetscOptionsGetAll`), each `-name`.
    pub fn option_names(&self) -> Result<Vec<String>> {
        let mut all: *mut c_char = std::ptr::null_mut();
        // SAFETY: PETSc is initialised; it allocates the string, freed below.
        check(unsafe { ffi::PetscOptionsGetAll(std::ptr::null_mut(), &mut all) })?;
        let text = super::error::c_text(all);
        // SAFETY: allocated by PetscMalloc inside PetscOptionsGetAll; PetscFree(all) is
        // PetscFreeA(1, line, function, file, &all).
        check(unsafe {
            ffi::PetscFreeA(
                1,
                line!() as i32,
                c"option_names".as_ptr(),
                c"src/petsc/context.rs".as_ptr(),
                (&mut all as *mut *mut c_char).cast::<std::ffi::c_void>(),
            )
        })?;
        Ok(text
            .split_whitespace()
            .filter(|w| {
                w.starts_with('-')
                    && w.len() > 1
                    && !w[1..].starts_with(|c: char| c.is_ascii_digit() || c == '.')
            })
            .map(str::to_string)
            .collect())
    }

    /// The options in PETSc's database that no object has queried so far (PETSc's
    /// `-options_left` logic, `PetscOptionsLeftGet`), as `-name` or `-name value`: called after
    /// the solvers are configured, these are typos or options of solvers that were never built.
    pub fn unused_options(&self) -> Result<Vec<String>> {
        let mut n: ffi::PetscInt = 0;
        let mut names: *mut *mut c_char = std::ptr::null_mut();
        let mut values: *mut *mut c_char = std::ptr::null_mut();
        // SAFETY: PETSc is initialised; it allocates the arrays, which are restored below.
        check(unsafe {
            ffi::PetscOptionsLeftGet(std::ptr::null_mut(), &mut n, &mut names, &mut values)
        })?;
        let mut out = Vec::with_capacity(n.max(0) as usize);
        for i in 0..n.max(0) as usize {
            // SAFETY: PETSc returned `n` entries in each array (a value may be null).
            let (name, value) = unsafe {
                (
                    super::error::c_text(*names.add(i)),
                    super::error::c_text(*values.add(i)),
                )
            };
            let name = format!("-{}", name.trim_start_matches('-'));
            out.push(if value.is_empty() {
                name
            } else {
                format!("{name} {value}")
            });
        }
        // SAFETY: the arrays PetscOptionsLeftGet allocated, handed back once.
        check(unsafe {
            ffi::PetscOptionsLeftRestore(std::ptr::null_mut(), &mut n, &mut names, &mut values)
        })?;
        Ok(out)
    }

    /// The communicator as PETSc's `MPI_Comm` (OpenMPI: the pointer inside rsmpi's newtype, retyped).
    pub(crate) fn raw_comm(&self) -> ffi::MPI_Comm {
        self.comm.as_raw().0 as ffi::MPI_Comm
    }
}

/// `PETSC_COMM_SELF`, a macro in C.
pub(crate) fn comm_self() -> ffi::MPI_Comm {
    // Only the address of OpenMPI's predefined communicator is taken (no unsafe needed).
    std::ptr::addr_of_mut!(ffi::ompi_mpi_comm_self) as ffi::MPI_Comm
}

/// The offsets of pieces of `counts` entries laid end to end (MPI's displacements).
fn offsets(counts: &[mpi::Count]) -> Vec<mpi::Count> {
    counts
        .iter()
        .scan(0, |s, &c| {
            let d = *s;
            *s += c;
            Some(d)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::options_after_dashdash;

    #[test]
    fn options_are_the_words_after_the_first_dashdash() {
        let args = [
            "restube",
            "eigen",
            "--ro",
            "2",
            "--",
            "-snes_monitor",
            "-ksp_view",
            "--",
            "x",
        ];
        let opts = options_after_dashdash(args.iter().map(|s| s.to_string()));
        assert_eq!(opts, ["-snes_monitor", "-ksp_view", "--", "x"]);
        assert!(options_after_dashdash(["restube".to_string()]).is_empty());
    }
}
