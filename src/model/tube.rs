use super::ModelError;
use serde::{Deserialize, Serialize};

/// The reference annulus `r_inner <= R <= r_outer` with shear modulus `mu`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tube {
    pub r_inner: f64,
    pub r_outer: f64,
    #[serde(default = "default_mu")]
    pub mu: f64,
}

fn default_mu() -> f64 {
    1.0
}

impl Tube {
    /// A validated tube: `0 < r_inner < r_outer < inf`, `mu > 0`.
    pub fn new(r_inner: f64, r_outer: f64, mu: f64) -> Result<Self, ModelError> {
        let t = Tube {
            r_inner,
            r_outer,
            mu,
        };
        t.validate()?;
        Ok(t)
    }

    /// The tube with `r_inner = 1` and `r_outer = ratio` (thresholds depend on Ro/Ri only).
    pub fn with_ratio(ratio: f64) -> Result<Self, ModelError> {
        Tube::new(1.0, ratio, 1.0)
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let (ri, ro) = (self.r_inner, self.r_outer);
        if !(ri.is_finite() && ro.is_finite() && ri > 0.0 && ro > ri) {
            return Err(ModelError::Radii { ri, ro });
        }
        // mu scales out of every threshold (alpha is in units of mu); beyond 1e+-100 its square
        // and the stresses' products overflow or underflow in double precision.
        if !(self.mu.is_finite() && (1e-100..=1e100).contains(&self.mu)) {
            return Err(ModelError::Parameter {
                name: "mu",
                value: self.mu,
                extra: " and between 1e-100 and 1e100; thresholds do not depend on mu (alpha is in units of mu), so mu = 1 loses nothing",
            });
        }
        Ok(())
    }

    /// Ro/Ri.
    pub fn ratio(&self) -> f64 {
        self.r_outer / self.r_inner
    }

    /// Wall thickness Ro - Ri.
    pub fn thickness(&self) -> f64 {
        self.r_outer - self.r_inner
    }
}
