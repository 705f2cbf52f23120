//! Build script. The PETSc/SLEPc bindings (bindgen over Debian's petsc-dev/slepc-dev) are generated
//! here once the bridge lands; until then it only records rebuild triggers.
fn main() {
    println!("cargo:rerun-if-changed=build.rs");
}
