//! The job a whole scene describes (`restube run`, [`run`]): the linear-stability results
//! ([`crate::linear`]), and with a `[buckle]` table the post-buckling runs and the paper's figures
//! from them.

mod run;

pub use run::run;
