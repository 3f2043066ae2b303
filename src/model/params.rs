//! Dimensionless groups of the model (docs/model.md M2-M5; paper eq. 20) and
//! their validation, plus the conversion from a physical pipe (paper eq. 20, 35, 36).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A parameter or input outside the range the model accepts.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// The value is NaN or infinite.
    #[error("{name} = {} is not a finite number", Num(*value))]
    NotFinite { name: &'static str, value: f64 },
    /// The value is finite but outside its allowed range.
    #[error("{name} = {} is outside its allowed range {range}", Num(*value))]
    OutOfRange { name: &'static str, value: f64, range: &'static str },
}

/// A number for a message: as `Display` prints it, except that magnitudes from 1e15 on and
/// below 1e-5 are printed in exponent form (`1e300`, not a 301-digit integer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-5..1e15).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Check that `value` is finite and lies in `[lo, hi]`.
pub fn check_range(name: &'static str, value: f64, lo: f64, hi: f64, range: &'static str) -> Result<(), ParamError> {
    if !value.is_finite() {
        return Err(ParamError::NotFinite { name, value });
    }
    if value < lo || value > hi {
        return Err(ParamError::OutOfRange { name, value, range });
    }
    Ok(())
}

/// The structural groups: mass ratio `beta = M/(m+M)`, gravity `gamma = (m+M) L^3 g / EI`,
/// Kelvin-Voigt damping `mu` and the number `S` of alternately magnetised segments (eq. 11, 20).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub beta: f64,
    pub gamma: f64,
    pub mu: f64,
    pub segments: u32,
}

/// Largest number of alternately magnetised segments accepted (bounds the quadrature size).
pub const MAX_SEGMENTS: u32 = 64;

impl Params {
    /// The paper's defaults: beta = 0.142, gamma = 18.9, mu = 5e-3, S = 1 (Sect. 3).
    pub const PAPER: Params = Params { beta: 0.142, gamma: 18.9, mu: 5e-3, segments: 1 };

    /// Validate every group; the error names the bad value and its allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("beta", self.beta, 0.0, 1.0, "[0, 1]")?;
        check_range("gamma", self.gamma, -1e4, 1e4, "[-1e4, 1e4]")?;
        check_range("mu", self.mu, 0.0, 10.0, "[0, 10]")?;
        if self.segments == 0 || self.segments > MAX_SEGMENTS {
            return Err(ParamError::OutOfRange { name: "S", value: self.segments as f64, range: "[1, 64]" });
        }
        Ok(())
    }

    /// Magnetisation sign `chi(xi) = (-1)^(r-1)` on `[(r-1)/S, r/S)` (paper eq. 11).
    pub fn chi(&self, xi: f64) -> f64 {
        let r = ((xi * self.segments as f64).floor() as i64).clamp(0, self.segments as i64 - 1);
        if r % 2 == 0 {
            1.0
        } else {
            -1.0
        }
    }
}

impl Default for Params {
    fn default() -> Self {
        Params::PAPER
    }
}

/// The time-varying loads: flow velocity `v`, magnetic load `P` and field angle `alpha`
/// (docs/model.md M6, M14), with their rates d/dtau for ramps inside a step (M27): `v_rate`
/// enters the force (the flow acceleration); `p_rate` and `alpha_rate` only move P and alpha
/// (the magnetic load has no time derivative in the equations).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Loads {
    pub v: f64,
    pub v_rate: f64,
    pub p: f64,
    pub alpha: f64,
    /// dP/dtau.
    pub p_rate: f64,
    /// dalpha/dtau.
    pub alpha_rate: f64,
}

impl Loads {
    /// Steady loads (all rates zero).
    pub fn steady(v: f64, p: f64, alpha: f64) -> Loads {
        Loads { v, p, alpha, ..Loads::default() }
    }

    /// The same loads held steady (all rates zero).
    pub fn held(&self) -> Loads {
        Loads::steady(self.v, self.p, self.alpha)
    }

    /// Whether any of the loads ramps (a rate is nonzero).
    pub fn ramps(&self) -> bool {
        self.v_rate != 0.0 || self.p_rate != 0.0 || self.alpha_rate != 0.0
    }

    /// The loads `dt` later along their ramps (the rates unchanged).
    pub fn after(&self, dt: f64) -> Loads {
        let mut l = *self;
        if l.v_rate != 0.0 {
            l.v += l.v_rate * dt;
        }
        if l.p_rate != 0.0 {
            l.p += l.p_rate * dt;
        }
        if l.alpha_rate != 0.0 {
            l.alpha += l.alpha_rate * dt;
        }
        l
    }

