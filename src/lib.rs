//! # restube
//!
//! Wrinkling of residually stressed soft tubes (Ciarletta, Destrade, Gower, Taffetani, "Morphology
//! of residually-stressed tubular tissues"): the plane-strain initially-stressed neo-Hookean model
//! (`model`), the in-crate linear stability solvers (`stability`), the meshes and mixed finite
//! elements (`mesh`, `fem`), the description of one problem
//! (`scene`) and the formats results are written in (`output`).

pub mod mesh;
pub mod fem;
pub mod model;
pub mod stability;
pub mod scene;
pub mod output;
pub mod cli;
pub mod eigen;
pub mod petsc;
pub mod distributed;
