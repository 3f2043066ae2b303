//! Which values the FMU accepts: every parameter within the bounds of the variable list (the
//! generated `bounds()`), plus the few conditions that bounds cannot say; the inputs as the
//! model's own validation (`Loads::validate`) allows them. Used when values are set and when an
//! FMU state is read back. Before the end of initialisation an input is checked alone when it is
//! set ([`check_input_alone`]), and the loads that inputs and parameters give together once they
//! are final ([`check_final_values`], at initialisation), so the order of the set calls does not matter;
//! after it the parameters are fixed and every input is checked with them when it is set.

use super::config::model_rung;
use super::data::{InputRates, Inputs, Parameters};
use super::error::FmuError;
use super::plausibility::millitesla_hint;
use super::variables::{lookup, IntegerParameter, RealInput, RealParameter, VarType};
use crate::model::params::Num;
use crate::model::{Loads, ParamError};
use crate::solver::Method;

/// `[min, max]` of the model description, in words.
fn range_text(bounds: (Option<f64>, Option<f64>)) -> String {
    match bounds {
        (Some(lo), Some(hi)) => format!("must be in [{}, {}]", Num(lo), Num(hi)),
        (Some(lo), None) => format!("must be >= {}", Num(lo)),
        (None, Some(hi)) => format!("must be <= {}", Num(hi)),
        (None, None) => String::new(),
    }
}

fn within(x: f64, (lo, hi): (Option<f64>, Option<f64>)) -> bool {
    lo.is_none_or(|lo| x >= lo) && hi.is_none_or(|hi| x <= hi)
}

/// A Real parameter: finite, within its bounds, and what the bounds cannot say, with the other
/// parameters `params` (`coil_time_constant` at most 1e6 T0).
pub(super) fn check_real_parameter(var: RealParameter, x: f64, params: &Parameters) -> Result<(), FmuError> {
    check_real_parameter_alone(var, x)?;
    match var {
        RealParameter::CoilTimeConstant if x / params.t0 > 1e6 => {
            Err(FmuError::bad(var.name(), x, format!("must be at most 1e6 T0 = {} s", 1e6 * params.t0)))
        }
        _ => Ok(()),
    }
}

/// A Real parameter alone, as it is set: finite, within its bounds, and what the bounds cannot
/// say of it alone.
pub(super) fn check_real_parameter_alone(var: RealParameter, x: f64) -> Result<(), FmuError> {
    // An array element by its indexed name (segment_end[2]), a scalar by its name.
    let name = lookup(var.vr(), VarType::Real).map_or(var.name(), |v| v.name);
    let bad = |why: String| FmuError::bad(name, x, why);
    if !x.is_finite() {
        return Err(bad("not a finite number".into()));
    }
    if !within(x, var.bounds()) {
        return Err(bad(format!("{} (the modelDescription's range)", range_text(var.bounds()))));
    }
    match var {
        RealParameter::Length if x <= 0.0 => Err(bad("must be > 0".into())),
        RealParameter::SegmentEnd(_) if x <= 0.0 => Err(bad("must be > 0: a segment ends past the clamped end".into())),
        RealParameter::Tolerance => Method::from_settings(2, x, 1.0).map(|_| ()).map_err(|e| bad(e.to_string())),
        RealParameter::Rk4Step => Method::from_settings(1, 1e-6, x).map(|_| ()).map_err(|e| bad(e.to_string())),
        _ => Ok(()),
    }
}

/// An Integer (or Enumeration) parameter.
pub(super) fn check_integer_parameter(var: IntegerParameter, x: i32) -> Result<(), FmuError> {
    match var {
        IntegerParameter::Model => model_rung(x).map(|_| ()),
        IntegerParameter::BucklingSide if x != 1 && x != -1 => {
            Err(FmuError::bad(var.name(), x, "must be +1 or -1 (the side of eta1 at a symmetric branch point)"))
        }
        _ if !within(f64::from(x), var.bounds()) => {
            Err(FmuError::bad(var.name(), x, format!("{} (the modelDescription's range)", range_text(var.bounds()))))
        }
        _ => Ok(()),
    }
}

