//! A user-given stress potential: an expression in R, Ri, Ro, alpha, mu (parsed by `exmex`), with
//! f' and f'' from exmex's exact symbolic differentiation in R.

use super::{ModelError, PotentialValues, Tube};
use exmex::prelude::*;
use exmex::Differentiate;
use std::fmt;

/// The variable names a potential expression may use.
pub const VARIABLES: [&str; 5] = ["R", "Ri", "Ro", "alpha", "mu"];

#[derive(Clone)]
pub struct UserPotential {
    text: String,
    /// f, f', f'' as flat expressions.
    exprs: [FlatEx<f64>; 3],
    /// For each expression, the index into `VARIABLES` of each of its (sorted) variables.
    slots: [Vec<usize>; 3],
}

impl fmt::Debug for UserPotential {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "UserPotential({:?})", self.text)
    }
}

fn slots_of(expr: &FlatEx<f64>, text: &str) -> Result<Vec<usize>, ModelError> {
    expr.var_names()
        .iter()
        .map(|v| {
            VARIABLES.iter().position(|k| k == v).ok_or_else(|| ModelError::ExpressionVariable {
                expr: text.to_string(),
                var: v.clone(),
            })
        })
        .collect()
}

impl UserPotential {
    /// Parses `text`; errors name the problem (syntax, unknown variable).
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let syntax = |e: exmex::ExError| ModelError::ExpressionSyntax {
            expr: text.to_string(),
            reason: e.to_string(),
        };
        let f = exmex::parse::<f64>(text).map_err(syntax)?;
        let slots0 = slots_of(&f, text)?;
        let r_index = f.var_names().iter().position(|v| v == "R");
        let (df, ddf) = match r_index {
            Some(i) => {
                let df = f.clone().partial(i).map_err(syntax)?;
                let ddf = match df.var_names().iter().position(|v| v == "R") {
                    Some(j) => df.clone().partial(j).map_err(syntax)?,
                    None => exmex::parse::<f64>("0").map_err(syntax)?,
                };
                (df, ddf)
            }
            None => (exmex::parse::<f64>("0").map_err(syntax)?, exmex::parse::<f64>("0").map_err(syntax)?),
        };
        let slots = [slots0, slots_of(&df, text)?, slots_of(&ddf, text)?];
        Ok(UserPotential { text: text.to_string(), exprs: [f, df, ddf], slots })
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    fn eval_one(&self, k: usize, vals: &[f64; 5]) -> f64 {
        let mut buf = [0.0f64; 5];
        let slots = &self.slots[k];
        for (b, &s) in buf.iter_mut().zip(slots) {
            *b = vals[s];
        }
        // Evaluation of a parsed, variable-checked expression fails only on arity mismatches,
        // which `slots` rules out; NaN then marks the value as unusable.
        self.exprs[k].eval(&buf[..slots.len()]).unwrap_or(f64::NAN)
    }

    /// f, f', f'' at radius r.
    pub fn eval(&self, tube: &Tube, alpha: f64, r: f64) -> PotentialValues {
        let vals = [r, tube.r_inner, tube.r_outer, alpha, tube.mu];
        PotentialValues { f: self.eval_one(0, &vals), df: self.eval_one(1, &vals), ddf: self.eval_one(2, &vals) }
    }

    /// f(Ri) = f(Ro) = 0 to rounding, and f, f' finite through the wall.
    pub fn check_traction_free(&self, tube: &Tube, alpha: f64) -> Result<(), ModelError> {
        // Check at the requested amplitude and at alpha = 1, so that a potential that is not
        // traction-free is rejected even when asked about alpha = 0.
        for a in [alpha, 1.0] {
            let n = 64;
            let mut scale: f64 = 0.0;
            for i in 0..=n {
                let r = tube.r_inner + tube.thickness() * i as f64 / n as f64;
                let v = self.eval(tube, a, r);
                if !(v.f.is_finite() && v.df.is_finite() && v.ddf.is_finite()) {
                    return Err(ModelError::ExpressionNotFinite {
                        expr: self.text.clone(),
                        r,
                        what: format!("f = {}, f' = {}, f'' = {}", v.f, v.df, v.ddf),
                    });
                }
                scale = scale.max(v.f.abs()).max((v.df * tube.thickness()).abs());
            }
            let f_ri = self.eval(tube, a, tube.r_inner).f;
            let f_ro = self.eval(tube, a, tube.r_outer).f;
            let tol = 1e-10 * scale.max(f64::MIN_POSITIVE);
            if f_ri.abs() > tol || f_ro.abs() > tol {
                return Err(ModelError::NotTractionFree { expr: self.text.clone(), f_ri, f_ro });
            }
        }
        Ok(())
    }
}
