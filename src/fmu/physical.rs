//! MagPipePhysical.fmu's front-end (docs/fmu.md, "MagPipePhysical.fmu"): the same instance as
//! MagPipe.fmu's with a physical pipe in SI units in place of the dimensionless groups. The
//! pipe's properties and the flow speed U live here ([`PhysicalSide`]); [`map`] turns them into
//! the instance's dimensionless `Parameters` and `Inputs` by `PhysicalPipe::derive` (paper
//! eq. 20, 35, 36: beta, gamma, mu, P_per_Ba, T0, and v = U L sqrt(M/EI)), so the simulation
//! below never sees SI units. Time is seconds in both FMUs already (t = T0 tau).
//!
//! Each property is checked when it is set ([`check_pipe_parameter`]); whether they make a pipe
//! the model can simulate (the bore inside the wall, the groups within the model's ranges, the
//! loads of U and Ba) only once all are set, as the magnetisation pattern is: [`map`] runs
//! whenever a value changes and its result is taken when it succeeds, and its error is the
//! fmi2Error of the first call that needs the groups (reading a calculated parameter or an
//! output, fmi2ExitInitializationMode). After initialisation the pipe is fixed, and a U or Ba
//! that the model refuses is an error when it is set.

use serde::{Deserialize, Serialize};

use super::data::{InputRates, Inputs, Parameters};
use super::error::{FmuError, Outcome};
use super::instance::Instance;
use super::plausibility::millitesla_hint;
use super::state::Snapshot;
use super::units::{Scales, Units};
use super::validation::{check_real_parameter, loads_of};
use super::variables::{
    CalculatedParameter, PhysicalInput, PhysicalOutput, PipeParameter, PipeParameters, RealOutput, RealParameter, VarType, MAGPIPE_ONLY,
};
use crate::model::params::{DerivedScales, Num};
use crate::model::{ParamError, PhysicalPipe};

/// What a MagPipePhysical instance holds beyond MagPipe's: the pipe and the flow speed (in its
/// FMU states too).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicalSide {
    /// The pipe's properties as last set.
    pub pipe: PipeParameters,
    /// The flow speed U (m/s) as last set, or where its ramp ended.
    pub u: f64,
    /// dU/dt (m/s^2) over the next step, from fmi2SetRealInputDerivatives.
    pub du_dt: f64,
}

impl Default for PhysicalSide {
    fn default() -> Self {
        PhysicalSide { pipe: PipeParameters::default(), u: super::variables::start::U, du_dt: 0.0 }
    }
}

impl PipeParameters {
    /// The physical pipe of these properties (eq. 20, 35, 36 take it from here).
    pub fn pipe(&self) -> PhysicalPipe {
        PhysicalPipe {
            length: self.length,
            inner_diameter: self.inner_diameter,
            outer_diameter: self.outer_diameter,
            e0: self.matrix_youngs_modulus,
            particle_fraction: self.particle_volume_fraction,
            rho_matrix: self.matrix_density,
            rho_particles: self.particle_density,
            rho_fluid: self.fluid_density,
            residual_flux: self.composite_remanence,
            kelvin_voigt: self.kelvin_voigt_coefficient,
            g: self.gravity,
        }
    }
}

/// A Real variable of MagPipePhysical's own (the rest are MagPipe's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhysicalReal {
    /// The flow speed U.
    Input(PhysicalInput),
    /// A property of the pipe (L among them).
    Pipe(PipeParameter),
    /// A group or scale calculated from the pipe (MagPipe's parameter of the same value reference).
    Calculated(CalculatedParameter),
    /// critical_flow_speed, its error estimate and its derivatives.
    Output(PhysicalOutput),
}

impl PhysicalReal {
    /// MagPipePhysical's own Real variable of a value reference.
    pub fn from_vr(r: u32) -> Option<PhysicalReal> {
        PhysicalInput::from_vr(r)
            .map(PhysicalReal::Input)
            .or_else(|| PipeParameter::from_vr(r).map(PhysicalReal::Pipe))
            .or_else(|| CalculatedParameter::from_vr(r).map(PhysicalReal::Calculated))
            .or_else(|| PhysicalOutput::from_vr(r).map(PhysicalReal::Output))
    }

