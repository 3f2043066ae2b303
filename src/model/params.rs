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
    /// A segment of a magnetisation [`Pattern`] that is not acceptable: `segment` counts from 1
    /// along the pipe, `what` is its `end`, `strength` or `angle`, `why` says what is required.
    #[error("magnetisation segment {segment}: {what} = {} {why}", Num(*value))]
    Segment { segment: usize, what: &'static str, value: f64, why: String },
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
/// Kelvin-Voigt damping `mu`, the number `S` of alternately magnetised segments (eq. 11, 20)
/// and the magnetisation: the paper's S alternating segments or any piecewise-constant
/// [`Pattern`] (docs/model.md M3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    pub beta: f64,
    pub gamma: f64,
    pub mu: f64,
    /// S of [`Magnetisation::Alternating`] (ignored by a [`Magnetisation::Pattern`]).
    pub segments: u32,
    pub magnetisation: Magnetisation,
}

/// Largest number of alternately magnetised segments accepted (bounds the quadrature size).
pub const MAX_SEGMENTS: u32 = 64;

/// Largest number of segments of a magnetisation [`Pattern`] (the FMU's 16 parameter slots).
pub const MAX_PATTERN_SEGMENTS: usize = 16;

/// Largest |m_r| of a segment's strength, relative to the remanence B^r that P is built from
/// (M3): an order of magnitude either way of the reference material; the scale belongs in P.
pub const MAX_STRENGTH: f64 = 10.0;

/// Largest |phi_r| of a segment's direction in rad (the range of the field angle alpha).
pub const MAX_DIRECTION: f64 = 1e3;

/// Shortest segment of a [`Pattern`], as a fraction of L (shorter ones carry no torque worth
/// resolving and would only add quadrature panels).
pub const MIN_SEGMENT_LENGTH: f64 = 1e-6;

/// How the pipe is magnetised (docs/model.md M3). A `Pattern` is some 400 bytes, inline so
/// that `Params` stays `Copy`; it is copied when a model is built, not per evaluation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Magnetisation {
    /// The paper's `S = Params::segments` equal segments magnetised along the tangent with
    /// alternating sign, `chi = (-1)^(r-1)` on `[(r-1)/S, r/S)` (eq. 11).
    #[default]
    Alternating,
    /// Any piecewise-constant magnetisation of up to 16 segments.
    Pattern(Pattern),
}

/// One segment of a piecewise-constant magnetisation (M3): from the previous segment's end
/// (0 for the first) to `end`, of signed strength `m_r` at the angle `phi_r` from the tangent.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Segment {
    /// End xi_r of the segment, a fraction of L; the last one is 1.
    pub end: f64,
    /// Signed strength m_r relative to the remanence B^r of P (M2); 0 = unmagnetised.
    pub strength: f64,
    /// Direction phi_r of the magnetisation from the pipe's tangent, rad, counted as theta.
    pub angle: f64,
}

impl Segment {
    /// A segment ending at `end` with strength `strength` along the tangent (phi_r = 0).
    pub const fn tangential(end: f64, strength: f64) -> Segment {
        Segment { end, strength, angle: 0.0 }
    }

    /// `(chi_t, chi_n) = (m_r cos phi_r, m_r sin phi_r)`, the tangential and normal components
    /// of the magnetisation (M3); exactly `(m_r, 0)` along the tangent.
    pub fn components(&self) -> (f64, f64) {
        if self.angle == 0.0 {
            return (self.strength, 0.0);
        }
        let (s, c) = self.angle.sin_cos();
        (self.strength * c, self.strength * s)
    }
}

/// A piecewise-constant magnetisation of 1 to [`MAX_PATTERN_SEGMENTS`] segments in order along
/// the pipe, with increasing ends, the last at 1 (M3). Fixed capacity, so that [`Params`] stays
/// `Copy`; the slots past the count are zero, so `==` compares patterns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pattern {
    count: u8,
    slots: [Segment; MAX_PATTERN_SEGMENTS],
}

impl Pattern {
    /// The pattern of `segments`, validated ([`Pattern::validate`]).
    pub fn new(segments: &[Segment]) -> Result<Pattern, ParamError> {
        if segments.is_empty() || segments.len() > MAX_PATTERN_SEGMENTS {
            return Err(ParamError::OutOfRange { name: "magnetisation segments", value: segments.len() as f64, range: "[1, 16]" });
        }
        let mut slots = [Segment::default(); MAX_PATTERN_SEGMENTS];
        slots[..segments.len()].copy_from_slice(segments);
        let p = Pattern { count: segments.len() as u8, slots };
        p.validate()?;
        Ok(p)
    }