    /// Validate the loads: finite, |v| <= 100, |dv/dtau| <= 1e6, |P| <= 1e4, |alpha| <= 1e3,
    /// |dP/dtau| <= 1e6, |dalpha/dtau| <= 1e6.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("v", self.v, -100.0, 100.0, "[-100, 100]")?;
        check_range("dv/dtau", self.v_rate, -1e6, 1e6, "[-1e6, 1e6]")?;
        check_range("P", self.p, -1e4, 1e4, "[-1e4, 1e4]")?;
        check_range("alpha", self.alpha, -1e3, 1e3, "[-1e3, 1e3]")?;
        check_range("dP/dtau", self.p_rate, -1e6, 1e6, "[-1e6, 1e6]")?;
        check_range("dalpha/dtau", self.alpha_rate, -1e6, 1e6, "[-1e6, 1e6]")?;
        Ok(())
    }
}

/// Vacuum permeability mu_0 in H/m.
pub const MU_0: f64 = 1.256_637_062_12e-6;

/// A physical HMS pipe conveying fluid, SI units, from which the groups follow (eq. 20, 35, 36).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicalPipe {
    /// Length L (m).
    pub length: f64,
    /// Inner diameter (m).
    pub inner_diameter: f64,
    /// Outer diameter (m).
    pub outer_diameter: f64,
    /// Young's modulus E0 of the pure rubber matrix (Pa).
    pub e0: f64,
    /// Volume fraction psi of the hard-magnetic particles.
    pub particle_fraction: f64,
    /// Density of the rubber matrix rho_m (kg/m^3).
    pub rho_matrix: f64,
    /// Density of the particles rho_p (kg/m^3).
    pub rho_particles: f64,
    /// Density of the conveyed fluid (kg/m^3).
    pub rho_fluid: f64,
    /// Residual magnetic flux density B^r (T).
    pub residual_flux: f64,
    /// Kelvin-Voigt coefficient a (s).
    pub kelvin_voigt: f64,
    /// Gravitational acceleration g (m/s^2).
    pub g: f64,
}

/// What follows from a [`PhysicalPipe`]: the groups and the scales that turn them into SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivedScales {
    pub beta: f64,
    pub gamma: f64,
    pub mu: f64,
    /// Time scale `T0 = L^2 sqrt((m+M)/EI)`, so `t = T0 tau` (s).
    pub t0: f64,
    /// Magnetic load per tesla of applied field, `P / B^a = A L^2 B^r / (EI mu_0)` (1/T).
    pub p_per_tesla: f64,
    /// Flow speed per unit of v, `U / v = 1 / (L sqrt(M/EI))` (m/s).
    pub u_per_v: f64,
    /// Bending stiffness EI (N m^2).
    pub bending_stiffness: f64,
    /// Mass per length of pipe plus fluid, m + M (kg/m).
    pub mass_per_length: f64,
}

impl PhysicalPipe {
    /// An elastomer HMS pipe carrying water, sized to the paper's groups (beta = 0.142,
    /// gamma = 18.9 to 3 digits): L = 0.47 m, diameters 6.3/15.7 mm, 2 % NdFeB particles
    /// (7500 kg/m^3) in a 1030 kg/m^3 silicone matrix with E0 = 3.868 MPa, B^r = 0.1 T.
    /// It gives T0 = 0.9516 s and P/B^a = 241.3 per tesla (docs/fmu.md).
    pub const ELASTOMER_WATER: PhysicalPipe = PhysicalPipe {
        length: 0.47,
        inner_diameter: 6.3e-3,
        outer_diameter: 15.7e-3,
        e0: 3.868e6,
        particle_fraction: 0.02,
        rho_matrix: 1030.26,
        rho_particles: 7500.0,
        rho_fluid: 1000.0,
        residual_flux: 0.1,
        kelvin_voigt: 4.758e-3,
        g: 9.81,
    };

    /// Young's modulus of the filled rubber, `E = E0 exp(2.5 psi / (1 - 1.35 psi))` (eq. 35).
    pub fn young_modulus(&self) -> f64 {
        let psi = self.particle_fraction;
        self.e0 * (2.5 * psi / (1.0 - 1.35 * psi)).exp()
    }

    /// Density of the filled rubber, `rho = (1 - psi) rho_m + psi rho_p` (eq. 36).
    pub fn density(&self) -> f64 {
        let psi = self.particle_fraction;
        (1.0 - psi) * self.rho_matrix + psi * self.rho_particles
    }