    /// Its name in the model description.
    pub fn name(self) -> &'static str {
        match self {
            PhysicalReal::Input(v) => v.name(),
            PhysicalReal::Pipe(v) => v.name(),
            PhysicalReal::Calculated(v) => v.name(),
            PhysicalReal::Output(v) => v.name(),
        }
    }
}

/// Whether a value reference is one of MagPipe's that MagPipePhysical does not have
/// (critical_velocity, critical_velocity_error, dvcr_dBa, dvcr_dalpha).
pub fn magpipe_only(vr: u32) -> bool {
    MAGPIPE_ONLY.contains(&vr)
}

/// A property on its own, as it is set: finite, within the model description's bounds, and
/// positive where a pipe needs it (the bore of a pipe that conveys fluid, every density).
pub(super) fn check_pipe_parameter(var: PipeParameter, x: f64) -> Result<(), FmuError> {
    let bad = |why: String| FmuError::bad(var.name(), x, why);
    if !x.is_finite() {
        return Err(bad("not a finite number".into()));
    }
    match var {
        PipeParameter::InnerDiameter | PipeParameter::FluidDensity if x <= 0.0 => {
            return Err(bad("must be > 0: the pipe conveys fluid (for an empty pipe use MagPipe.fmu with beta = 0)".into()))
        }
        PipeParameter::MatrixDensity | PipeParameter::ParticleDensity if x <= 0.0 => return Err(bad("must be > 0: a density".into())),
        _ => {}
    }
    let (lo, hi) = var.bounds();
    if lo.is_some_and(|lo| x < lo) || hi.is_some_and(|hi| x > hi) {
        return Err(bad(format!("must be in {} (the modelDescription's range)", range((lo, hi)))));
    }
    Ok(())
}

/// The dimensionless side of a MagPipePhysical instance: MagPipe's parameters, inputs and rates
/// with the groups, scales and flow velocity of the pipe, and the pipe's U per unit of v.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Mapping {
    pub params: Parameters,
    pub inputs: Inputs,
    pub rates: InputRates,
    /// `U / v = 1 / (L sqrt(M/EI))` (m/s), finite: the pipe conveys fluid.
    pub u_per_v: f64,
}