    /// The paper's S alternating segments (M3 with S <= 16) as a pattern: ends r/S, strengths
    /// +1, -1, +1, ..., along the tangent.
    pub fn alternating(s: usize) -> Result<Pattern, ParamError> {
        let segments: Vec<Segment> =
            (1..=s).map(|r| Segment::tangential(r as f64 / s as f64, if r % 2 == 1 { 1.0 } else { -1.0 })).collect();
        Pattern::new(&segments)
    }

    /// The segments in order along the pipe.
    pub fn segments(&self) -> &[Segment] {
        &self.slots[..(self.count as usize).min(MAX_PATTERN_SEGMENTS)]
    }

    /// Check the pattern: 1 to 16 segments; ends finite, each at least [`MIN_SEGMENT_LENGTH`]
    /// past the previous one (0 before the first), the last exactly 1; strengths finite with
    /// `|m_r| <= MAX_STRENGTH`; angles finite with `|phi_r| <= MAX_DIRECTION`. The error names
    /// the segment (from 1) and the value.
    pub fn validate(&self) -> Result<(), ParamError> {
        let count = self.count as usize;
        if count == 0 || count > MAX_PATTERN_SEGMENTS {
            return Err(ParamError::OutOfRange { name: "magnetisation segments", value: count as f64, range: "[1, 16]" });
        }
        let mut previous = 0.0;
        for (r, seg) in self.segments().iter().enumerate() {
            let bad = |what: &'static str, value: f64, why: String| ParamError::Segment { segment: r + 1, what, value, why };
            for (what, value, bound) in
                [("end", seg.end, 1.0), ("strength", seg.strength, MAX_STRENGTH), ("angle", seg.angle, MAX_DIRECTION)]
            {
                if !value.is_finite() {
                    return Err(bad(what, value, "is not a finite number".into()));
                }
                if what != "end" && value.abs() > bound {
                    let unit = if what == "angle" { " rad" } else { " (relative to the remanence B^r; the scale belongs in P)" };
                    return Err(bad(what, value, format!("is outside [-{0}, {0}]{unit}", Num(bound))));
                }
            }
            if seg.end > 1.0 {
                return Err(bad("end", seg.end, "is past the free end: the ends must be in (0, 1]".into()));
            }
            if seg.end <= previous {
                return Err(bad("end", seg.end, format!("must be above the previous end {}: the ends must increase", Num(previous))));
            }
            if seg.end - previous < MIN_SEGMENT_LENGTH {
                return Err(bad(
                    "end",
                    seg.end,
                    format!("is less than {} past the previous end {}: too short a segment", Num(MIN_SEGMENT_LENGTH), Num(previous)),
                ));
            }
            if r + 1 == count && seg.end != 1.0 {
                return Err(bad("end", seg.end, "must be 1: the last segment ends at the free end".into()));
            }
            previous = seg.end;
        }
        Ok(())
    }
}

impl Params {
    /// The paper's defaults: beta = 0.142, gamma = 18.9, mu = 5e-3, S = 1 (Sect. 3).
    pub const PAPER: Params = Params { beta: 0.142, gamma: 18.9, mu: 5e-3, segments: 1, magnetisation: Magnetisation::Alternating };

