use thiserror::Error;

/// Shortest round-trip form of a number for messages and text output (`2`, `0.5`), in scientific
/// notation when very large or small (`1e300`, not a 301-digit integer; `1e-20`).
pub fn fmt_num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// Everything that can be wrong with a model description. Each message names the problem so the
/// CLI can print it as it is (exit code 2).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("invalid radii: need 0 < r_inner < r_outer, both finite (got r_inner = {}, r_outer = {})", fmt_num(*ri), fmt_num(*ro))]
    Radii { ri: f64, ro: f64 },
    #[error("invalid {name}: {} (must be finite{extra})", fmt_num(*value))]
    Parameter {
        name: &'static str,
        value: f64,
        extra: &'static str,
    },
    #[error("{0} = [] lists nothing to compute: give at least one (or leave the key out for the default)")]
    Empty(&'static str),
    #[error("unknown potential '{0}': use parabolic, logarithmic, exponential, or an expression in R, Ri, Ro, alpha, mu such as 'alpha*mu*R*(R-Ri)*(R-Ro)'")]
    UnknownPotential(String),
    #[error("potential expression '{expr}' does not parse: {reason}")]
    ExpressionSyntax { expr: String, reason: String },
    #[error("potential expression '{expr}' uses unknown variable '{var}' (allowed: R, Ri, Ro, alpha, mu)")]
    ExpressionVariable { expr: String, var: String },
    #[error("potential expression '{expr}' is not traction-free: f(Ri) = {f_ri:e}, f(Ro) = {f_ro:e} (both must vanish, tau_RR = f/R is the radial stress on the faces)")]
    NotTractionFree { expr: String, f_ri: f64, f_ro: f64 },
    #[error("potential expression '{expr}' is not finite at R = {r}: {what}")]
    ExpressionNotFinite { expr: String, r: f64, what: String },
}