/// `params`, `inputs` and `rates` with what the physical side gives them (eq. 20, 35, 36):
/// beta, gamma, mu, P_per_Ba, T0, L from `PhysicalPipe::derive`, v = U / (U per v) and its
/// rate. Checked in full: every property, the bore inside the wall, the groups within the
/// ranges MagPipe accepts (and the coil lag within 1e6 T0), the loads of the inputs.
pub(super) fn map(side: &PhysicalSide, params: &Parameters, inputs: &Inputs, rates: &InputRates) -> Result<Mapping, FmuError> {
    let pipe = &side.pipe;
    for var in PipeParameter::ALL {
        check_pipe_parameter(var, pipe.real(var))?;
    }
    for (name, x) in [("U", side.u), ("dU/dt", side.du_dt)] {
        if !x.is_finite() {
            return Err(FmuError::bad(name, x, "not a finite number"));
        }
    }
    if pipe.inner_diameter >= pipe.outer_diameter {
        return Err(FmuError::bad(
            "inner_diameter",
            pipe.inner_diameter,
            format!("must be below outer_diameter = {} m: the bore lies inside the wall", Num(pipe.outer_diameter)),
        ));
    }
    let d = pipe.pipe().derive().map_err(|e| FmuError::PhysicalPipe(format!("the pipe's properties: {e}")))?;
    let mut p = *params;
    (p.beta, p.gamma, p.mu, p.p_per_ba, p.t0, p.length) = (d.beta, d.gamma, d.mu, d.p_per_tesla, d.t0, pipe.length);
    for (var, formula) in [
        (RealParameter::Beta, "M/(m+M)"),
        (RealParameter::Gamma, "(m+M) L^3 g / EI"),
        (RealParameter::Mu, "kelvin_voigt_coefficient / T0"),
        (RealParameter::T0, "L^2 sqrt((m+M)/EI)"),
    ] {
        let x = p.real(var);
        let (lo, hi) = var.bounds();
        if !x.is_finite() || lo.is_some_and(|lo| x < lo) || hi.is_some_and(|hi| x > hi) {
            return Err(out_of_range(var.name(), formula, x, (lo, hi), &d, pipe));
        }
    }
    check_real_parameter(RealParameter::CoilTimeConstant, p.coil_time_constant, &p)?;
    // Finite with the bounds of the properties (at least 1e-3 kg/m3 of fluid in a bore of at
    // least 1 nm: U per v below 1e29 m/s); checked all the same, outputs are never infinite.
    let u_per_v = d.u_per_v;
    for (what, x) in [("U_per_v = 1 / (L sqrt(M/EI))", u_per_v), ("P_per_Ba = A L^2 B^r / (EI mu_0)", p.p_per_ba)] {
        if !(x.is_finite() && x.abs() < 1e200) {
            return Err(FmuError::PhysicalPipe(format!("this pipe gives {what} = {}, which the model cannot use", Num(x))));
        }
    }
    let i = Inputs { v: side.u / u_per_v, ..*inputs };
    let r = InputRates { dv_dt: side.du_dt / u_per_v, ..*rates };
    loads_of(&i, &r, &p).validate().map_err(|e| {
        // The input (or rate) that gives the refused load, with the bound of this pipe in its units.
        let name = match &e {
            ParamError::OutOfRange { name, .. } | ParamError::NotFinite { name, .. } => *name,
            ParamError::Segment { .. } => "",
        };
        let units = Units { physical: Some(Scales { u_per_v, p_per_ba: p.p_per_ba, t0: p.t0 }) };
        let value = match name {
            "v" => side.u,
            "dv/dtau" => side.du_dt,
            "P" => i.ba,
            "dP/dtau" => r.dba_dt,
            "dalpha/dtau" => r.dalpha_dt,
            _ => return FmuError::bad("alpha", i.alpha, e),
        };
        let Some((limit, _)) = units.limit(name) else { return FmuError::bad("alpha", i.alpha, e) };
        let scale = match name {
            "v" | "dv/dtau" => format!("U_per_v = {} m/s", Num(six(u_per_v))),
            "P" | "dP/dtau" => format!("P_per_Ba = {} per tesla", Num(six(p.p_per_ba))),
            _ => format!("T0 = {} s", Num(six(p.t0))),
        };
        let hint = if name == "P" { millitesla_hint(i.ba) } else { String::new() };
        FmuError::bad(limit.input, value, format!("beyond {}, the most this pipe takes ({scale}){hint}", limit.text()))
    })?;
    Ok(Mapping { params: p, inputs: i, rates: r, u_per_v })
}

impl Instance {
    /// MagPipePhysical: the mapping of the current pipe and flow speed ([`map`]); None for MagPipe.
    pub(super) fn physical_mapping(&self) -> Result<Option<Mapping>, FmuError> {
        self.physical.as_ref().map(|side| map(side, &self.params, &self.inputs, &self.rates)).transpose()
    }

    /// Take the mapping where it succeeds (while the properties are being set it may not yet).
    pub(super) fn sync_physical(&mut self) {
        if let Ok(Some(m)) = self.physical_mapping() {
            self.take_mapping(m);
        }
    }

    /// Take the mapping, or fail with the reason the pipe cannot be simulated.
    pub(super) fn apply_physical(&mut self) -> Result<(), FmuError> {
        if let Some(m) = self.physical_mapping()? {
            self.take_mapping(m);
        }
        Ok(())
    }

    fn take_mapping(&mut self, m: Mapping) {
        (self.params, self.inputs, self.rates) = (m.params, m.inputs, m.rates);
    }

    /// How this instance's messages name the loads and outputs (src/fmu/units.rs): MagPipe's
    /// names, or MagPipePhysical's with the scales of its pipe (where the pipe does not map yet,
    /// those of the groups in use: U / v = L / (sqrt(beta) T0)).
    pub(super) fn units(&self) -> Units {
        if self.physical.is_none() {
            return Units::REGULAR;
        }
        let (p, u_per_v) = match self.physical_mapping() {
            Ok(Some(m)) => (m.params, m.u_per_v),
            _ => (self.params, self.params.length / (self.params.beta.sqrt() * self.params.t0)),
        };
        Units { physical: Some(Scales { u_per_v, p_per_ba: p.p_per_ba, t0: p.t0 }) }
    }