    /// The dimensionless groups and scales (eq. 20), after checking every property.
    pub fn derive(&self) -> Result<DerivedScales, ParamError> {
        check_range("length", self.length, 1e-6, 1e4, "[1e-6, 1e4] m")?;
        check_range("outer_diameter", self.outer_diameter, 1e-9, 1e3, "(0, 1e3] m")?;
        check_range("inner_diameter", self.inner_diameter, 0.0, self.outer_diameter * (1.0 - 1e-9), "[0, outer_diameter)")?;
        check_range("e0", self.e0, 1.0, 1e13, "[1, 1e13] Pa")?;
        check_range("particle_fraction", self.particle_fraction, 0.0, 0.7, "[0, 0.7]")?;
        check_range("rho_matrix", self.rho_matrix, 0.0, 1e5, "[0, 1e5] kg/m^3")?;
        check_range("rho_particles", self.rho_particles, 0.0, 1e5, "[0, 1e5] kg/m^3")?;
        check_range("rho_fluid", self.rho_fluid, 0.0, 1e5, "[0, 1e5] kg/m^3")?;
        check_range("residual_flux", self.residual_flux, -10.0, 10.0, "[-10, 10] T")?;
        check_range("kelvin_voigt", self.kelvin_voigt, 0.0, 1e3, "[0, 1e3] s")?;
        check_range("g", self.g, -1e3, 1e3, "[-1e3, 1e3] m/s^2")?;
        let (di, d_o, l) = (self.inner_diameter, self.outer_diameter, self.length);
        let pi = std::f64::consts::PI;
        let area = pi / 4.0 * (d_o * d_o - di * di);
        let inertia = pi / 64.0 * (d_o.powi(4) - di.powi(4));
        let ei = self.young_modulus() * inertia;
        let m_pipe = self.density() * area;
        let m_fluid = self.rho_fluid * pi / 4.0 * di * di;
        let total = m_pipe + m_fluid;
        if total <= 0.0 {
            return Err(ParamError::OutOfRange { name: "mass per length", value: total, range: "(0, inf)" });
        }
        let t0 = l * l * (total / ei).sqrt();
        Ok(DerivedScales {
            beta: m_fluid / total,
            gamma: total * l.powi(3) * self.g / ei,
            mu: self.kelvin_voigt / t0,
            t0,
            p_per_tesla: area * l * l * self.residual_flux / (ei * MU_0),
            u_per_v: if m_fluid > 0.0 { 1.0 / (l * (m_fluid / ei).sqrt()) } else { f64::INFINITY },
            bending_stiffness: ei,
            mass_per_length: total,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_defaults_validate() {
        Params::PAPER.validate().unwrap();
    }

    #[test]
    fn bad_values_are_named() {
        let p = Params { beta: f64::NAN, ..Params::PAPER };
        assert!(matches!(p.validate(), Err(ParamError::NotFinite { name: "beta", .. })));
        let p = Params { segments: 0, ..Params::PAPER };
        let e = p.validate().unwrap_err();
        assert!(e.to_string().contains("S = 0"), "{e}");
        let l = Loads { v: 1e9, ..Default::default() };
        assert!(matches!(l.validate(), Err(ParamError::OutOfRange { name: "v", .. })));
        assert_eq!(
            Loads { v: 1e300, ..Default::default() }.validate().unwrap_err().to_string(),
            "v = 1e300 is outside its allowed range [-100, 100]"
        );
    }

    #[test]
    fn numbers_in_messages_stay_short() {
        let shown: Vec<String> =
            [1e300, -2.5e15, 1e-300, 3e-6, 0.0, -1.5, 123456.75, 1e-5, f64::NAN, f64::INFINITY].map(|x| Num(x).to_string()).into();
        assert_eq!(shown, ["1e300", "-2.5e15", "1e-300", "3e-6", "0", "-1.5", "123456.75", "0.00001", "NaN", "inf"]);
    }

    #[test]
    fn chi_alternates() {
        let p = Params { segments: 3, ..Params::PAPER };
        assert_eq!(p.chi(0.1), 1.0);
        assert_eq!(p.chi(0.5), -1.0);
        assert_eq!(p.chi(0.9), 1.0);
        assert_eq!(p.chi(1.0), 1.0);
    }

    /// The example elastomer pipe: T0 = sqrt(gamma L / g) ~ 0.95 s, P per tesla ~ 235 (issue 3).
    #[test]
    fn elastomer_water_scales() {
        let d = PhysicalPipe::ELASTOMER_WATER.derive().unwrap();
        // T0 = L^2 sqrt((m+M)/EI) and gamma = (m+M) L^3 g / EI imply T0 = sqrt(gamma L / g).
        let t0_closed = (d.gamma * 0.47 / 9.81).sqrt();
        assert!((d.t0 - t0_closed).abs() < 1e-12);
        assert!((d.t0 - 0.95).abs() < 0.02, "T0 = {}", d.t0);
        // P/Ba = A L^2 B^r / (EI mu_0), with A, I of the annulus and EI = (m+M) L^3 g / gamma.
        assert!((d.p_per_tesla - 241.35).abs() < 0.1, "P/Ba = {}", d.p_per_tesla);
        assert!((d.beta - 0.142).abs() < 5e-4, "beta = {}", d.beta);
        assert!((d.gamma - 18.9).abs() < 0.01, "gamma = {}", d.gamma);
        assert!((d.mu - 5e-3).abs() < 2e-4, "mu = {}", d.mu);
    }
}
