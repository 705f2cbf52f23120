//! Build script: generates the PETSc/SLEPc bindings with bindgen (Debian's `petsc-dev` and
//! `slepc-dev`, PETSc/SLEPc 3.18 on OpenMPI) into `$OUT_DIR/petsc_bindings.rs`, included by
//! `src/petsc/ffi.rs`. Include and link flags come from pkg-config (`SLEPc`, which pulls `PETSc`);
//! MPI include dirs from `mpicc --showme:incdirs` (PETSc.pc does not list them).
use std::{env, path::PathBuf, process::Command};

/// Stops the build with a message that names what to install.
fn fail(what: &str, packages: &str, detail: &str) -> ! {
    panic!(
        "\n\nrestube needs {what}, which was not found.\n\
         Install the Debian package(s): apt-get install {packages}   (or run scripts/setup)\n\
         Details: {detail}\n\n"
    );
}

/// Whether a libclang shared library is where bindgen (clang-sys) looks for it.
fn libclang_present() -> bool {
    if let Some(dir) = env::var_os("LIBCLANG_PATH").filter(|d| !d.is_empty()) {
        return PathBuf::from(dir).exists();
    }
    let dirs = [
        "/usr/lib/x86_64-linux-gnu",
        "/usr/lib/aarch64-linux-gnu",
        "/usr/lib64",
        "/usr/lib",
        "/usr/local/lib",
    ];
    let mut candidates: Vec<PathBuf> = dirs.iter().map(PathBuf::from).collect();
    if let Ok(entries) = std::fs::read_dir("/usr/lib") {
        candidates.extend(
            entries
                .flatten()
                .map(|e| e.path().join("lib"))
                .filter(|p| p.to_string_lossy().contains("llvm")),
        );
    }
    candidates.iter().any(|dir| {
        std::fs::read_dir(dir)
            .map(|es| {
                es.flatten()
                    .any(|e| e.file_name().to_string_lossy().starts_with("libclang"))
            })
            .unwrap_or(false)
    })
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/petsc/wrapper.h");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    println!("cargo:rerun-if-env-changed=LIBCLANG_PATH");

    let slepc = pkg_config::Config::new()
        .atleast_version("3.18")
        .probe("SLEPc")
        .unwrap_or_else(|e| {
            fail(
                "SLEPc and PETSc (pkg-config `SLEPc`)",
                "petsc-dev slepc-dev",
                &e.to_string(),
            )
        });
    let petsc = pkg_config::Config::new()
        .atleast_version("3.18")
        .probe("PETSc")
        .unwrap_or_else(|e| fail("PETSc (pkg-config `PETSc`)", "petsc-dev", &e.to_string()));

    let mpi_incdirs = Command::new("mpicc")
        .arg("--showme:incdirs")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| {
            String::from_utf8_lossy(&o.stdout)
                .split_whitespace()
                .map(String::from)
                .collect::<Vec<_>>()
        })
        .unwrap_or_else(|| {
            fail(
                "the OpenMPI compiler wrapper `mpicc`",
                "libopenmpi-dev openmpi-bin",
                "mpicc --showme:incdirs failed",
            )
        });

    if !libclang_present() {
        fail(
            "libclang (for bindgen)",
            "libclang-dev",
            "no libclang*.so in $LIBCLANG_PATH or the usual directories",
        );
    }

    let include_args = slepc
        .include_paths
        .iter()
        .chain(&petsc.include_paths)
        .map(|p| format!("-I{}", p.display()))
        .chain(mpi_incdirs.iter().map(|d| format!("-I{d}")));

    let bindings = bindgen::Builder::default()
        .header("src/petsc/wrapper.h")
        .clang_args(include_args)
        .allowlist_function("(Petsc|Vec|Mat|KSP|PC|SNES|EPS|ST|BV|Slepc|IS|DM)[A-Za-z0-9_]*")
        .allowlist_type("(Petsc|Vec|Mat|KSP|PC|SNES|EPS|ST|BV|IS|_p_|MPI_Comm|InsertMode|NormType)[A-Za-z0-9_]*")
        .allowlist_var("(PETSC|MAT|KSP|PC|SNES|EPS|ST|SLEPC|NORM|INSERT|ADD|SCATTER)[A-Za-z0-9_]*")
        .allowlist_var("ompi_mpi_comm_(world|self)")
        .prepend_enum_name(false)
        .layout_tests(false)
        .generate_comments(false)
        .generate()
        .unwrap_or_else(|e| {
            fail(
                "working PETSc/SLEPc headers and libclang",
                "petsc-dev slepc-dev libclang-dev",
                &e.to_string(),
            )
        });

    let out =
        PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("petsc_bindings.rs");
    bindings
        .write_to_file(&out)
        .unwrap_or_else(|e| panic!("writing {}: {e}", out.display()));
}