    /// MagPipePhysical's U per unit of v (m/s), for the outputs in m/s.
    pub(super) fn flow_speed_per_v(&self) -> Result<f64, FmuError> {
        Ok(self.physical_mapping()?.map_or(1.0, |m| m.u_per_v))
    }

    /// Set one of MagPipePhysical's own Real variables in `side` (checked on its own); Ok(false)
    /// for MagPipe's variables, which MagPipePhysical shares.
    pub(super) fn set_physical_real(&self, side: &mut PhysicalSide, r: u32, x: f64) -> Result<bool, FmuError> {
        match PhysicalReal::from_vr(r) {
            Some(PhysicalReal::Input(PhysicalInput::U)) => {
                if !x.is_finite() {
                    return Err(FmuError::bad("U", x, "not a finite number"));
                }
                side.u = x;
            }
            Some(PhysicalReal::Pipe(var)) => {
                self.check_parameter_settable(var.name())?;
                check_pipe_parameter(var, x)?;
                side.pipe.set_real(var, x);
            }
            Some(PhysicalReal::Calculated(var)) => {
                return Err(FmuError::NotSettable { name: var.name(), why: "at all (a calculated parameter: set the pipe's properties)" })
            }
            Some(PhysicalReal::Output(var)) => return Err(FmuError::NotSettable { name: var.name(), why: "at all (it is an output)" }),
            None if magpipe_only(r) => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real }),
            None => return Ok(false),
        }
        Ok(true)
    }

    /// Get one of MagPipePhysical's own Real variables; None for MagPipe's, which it shares.
    pub(super) fn get_physical_real(&mut self, r: u32) -> Result<Option<(f64, Outcome)>, FmuError> {
        let Some(side) = self.physical else { return Ok(None) };
        let value = match PhysicalReal::from_vr(r) {
            Some(PhysicalReal::Input(PhysicalInput::U)) => side.u,
            Some(PhysicalReal::Pipe(var)) => side.pipe.real(var),
            Some(PhysicalReal::Calculated(var)) => {
                // Only a pipe that can be simulated has groups.
                let m = self.physical_mapping()?.ok_or(FmuError::Unsupported("no physical pipe"))?;
                if var == CalculatedParameter::UPerV {
                    m.u_per_v
                } else {
                    let var = RealParameter::from_vr(var.vr()).ok_or(FmuError::Unsupported("a calculated parameter without its group"))?;
                    m.params.real(var)
                }
            }
            Some(PhysicalReal::Output(PhysicalOutput::V)) => {
                // The flow velocity the model computes with (U over U per v; where a ramp of U
                // ended, the ramp's end in v), of a pipe that can be simulated.
                self.initialised_sim("outputs can be read from fmi2EnterInitializationMode on")?;
                self.physical_mapping()?;
                self.inputs.v
            }
            Some(PhysicalReal::Output(var)) => {
                let u_per_v = self.flow_speed_per_v()?;
                let regular = match var {
                    PhysicalOutput::CriticalFlowSpeed => RealOutput::CriticalVelocity,
                    PhysicalOutput::CriticalFlowSpeedError => RealOutput::CriticalVelocityError,
                    PhysicalOutput::DucrDba => RealOutput::DvcrDba,
                    PhysicalOutput::DucrDalpha => RealOutput::DvcrDalpha,
                    PhysicalOutput::V => unreachable!("v is read above"),
                };
                let (x, outcome) = self.output(regular)?;
                // The unknown value of a failed analysis stays the unknown value.
                let scaled = if x == super::values::UNKNOWN { x } else { x * u_per_v };
                return Ok(Some((scaled, outcome)));
            }
            None if magpipe_only(r) => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real }),
            None => return Ok(None),
        };
        Ok(Some((value, Outcome::Ok)))
    }
}

