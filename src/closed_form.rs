//! Closed-form capillary bridge models used by DEM codes (Willett, Rabinovich,
//! Lian/Willett rupture distances), as baselines against the exact engine.
//!
//! # Conventions (all models)
//! - `gap` s is the full surface-to-surface separation (s = |r1 - r2| - R1 - R2),
//!   `volume` V the liquid volume of the one bridge, theta0 in radians,
//!   gamma = 1, forces attractive positive.
//! - Unequal radii enter through the effective radius R = 2 R1 R2 / (R1 + R2)
//!   (Willett et al. 2000; it is R for equal spheres), V* = V / R^3.
//! - Willett's dimensionless separation is built on the half gap:
//!   S+ = (s/2) sqrt(R/V).
//!
//! # Models
//! - `willett` (simplified form, Willett et al., Langmuir 16, 9396 (2000)):
//!   F = 2 pi R gamma cos(theta0) / (1 + 2.1 S+ + 10.0 S+^2).
//! - `willett-full` (the same paper's fit, valid for theta0 < 50 deg, V* < 0.1):
//!   F = 2 pi R gamma exp(f1 - f2 exp(f3 ln S+ + f4 (ln S+)^2)), f1..f4 polynomials
//!   in theta0 (radians) and ln V*; at s = 0, F = 2 pi R gamma exp(f1).
//! - `rabinovich` (Rabinovich et al., Langmuir 21, 10992 (2005), the
//!   filling-angle term neglected, as DEM codes do):
//!   F = 2 pi R gamma cos(theta0) / (1 + s / (2 d)), with the immersion height
//!   d = (s/2) (-1 + sqrt(1 + 2 V / (pi R s^2))); at s = 0, F = 2 pi R gamma cos(theta0).
//! - Rupture distances: Lian et al. (1993) s_c = (1 + theta0/2) V*^(1/3) R;
//!   Willett et al. (2000) s_c = (1 + theta0/2) (V*^(1/3) + 0.1 V*^(2/3)) R.
//!   The force models above are the force below rupture; a DEM code sets F = 0
//!   beyond s_c.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::error::{Result, TrimerError};

/// A closed-form force model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Model {
    /// Willett et al. (2000), simplified form.
    Willett,
    /// Willett et al. (2000), full fit in theta0 and ln V*.
    WillettFull,
    /// Rabinovich et al. (2005), without the filling-angle term.
    Rabinovich,
}

impl Model {
    pub(crate) const ALL: [Model; 3] = [Model::Willett, Model::WillettFull, Model::Rabinovich];

