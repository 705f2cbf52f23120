//! # restube
//!
//! Wrinkling of residually stressed soft tubes (Ciarletta, Destrade, Gower, Taffetani, "Morphology
//! of residually-stressed tubular tissues"): the plane-strain initially-stressed neo-Hookean model
//! (`model`), the in-crate linear stability solvers (`stability`), the meshes and mixed finite
//! elements (`mesh`, `fem`), the description of one problem
//! (`scene`), the formats results are written in (`output`), and the drivers that compose them on
//! MPI ranks through PETSc/SLEPc: the eigenvalue threshold (`eigen`) and the post-buckling
//! continuation (`continuation`).

pub mod cli;
pub mod continuation;
pub mod distributed;
pub mod eigen;
pub mod error;
pub mod fem;
pub mod job;
pub mod linear;
pub mod mesh;
pub mod model;
pub mod output;
pub mod petsc;
pub mod plan;
pub mod scene;
pub mod stability;