/// MagPipePhysical's side of an FMU state read back: every property and U acceptable on its
/// own; after initialisation also a pipe the model can simulate whose groups, v and rate of v
/// are the state's (a state is the FMU's own: only a crafted one can disagree).
pub(super) fn check_physical(side: &PhysicalSide, s: &Snapshot) -> Result<(), FmuError> {
    for var in PipeParameter::ALL {
        check_pipe_parameter(var, side.pipe.real(var))?;
    }
    for (name, x) in [("U", side.u), ("dU/dt", side.du_dt)] {
        if !x.is_finite() {
            return Err(FmuError::bad(name, x, "not a finite number"));
        }
    }
    if !s.phase.initialised() {
        return Ok(());
    }
    let m = map(side, &s.params, &s.inputs, &s.rates)?;
    let p = &s.params;
    let groups = |p: &Parameters| [p.beta, p.gamma, p.mu, p.p_per_ba, p.t0, p.length, p.coil_time_constant];
    // U where a ramp ended is v times U per v, so v and U agree to rounding.
    let v_agrees = (m.inputs.v - s.inputs.v).abs() <= 1e-12 * s.inputs.v.abs().max(1.0);
    if groups(&m.params) != groups(p) || !v_agrees || m.rates.dv_dt != s.rates.dv_dt {
        return Err(FmuError::PhysicalPipe(format!(
            "the state's groups (beta {}, gamma {}, mu {}, P_per_Ba {}, T0 {}, L {}) and flow are not those of its pipe and U = {} m/s (beta {}, gamma {}, mu {}, P_per_Ba {}, T0 {}, L {}, U_per_v {})",
            p.beta, p.gamma, p.mu, p.p_per_ba, p.t0, p.length, side.u,
            m.params.beta, m.params.gamma, m.params.mu, m.params.p_per_ba, m.params.t0, m.params.length, m.u_per_v
        )));
    }
    Ok(())
}

pub(super) use super::units::six;

/// `[lo, hi]` for a message, large and small bounds in exponent form (1e13, 1e-6).
fn range((lo, hi): (Option<f64>, Option<f64>)) -> String {
    let short = |x: f64| if x != 0.0 && x.is_finite() && !(1e-3..1e5).contains(&x.abs()) { format!("{x:e}") } else { Num(x).to_string() };
    format!("[{}, {}]", short(lo.unwrap_or(f64::NEG_INFINITY)), short(hi.unwrap_or(f64::INFINITY)))
}