/// The loads that the inputs (with their rates) and the parameters give, as the model checks
/// them, when `name` is set to `x` (after initialisation: the parameters are final).
pub(super) fn check_inputs(name: &'static str, x: f64, inputs: &Inputs, rates: &InputRates, params: &Parameters) -> Result<(), FmuError> {
    if !x.is_finite() {
        return Err(FmuError::bad(name, x, "not a finite number"));
    }
    loads_of(inputs, rates, params).validate().map_err(|e| {
        let hint = if name == "Ba" && names_p(&e) { millitesla_hint(x) } else { String::new() };
        FmuError::bad(name, x, format!("{e}{hint}"))
    })
}

/// An input set before the end of initialisation, alone: finite, and v and alpha within the
/// model's bounds (theirs do not depend on a parameter; P = P_per_Ba Ba does, and is checked by
/// [`check_final_values`] once the parameters are final).
pub(super) fn check_input_alone(var: RealInput, x: f64) -> Result<(), FmuError> {
    if !x.is_finite() {
        return Err(FmuError::bad(var.name(), x, "not a finite number"));
    }
    let alone = match var {
        RealInput::V => Loads::steady(x, 0.0, 0.0),
        RealInput::Ba => return Ok(()),
        RealInput::Alpha => Loads::steady(0.0, 0.0, x),
    };
    alone.validate().map_err(|e| FmuError::bad(var.name(), x, e))
}

/// What depends on two values, with the final inputs, rates and parameters (at initialisation):
/// `coil_time_constant` within 1e6 T0, and the loads within the model's bounds, an error naming
/// the input or rate that takes them out.
pub(super) fn check_final_values(i: &Inputs, rates: &InputRates, p: &Parameters) -> Result<(), FmuError> {
    check_real_parameter(RealParameter::CoilTimeConstant, p.coil_time_constant, p)?;
    loads_of(i, rates, p).validate().map_err(|e| {
        let name = match &e {
            ParamError::OutOfRange { name, .. } | ParamError::NotFinite { name, .. } => *name,
            ParamError::Segment { .. } => "",
        };
        match name {
            "v" => FmuError::bad("v", i.v, e),
            "dv/dtau" => FmuError::bad("dv/dt", rates.dv_dt, format!("{e} (dv/dtau = T0 dv/dt)")),
            "P" => FmuError::bad("Ba", i.ba, format!("{e}{}", millitesla_hint(i.ba))),
            "dP/dtau" => FmuError::bad("dBa/dt", rates.dba_dt, format!("{e} (dP/dtau = T0 P_per_Ba dBa/dt)")),
            "dalpha/dtau" => FmuError::bad("dalpha/dt", rates.dalpha_dt, format!("{e} (dalpha/dtau = T0 dalpha/dt)")),
            _ => FmuError::bad("alpha", i.alpha, e),
        }
    })
}

/// Whether a refusal is about the magnetic load P.
fn names_p(e: &ParamError) -> bool {
    matches!(e, ParamError::OutOfRange { name: "P", .. } | ParamError::NotFinite { name: "P", .. })
}

/// The loads of the inputs and their ramps: P = P_per_Ba Ba, d/dtau = T0 d/dt.
pub(super) fn loads_of(i: &Inputs, rates: &InputRates, p: &Parameters) -> Loads {
    Loads {
        v: i.v,
        v_rate: rates.dv_dt * p.t0,
        p: p.p_per_ba * i.ba,
        alpha: i.alpha,
        p_rate: rates.dba_dt * p.t0 * p.p_per_ba,
        alpha_rate: rates.dalpha_dt * p.t0,
    }
}

/// Every parameter, input and rate (an FMU state read back).
pub(super) fn check_all(p: &Parameters, i: &Inputs, rates: &InputRates) -> Result<(), FmuError> {
    for var in RealParameter::ALL {
        check_real_parameter(var, p.real(var), p)?;
    }
    for var in IntegerParameter::ALL {
        check_integer_parameter(var, p.integer(var))?;
    }
    for (name, x) in [("dv/dt", rates.dv_dt), ("dBa/dt", rates.dba_dt), ("dalpha/dt", rates.dalpha_dt)] {
        if !x.is_finite() {
            return Err(FmuError::bad(name, x, "not a finite number"));
        }
    }
    check_inputs("v", i.v, i, rates, p)?;
    check_inputs("Ba", i.ba, i, rates, p)?;
    check_inputs("alpha", i.alpha, i, rates, p)
}
