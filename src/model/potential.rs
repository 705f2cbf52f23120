//! Stress potentials f(R) (physics.md §2): tau_RR = f/R, tau_TT = f', with f(Ri) = f(Ro) = 0 so
//! that the faces are traction-free and Div tau = 0 holds identically.

use super::{ModelError, Tube, UserPotential};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// f, f' and f'' at one radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PotentialValues {
    pub f: f64,
    pub df: f64,
    pub ddf: f64,
}

/// The stress potential: one of the paper's three (eq. fconst, with the exponential corrected to be
/// traction-free) or a user-given expression.
#[derive(Debug, Clone)]
pub enum Potential {
    /// f = alpha mu R (R - Ri)(R - Ro) / Ri^2 (paper eq. fconst a).
    Parabolic,
    /// f = alpha mu R ln(R/Ri) ln(R/Ro) (paper eq. fconst b).
    Logarithmic,
    /// f = alpha mu R (e^{R/Ri - 1} - 1)(e^{R/Ro - 1} - 1) (eq. fconst c, corrected: physics.md §2).
    Exponential,
    /// A user expression in R, Ri, Ro, alpha, mu, differentiated exactly.
    User(UserPotential),
}

impl Potential {
    /// `parabolic`, `logarithmic`, `exponential` (or their first three letters), or an expression.
    pub fn parse(text: &str) -> Result<Self, ModelError> {
        let t = text.trim();
        match t.to_ascii_lowercase().as_str() {
            "parabolic" | "par" => Ok(Potential::Parabolic),
            "logarithmic" | "log" => Ok(Potential::Logarithmic),
            "exponential" | "exp" => Ok(Potential::Exponential),
            _ if looks_like_expression(t) => Ok(Potential::User(UserPotential::parse(t)?)),
            _ => Err(ModelError::UnknownPotential(t.to_string())),
        }
    }

    /// The name used in outputs: the built-in name, or the expression text.
    pub fn name(&self) -> String {
        match self {
            Potential::Parabolic => "parabolic".into(),
            Potential::Logarithmic => "logarithmic".into(),
            Potential::Exponential => "exponential".into(),
            Potential::User(u) => u.text().to_string(),
        }
    }

    /// The three built-in potentials, in the paper's order.
    pub fn builtins() -> [Potential; 3] {
        [
            Potential::Parabolic,
            Potential::Logarithmic,
            Potential::Exponential,
        ]
    }

    /// Checks that this potential can describe `tube`: a user expression must be finite in the wall
    /// and vanish on both faces (to rounding) at amplitude `alpha`.
    pub fn validate(&self, tube: &Tube, alpha: f64) -> Result<(), ModelError> {
        tube.validate()?;
        if !alpha.is_finite() {
            return Err(ModelError::Parameter {
                name: "alpha",
                value: alpha,
                extra: "",
            });
        }
        match self {
            Potential::User(u) => u.check_traction_free(tube, alpha),
            _ => Ok(()),
        }
    }

    /// f, f', f'' at radius `r` for amplitude `alpha`.
    #[inline]
    pub fn eval(&self, tube: &Tube, alpha: f64, r: f64) -> PotentialValues {
        let (ri, ro, mu) = (tube.r_inner, tube.r_outer, tube.mu);
        let s = alpha * mu;
        match self {
            Potential::Parabolic => {
                // g = R (R-Ri)(R-Ro)/Ri^2
                let (a, b) = (r - ri, r - ro);
                let k = 1.0 / (ri * ri);
                PotentialValues {
                    f: s * k * r * a * b,
                    df: s * k * (a * b + r * (a + b)),
                    ddf: s * k * (2.0 * (a + b) + 2.0 * r),
                }
            }
            Potential::Logarithmic => {
                // g = R L1 L2, L1 = ln(R/Ri), L2 = ln(R/Ro); ln_1p keeps L near the faces exact.
                let l1 = ((r - ri) / ri).ln_1p();
                let l2 = ((r - ro) / ro).ln_1p();
                PotentialValues {
                    f: s * r * l1 * l2,
                    df: s * (l1 * l2 + l1 + l2),
                    ddf: s * (l1 + l2 + 2.0) / r,
                }
            }
            Potential::Exponential => {
                // g = R E1 E2, E1 = e^{R/Ri-1} - 1, E2 = e^{R/Ro-1} - 1 (expm1: exact near the faces).
                // Two divisions, not six (this runs at every stage of every integration step).
                let (ki, ko) = (1.0 / ri, 1.0 / ro);
                let e1 = exp_minus_one((r - ri) * ki);
                let e2 = exp_minus_one((r - ro) * ko);
                let (d1, d2) = ((e1 + 1.0) * ki, (e2 + 1.0) * ko);
                let (dd1, dd2) = (d1 * ki, d2 * ko);
                PotentialValues {
                    f: s * r * e1 * e2,
                    df: s * (e1 * e2 + r * (d1 * e2 + e1 * d2)),
                    ddf: s
                        * (2.0 * (d1 * e2 + e1 * d2) + r * (dd1 * e2 + 2.0 * d1 * d2 + e1 * dd2)),
                }
            }
            Potential::User(u) => u.eval(tube, alpha, r),
        }
    }
}

/// e^x - 1 to within an ulp or two: `exp_m1` where it matters (|x| <= 1/2, where e^x - 1 would
/// cancel), the cheaper `exp` beyond (measured: `exp_m1` was 16 % of a thick-wall threshold
/// search's time).
#[inline]
fn exp_minus_one(x: f64) -> f64 {
    if x.abs() > 0.5 {
        x.exp() - 1.0
    } else {
        x.exp_m1()
    }
}

/// A string that is not a bare word is taken as an expression (so a misspelt name is reported as
/// an unknown potential rather than as an expression with an unknown variable).
fn looks_like_expression(t: &str) -> bool {
    t.chars().any(|c| !(c.is_ascii_alphabetic() || c == '_'))
}

impl fmt::Display for Potential {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

impl Serialize for Potential {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.name())
    }
}

impl<'de> Deserialize<'de> for Potential {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        Potential::parse(&s).map_err(serde::de::Error::custom)
    }
}

impl PartialEq for Potential {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}