/// A group of the pipe outside the range the model accepts, with the numbers it comes from.
fn out_of_range(
    name: &str,
    formula: &str,
    x: f64,
    (lo, hi): (Option<f64>, Option<f64>),
    d: &DerivedScales,
    pipe: &PipeParameters,
) -> FmuError {
    FmuError::PhysicalPipe(format!(
        "this pipe gives {name} = {formula} = {}, outside the range {} the model accepts (L = {} m, EI = {} N m^2, m + M = {} kg/m, T0 = {} s)",
        Num(six(x)),
        range((lo, hi)),
        Num(pipe.length),
        Num(six(d.bending_stiffness)),
        Num(six(d.mass_per_length)),
        Num(six(d.t0))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::variables::{start, vr};

    fn mapped(side: &PhysicalSide) -> Result<Mapping, FmuError> {
        map(side, &Parameters::default(), &Inputs::default(), &InputRates::default())
    }

    /// The defaults are the elastomer pipe of docs/fmu.md, exactly.
    #[test]
    fn default_pipe_is_the_elastomer_pipe() {
        assert_eq!(PipeParameters::default().pipe(), PhysicalPipe::ELASTOMER_WATER);
    }

    /// The groups are `PhysicalPipe::derive`'s, bit for bit, and U becomes v = U / (U per v);
    /// MagPipe's other parameters and the field inputs pass through.
    #[test]
    fn groups_and_flow_velocity_come_from_derive() {
        let side = PhysicalSide { u: 8.0, du_dt: 0.5, ..PhysicalSide::default() };
        let base = Parameters { tolerance: 1e-8, segments: 3, ..Parameters::default() };
        let inputs = Inputs { ba: 0.02, alpha: 1.0, ..Inputs::default() };
        let m = map(&side, &base, &inputs, &InputRates { dba_dt: 0.1, ..InputRates::default() }).unwrap();
        let d = PhysicalPipe::ELASTOMER_WATER.derive().unwrap();
        assert_eq!((m.params.beta, m.params.gamma, m.params.mu), (d.beta, d.gamma, d.mu));
        assert_eq!((m.params.p_per_ba, m.params.t0, m.params.length), (d.p_per_tesla, d.t0, 0.47));
        assert_eq!((m.params.tolerance, m.params.segments), (1e-8, 3));
        assert_eq!((m.inputs.v, m.inputs.ba, m.inputs.alpha), (8.0 / d.u_per_v, 0.02, 1.0));
        assert_eq!((m.rates.dv_dt, m.rates.dba_dt), (0.5 / d.u_per_v, 0.1));
        // docs/fmu.md: U / v = 1.3107 m/s for the default pipe.
        assert!((m.u_per_v - 1.3107).abs() < 1e-4, "{}", m.u_per_v);
        // The start values of MagPipe's scales are this derivation, printed; its P_per_Ba is the
        // pipe's at a composite remanence of 0.1 T, 0.1 / 0.024 times the pipe's own.
        assert!((m.params.t0 - start::T0).abs() < 1e-12 && (m.params.p_per_ba * 0.1 / 0.024 - start::P_PER_BA).abs() < 1e-9);
    }

    /// Independent arithmetic (eq. 20, 35, 36 written out here) for a pipe that is not the default.
    #[test]
    fn another_pipe_by_hand() {
        let mut side = PhysicalSide::default();
        let p = &mut side.pipe;
        (p.length, p.outer_diameter, p.inner_diameter, p.matrix_youngs_modulus) = (0.8, 0.02, 0.012, 2.0e6);
        (p.particle_volume_fraction, p.matrix_density, p.particle_density, p.composite_remanence) = (0.15, 1100.0, 7600.0, 0.12);
        (p.kelvin_voigt_coefficient, p.fluid_density, p.gravity) = (0.01, 998.0, 9.8);
        let m = mapped(&side).unwrap();
        let pi = std::f64::consts::PI;
        let e = 2.0e6 * (2.5 * 0.15 / (1.0 - 1.35 * 0.15f64)).exp();
        let rho = 0.85 * 1100.0 + 0.15 * 7600.0;
        let (a, i) = (pi / 4.0 * (0.02f64.powi(2) - 0.012f64.powi(2)), pi / 64.0 * (0.02f64.powi(4) - 0.012f64.powi(4)));
        let (mp, mf) = (rho * a, 998.0 * pi / 4.0 * 0.012 * 0.012);
        let t0 = 0.64 * ((mp + mf) / (e * i)).sqrt();
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-13 * y.abs();
        assert!(close(m.params.beta, mf / (mp + mf)));
        assert!(close(m.params.gamma, (mp + mf) * 0.512 * 9.8 / (e * i)));
        assert!(close(m.params.t0, t0));
        assert!(close(m.params.mu, 0.01 / t0));
        assert!(close(m.params.p_per_ba, a * 0.64 * 0.12 / (e * i * 1.256_637_062_12e-6)));
        assert!(close(m.u_per_v, 1.0 / (0.8 * (mf / (e * i)).sqrt())));
    }

    /// MagPipePhysical's variables are its own or MagPipe's; MagPipe's critical velocity, its error
    /// and its derivatives it lacks (v is its output, at MagPipe's value reference).
    #[test]
    fn every_variable_is_mapped() {
        use crate::fmu::variables::{RealVariable, PHYSICAL_VARIABLES};
        assert_eq!(MAGPIPE_ONLY, [vr::CRITICAL_VELOCITY, vr::CRITICAL_VELOCITY_ERROR, vr::DVCR_DBA, vr::DVCR_DALPHA]);
        assert_eq!(PhysicalReal::from_vr(vr::V), Some(PhysicalReal::Output(PhysicalOutput::V)));
        for v in PHYSICAL_VARIABLES.iter().filter(|v| v.ty == VarType::Real) {
            assert!(PhysicalReal::from_vr(v.vr).is_some() || RealVariable::from_vr(v.vr).is_some(), "{}", v.name);
        }
        assert_eq!(PipeParameter::ALL.len(), 11);
        assert_eq!(CalculatedParameter::ALL.map(|c| c.name()), ["beta", "gamma", "mu", "P_per_Ba", "T0", "U_per_v"]);
    }

    /// Each property alone: finite, within its bounds, positive where a pipe needs it.
    #[test]
    fn bad_properties_are_named() {
        let msg = |var: PipeParameter, x: f64| check_pipe_parameter(var, x).unwrap_err().to_string();
        assert_eq!(msg(PipeParameter::InnerDiameter, f64::NAN), "inner_diameter = NaN rejected: not a finite number");
        assert!(msg(PipeParameter::InnerDiameter, 0.0).contains("must be > 0: the pipe conveys fluid"));
        assert!(msg(PipeParameter::MatrixDensity, 2e5).contains("must be in [0, 1e5]"));
        assert!(msg(PipeParameter::MatrixDensity, -1.0).contains("must be > 0: a density"));
        assert!(msg(PipeParameter::ParticleDensity, 0.0).contains("must be > 0: a density"));
        assert!(msg(PipeParameter::ParticleVolumeFraction, 0.75).contains("must be in [0, 0.7]"));
        assert!(msg(PipeParameter::MatrixYoungsModulus, -5.0).contains("must be in [1, 1e13]"));
        assert!(msg(PipeParameter::Length, 0.0).contains("must be in [1e-6, 10000]"));
        for var in PipeParameter::ALL {
            check_pipe_parameter(var, PipeParameters::default().real(var)).unwrap();
        }
        assert_eq!(PipeParameter::OuterDiameter.vr(), vr::OUTER_DIAMETER);
    }

    /// Combinations: the bore inside the wall, the groups within MagPipe's ranges, the loads.
    #[test]
    fn bad_combinations_are_explained() {
        let with = |f: &dyn Fn(&mut PhysicalSide)| {
            let mut s = PhysicalSide::default();
            f(&mut s);
            mapped(&s).map(|_| ()).unwrap_err().to_string()
        };
        assert_eq!(
            with(&|s| s.pipe.inner_diameter = 0.02),
            "inner_diameter = 0.02 rejected: must be below outer_diameter = 0.0157 m: the bore lies inside the wall"
        );
        assert!(with(&|s| s.pipe.inner_diameter = s.pipe.outer_diameter).contains("must be below outer_diameter"));
        // A 10 m pipe of the default section: gamma = 18.9 (10/0.47)^3 = 1.8e5.
        let long = with(&|s| s.pipe.length = 10.0);
        assert!(long.starts_with("this pipe gives gamma = (m+M) L^3 g / EI = 18"), "{long}");
        assert!(long.contains("outside the range [-10000, 10000]"), "{long}");
        // A very damping rubber: mu = a / T0 = 20 > 10.
        assert!(with(&|s| s.pipe.kelvin_voigt_coefficient = 20.0).contains("this pipe gives mu = kelvin_voigt_coefficient / T0"));
        // U beyond the model's |v| <= 100 and Ba beyond |P| <= 1e4, in m/s and T of this pipe.
        let fast = with(&|s| s.u = 200.0);
        assert_eq!(fast, "U = 200 rejected: beyond |U| <= 131.069 m/s (100 U_per_v), the most this pipe takes (U_per_v = 1.31069 m/s)");
        let side = PhysicalSide::default();
        let e = map(&side, &Parameters::default(), &Inputs { ba: 200.0, ..Inputs::default() }, &InputRates::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "Ba = 200 rejected: beyond |Ba| <= 172.634 T (1e4 / P_per_Ba), the most this pipe takes (P_per_Ba = 57.9261 per tesla) (Ba is in tesla: 200 mT would be Ba = 0.2)"
        );
        // 1e4 / (0.24 x 241.358611401) = 172.6339 T, 100 x 1.3106896 = 131.069 m/s (docs/fmu.md).
        let ramp = with(&|s| s.du_dt = 1e9);
        assert!(ramp.starts_with("dU/dt = 1000000000 rejected: beyond |dU/dt| <= 1377350 m/s^2 (1e6 U_per_v / T0)"), "{ramp}");
        // A coil lag of more than 1e6 T0.
        let p = Parameters { coil_time_constant: 2e6, ..Parameters::default() };
        let e = map(&side, &p, &Inputs::default(), &InputRates::default()).unwrap_err();
        assert!(e.to_string().contains("must be at most 1e6 T0"), "{e}");
    }
}