    /// Validate every group; the error names the bad value and its allowed range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("beta", self.beta, 0.0, 1.0, "[0, 1]")?;
        check_range("gamma", self.gamma, -1e4, 1e4, "[-1e4, 1e4]")?;
        check_range("mu", self.mu, 0.0, 10.0, "[0, 10]")?;
        match &self.magnetisation {
            Magnetisation::Alternating if self.segments == 0 || self.segments > MAX_SEGMENTS => {
                Err(ParamError::OutOfRange { name: "S", value: self.segments as f64, range: "[1, 64]" })
            }
            Magnetisation::Alternating => Ok(()),
            Magnetisation::Pattern(p) => p.validate(),
        }
    }

    /// These groups with the magnetisation `pattern`.
    pub fn with_pattern(self, pattern: Pattern) -> Params {
        Params { magnetisation: Magnetisation::Pattern(pattern), ..self }
    }

    /// Number of magnetisation segments: S, or the pattern's count.
    pub fn magnetisation_segments(&self) -> usize {
        match &self.magnetisation {
            Magnetisation::Alternating => self.segments.max(1) as usize,
            Magnetisation::Pattern(p) => p.segments().len(),
        }
    }

    /// `(chi_t, chi_n)` on segment r (from 0), the tangential and normal components of the
    /// magnetisation (M3): `((-1)^r, 0)` for the alternating segments, `(m_r cos phi_r,
    /// m_r sin phi_r)` for a pattern.
    pub fn segment_magnetisation(&self, r: usize) -> (f64, f64) {
        match &self.magnetisation {
            Magnetisation::Alternating => (if r.is_multiple_of(2) { 1.0 } else { -1.0 }, 0.0),
            Magnetisation::Pattern(p) => p.segments().get(r).map_or((0.0, 0.0), Segment::components),
        }
    }

    /// The segment (from 0) that contains xi: segment r covers `[xi_(r-1), xi_r)`, the last
    /// one includes 1 (M3).
    pub fn segment_at(&self, xi: f64) -> usize {
        match &self.magnetisation {
            Magnetisation::Alternating => ((xi * self.segments as f64).floor() as i64).clamp(0, self.segments.max(1) as i64 - 1) as usize,
            Magnetisation::Pattern(p) => {
                let s = p.segments();
                s.iter().position(|seg| xi < seg.end).unwrap_or(s.len().saturating_sub(1))
            }
        }
    }

    /// The tangential magnetisation `chi_t(xi) = m(xi) cos phi(xi)`: the paper's sign
    /// `chi(xi) = (-1)^(r-1)` on `[(r-1)/S, r/S)` (eq. 11) for the alternating segments (M3).
    pub fn chi(&self, xi: f64) -> f64 {
        self.segment_magnetisation(self.segment_at(xi)).0
    }

    /// The normal magnetisation `chi_n(xi) = m(xi) sin phi(xi)` (M3; zero for the paper's).
    pub fn chi_normal(&self, xi: f64) -> f64 {
        self.segment_magnetisation(self.segment_at(xi)).1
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
    /// The largest |v| the model accepts.
    pub const MAX_V: f64 = 100.0;
    /// The largest |P| the model accepts.
    pub const MAX_P: f64 = 1e4;
    /// The largest |alpha| (rad) the model accepts.
    pub const MAX_ALPHA: f64 = 1e3;
    /// The largest |dv/dtau|, |dP/dtau| and |dalpha/dtau| the model accepts.
    pub const MAX_RATE: f64 = 1e6;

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

    /// Validate the loads: finite, |v| <= [`Loads::MAX_V`] (100), |P| <= [`Loads::MAX_P`] (1e4),
    /// |alpha| <= [`Loads::MAX_ALPHA`] (1e3), every rate d/dtau at most [`Loads::MAX_RATE`] (1e6).
    pub fn validate(&self) -> Result<(), ParamError> {
        let (v, p, alpha, rate) = (Loads::MAX_V, Loads::MAX_P, Loads::MAX_ALPHA, Loads::MAX_RATE);
        check_range("v", self.v, -v, v, "[-100, 100]")?;
        check_range("dv/dtau", self.v_rate, -rate, rate, "[-1e6, 1e6]")?;
        check_range("P", self.p, -p, p, "[-1e4, 1e4]")?;
        check_range("alpha", self.alpha, -alpha, alpha, "[-1e3, 1e3]")?;
        check_range("dP/dtau", self.p_rate, -rate, rate, "[-1e6, 1e6]")?;
        check_range("dalpha/dtau", self.alpha_rate, -rate, rate, "[-1e6, 1e6]")?;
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
    /// (7500 kg/m^3, remanence 1.2 T) in a 1030 kg/m^3 silicone matrix with E0 = 3.868 MPa; the
    /// composite's remanence is the particles' volume average, B^r = 0.02 x 1.2 T = 0.024 T.
    /// It gives T0 = 0.9516 s and P/B^a = 57.93 per tesla (docs/fmu.md).
    pub const ELASTOMER_WATER: PhysicalPipe = PhysicalPipe {
        length: 0.47,
        inner_diameter: 6.3e-3,
        outer_diameter: 15.7e-3,
        e0: 3.868e6,
        particle_fraction: 0.02,
        rho_matrix: 1030.26,
        rho_particles: 7500.0,
        rho_fluid: 1000.0,
        residual_flux: 0.024,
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

    /// The paper's S = 3 as a pattern: the same chi everywhere (ends included), no normal part.
    #[test]
    fn alternating_pattern_is_the_papers_chi() {
        let paper = Params { segments: 3, ..Params::PAPER };
        let pattern = Params::PAPER.with_pattern(Pattern::alternating(3).unwrap());
        pattern.validate().unwrap();
        for k in 0..=300 {
            let xi = k as f64 / 300.0;
            assert_eq!(pattern.chi(xi), paper.chi(xi), "xi = {xi}");
            assert_eq!(pattern.chi_normal(xi), 0.0);
        }
        assert_eq!(pattern.magnetisation_segments(), 3);
    }

    /// Every rule of `Pattern::validate` names the segment and the value.
    #[test]
    fn bad_patterns_are_named() {
        let seg = Segment::tangential;
        let msg = |s: &[Segment]| Pattern::new(s).unwrap_err().to_string();
        assert_eq!(msg(&[]), "magnetisation segments = 0 is outside its allowed range [1, 16]");
        assert_eq!(msg(&[seg(1.0, 1.0); 17]), "magnetisation segments = 17 is outside its allowed range [1, 16]");
        assert_eq!(
            msg(&[seg(0.5, 1.0), seg(0.4, 1.0), seg(1.0, 1.0)]),
            "magnetisation segment 2: end = 0.4 must be above the previous end 0.5: the ends must increase"
        );
        assert_eq!(
            msg(&[seg(0.5, 1.0), seg(0.5, 1.0), seg(1.0, 1.0)]),
            "magnetisation segment 2: end = 0.5 must be above the previous end 0.5: the ends must increase"
        );
        assert_eq!(
            msg(&[seg(0.0, 1.0), seg(1.0, 1.0)]),
            "magnetisation segment 1: end = 0 must be above the previous end 0: the ends must increase"
        );
        assert_eq!(
            msg(&[seg(0.5, 1.0), seg(0.9, 1.0)]),
            "magnetisation segment 2: end = 0.9 must be 1: the last segment ends at the free end"
        );
        assert_eq!(
            msg(&[seg(0.5, 1.0), seg(1.5, 1.0)]),
            "magnetisation segment 2: end = 1.5 is past the free end: the ends must be in (0, 1]"
        );
        assert!(msg(&[seg(0.5, 1.0), seg(0.5 + 1e-7, 1.0), seg(1.0, 1.0)]).contains("too short a segment"));
        assert_eq!(msg(&[seg(f64::NAN, 1.0)]), "magnetisation segment 1: end = NaN is not a finite number");
        assert_eq!(msg(&[seg(1.0, f64::INFINITY)]), "magnetisation segment 1: strength = inf is not a finite number");
        assert_eq!(
            msg(&[seg(0.5, 1.0), seg(1.0, -11.0)]),
            "magnetisation segment 2: strength = -11 is outside [-10, 10] (relative to the remanence B^r; the scale belongs in P)"
        );
        assert_eq!(
            msg(&[Segment { end: 1.0, strength: 1.0, angle: 1e4 }]),
            "magnetisation segment 1: angle = 10000 is outside [-1000, 1000] rad"
        );
        assert_eq!(
            msg(&[Segment { end: 1.0, strength: 1.0, angle: f64::NAN }]),
            "magnetisation segment 1: angle = NaN is not a finite number"
        );
        // The bounds themselves are accepted.
        Pattern::new(&[Segment { end: 1e-6, strength: 10.0, angle: -1e3 }, Segment { end: 1.0, strength: -10.0, angle: 1e3 }]).unwrap();
        // A deserialised pattern is checked too (count beyond the capacity).
        let mut bytes = postcard::to_stdvec(&Pattern::alternating(2).unwrap()).unwrap();
        bytes[0] = 40;
        let p: Pattern = postcard::from_bytes(&bytes).unwrap();
        assert!(p.validate().is_err() && p.segments().len() == MAX_PATTERN_SEGMENTS);
    }

    /// Components along and across the tangent: exactly (m, 0) at phi = 0.
    #[test]
    fn segment_components() {
        assert_eq!(Segment::tangential(1.0, -0.7).components(), (-0.7, 0.0));
        let (t, n) = Segment { end: 1.0, strength: 2.0, angle: std::f64::consts::FRAC_PI_6 }.components();
        assert!((t - 3f64.sqrt()).abs() < 1e-15 && (n - 1.0).abs() < 1e-15);
    }

    /// The example elastomer pipe: T0 = sqrt(gamma L / g) ~ 0.95 s, P per tesla ~ 57.9.
    #[test]
    fn elastomer_water_scales() {
        let d = PhysicalPipe::ELASTOMER_WATER.derive().unwrap();
        // T0 = L^2 sqrt((m+M)/EI) and gamma = (m+M) L^3 g / EI imply T0 = sqrt(gamma L / g).
        let t0_closed = (d.gamma * 0.47 / 9.81).sqrt();
        assert!((d.t0 - t0_closed).abs() < 1e-12);
        assert!((d.t0 - 0.95).abs() < 0.02, "T0 = {}", d.t0);
        // P/Ba = A L^2 B^r / (EI mu_0), with A, I of the annulus and EI = (m+M) L^3 g / gamma.
        // 241.3586 per tesla at B^r = 0.1 T (MagPipe's default P_per_Ba), times 0.024 / 0.1.
        assert!((d.p_per_tesla - 57.926).abs() < 0.01, "P/Ba = {}", d.p_per_tesla);
        assert!((d.beta - 0.142).abs() < 5e-4, "beta = {}", d.beta);
        assert!((d.gamma - 18.9).abs() < 0.01, "gamma = {}", d.gamma);
        assert!((d.mu - 5e-3).abs() < 2e-4, "mu = {}", d.mu);
    }
}