    pub(crate) fn name(&self) -> &'static str {
        match self {
            Model::Willett => "willett",
            Model::WillettFull => "willett-full",
            Model::Rabinovich => "rabinovich",
        }
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A closed-form rupture-distance model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum RuptureModel {
    /// Lian et al. (1993): (1 + theta0/2) V*^(1/3).
    Lian,
    /// Willett et al. (2000): (1 + theta0/2) (V*^(1/3) + 0.1 V*^(2/3)).
    Willett,
}

/// Effective radius of two spheres, R = 2 R1 R2 / (R1 + R2).
pub fn effective_radius(r1: f64, r2: f64) -> f64 {
    2.0 * r1 * r2 / (r1 + r2)
}

fn check(gap: f64, volume: f64, theta0: f64, radius: f64) -> Result<()> {
    if !gap.is_finite() || gap < 0.0 {
        return Err(TrimerError::invalid("gap", gap, "must be a finite number >= 0"));
    }
    if !volume.is_finite() || volume <= 0.0 {
        return Err(TrimerError::invalid("volume", volume, "must be a finite number > 0"));
    }
    if !theta0.is_finite() || !(0.0..std::f64::consts::FRAC_PI_2).contains(&theta0) {
        return Err(TrimerError::invalid("theta", theta0.to_degrees(), "must be in [0, 90) degrees"));
    }
    if !radius.is_finite() || radius <= 0.0 {
        return Err(TrimerError::invalid("radius", radius, "must be a finite number > 0"));
    }
    Ok(())
}

/// Willett's dimensionless half separation S+ = (s/2) sqrt(R/V).
pub(crate) fn willett_separation(gap: f64, volume: f64, radius: f64) -> f64 {
    0.5 * gap * (radius / volume).sqrt()
}

fn willett_full_coefficients(theta: f64, ln_v: f64) -> [f64; 4] {
    let t = theta;
    let t2 = t * t;
    let l = ln_v;
    let f1 = (-0.44507 + 0.050832 * t - 1.1466 * t2)
        + (-0.1119 - 0.000411 * t - 0.1490 * t2) * l
        + (-0.012101 - 0.0036456 * t - 0.01255 * t2) * l * l
        + (-0.0005 - 0.0003505 * t - 0.00029076 * t2) * l * l * l;
    let f2 = (1.9222 - 0.57473 * t - 1.2918 * t2) + (-0.0668 - 0.1201 * t - 0.22574 * t2) * l + (-0.0013375 - 0.0068988 * t - 0.01137 * t2) * l * l;
    let f3 = (1.268 - 0.01396 * t - 0.23566 * t2)
        + (0.198 + 0.092 * t - 0.06418 * t2) * l
        + (0.02232 + 0.02238 * t - 0.009853 * t2) * l * l
        + (0.0008585 + 0.001318 * t - 0.00053 * t2) * l * l * l;
    let f4 = (-0.010703 + 0.073776 * t - 0.34742 * t2) + (0.03345 + 0.04543 * t - 0.09056 * t2) * l + (0.0018574 + 0.004456 * t - 0.006257 * t2) * l * l;
    [f1, f2, f3, f4]
}

/// The capillary force of `model` (gamma = 1) between spheres of effective
/// radius `radius` at full gap `gap`, bridge volume `volume`, contact angle
/// `theta0` (radians). Below rupture; see [`rupture_distance`].
pub fn force(model: Model, gap: f64, volume: f64, theta0: f64, radius: f64) -> Result<f64> {
    check(gap, volume, theta0, radius)?;
    let r = radius;
    Ok(match model {
        Model::Willett => {
            let sp = willett_separation(gap, volume, r);
            2.0 * PI * r * theta0.cos() / (1.0 + 2.1 * sp + 10.0 * sp * sp)
        }
        Model::WillettFull => {
            let [f1, f2, f3, f4] = willett_full_coefficients(theta0, (volume / r.powi(3)).ln());
            let sp = willett_separation(gap, volume, r);
            if sp == 0.0 {
                2.0 * PI * r * f1.exp()
            } else {
                let l = sp.ln();
                2.0 * PI * r * (f1 - f2 * (f3 * l + f4 * l * l).exp()).exp()
            }
        }
        Model::Rabinovich => {
            if gap == 0.0 {
                2.0 * PI * r * theta0.cos()
            } else {
                let d = 0.5 * gap * (-1.0 + (1.0 + 2.0 * volume / (PI * r * gap * gap)).sqrt());
                2.0 * PI * r * theta0.cos() / (1.0 + gap / (2.0 * d))
            }
        }
    })
}

/// The rupture distance (full gap) of `model` for bridge volume `volume`.
pub fn rupture_distance(model: RuptureModel, volume: f64, theta0: f64, radius: f64) -> Result<f64> {
    check(0.0, volume, theta0, radius)?;
    let v = volume / radius.powi(3);
    let base = match model {
        RuptureModel::Lian => v.cbrt(),
        RuptureModel::Willett => v.cbrt() + 0.1 * v.powf(2.0 / 3.0),
    };
    Ok((1.0 + 0.5 * theta0) * base * radius)
}

/// All closed-form numbers for one (s, V, theta0): a record for the CLI.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClosedForm {
    pub engine: &'static str,
    pub model: Model,
    pub gap: f64,
    pub volume: f64,
    pub theta0_deg: f64,
    pub radius: f64,
    #[serde(rename = "F12")]
    pub f12: f64,
    /// Willett's S+ = (s/2) sqrt(R/V).
    pub s_plus: f64,
    pub rupture_gap_lian: f64,
    pub rupture_gap_willett: f64,
    /// True when the gap exceeds the model's rupture distance (Willett's for the
    /// Willett models, Lian's for Rabinovich): a DEM code would use F = 0.
    pub beyond_rupture: bool,
}

/// Evaluates one model with both rupture distances.
pub fn evaluate(model: Model, gap: f64, volume: f64, theta0: f64, radius: f64) -> Result<ClosedForm> {
    let f = force(model, gap, volume, theta0, radius)?;
    let lian = rupture_distance(RuptureModel::Lian, volume, theta0, radius)?;
    let willett = rupture_distance(RuptureModel::Willett, volume, theta0, radius)?;
    let limit = match model {
        Model::Rabinovich => lian,
        _ => willett,
    };
    Ok(ClosedForm {
        engine: "closed-form",
        model,
        gap,
        volume,
        theta0_deg: theta0.to_degrees(),
        radius,
        f12: f,
        s_plus: willett_separation(gap, volume, radius),
        rupture_gap_lian: lian,
        rupture_gap_willett: willett,
        beyond_rupture: gap > limit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_limits() {
        let th: f64 = 0.2;
        for m in [Model::Willett, Model::Rabinovich] {
            let f = force(m, 0.0, 0.01, th, 1.0).unwrap();
            assert!((f - 2.0 * PI * th.cos()).abs() < 1e-14, "{m}");
        }
        // forces decrease with the gap
        for m in Model::ALL {
            let a = force(m, 0.01, 0.01, th, 1.0).unwrap();
            let b = force(m, 0.05, 0.01, th, 1.0).unwrap();
            assert!(b < a, "{m}");
        }
    }

    #[test]
    fn effective_radius_and_rupture() {
        assert_eq!(effective_radius(1.0, 1.0), 1.0);
        assert!((effective_radius(1.0, 3.0) - 1.5).abs() < 1e-15);
        let l = rupture_distance(RuptureModel::Lian, 0.008, 0.0, 1.0).unwrap();
        assert!((l - 0.2).abs() < 1e-14);
        let w = rupture_distance(RuptureModel::Willett, 0.008, 0.0, 1.0).unwrap();
        assert!((w - 0.204).abs() < 1e-14);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(force(Model::Willett, -1.0, 0.1, 0.1, 1.0).is_err());
        assert!(force(Model::Willett, 0.1, 0.0, 0.1, 1.0).is_err());
        assert!(force(Model::Willett, 0.1, 0.1, 2.0, 1.0).is_err());
    }
}
