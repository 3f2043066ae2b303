//! The simulation configuration that the parameters describe, and what each interface allows.

use super::data::{Experiment, Parameters};
use super::error::FmuError;
use super::variables::{lookup, vr, VarType, ME_MODES};
use crate::model::params::MAX_PATTERN_SEGMENTS;
use crate::model::{Discretisation, Fidelity, Magnetisation, ParamError, Params, Pattern, Segment};
use crate::simulation::{Reduction, SimConfig, WorkLimit};
use crate::solver::Method;

/// The simulation configuration that parameters and experiment describe (the core validates it).
pub(super) fn config_of(p: &Parameters, experiment: &Experiment) -> Result<SimConfig, FmuError> {
    let (fidelity, reduction) = model_rung(p.model)?;
    let modes = usize::try_from(p.modes).map_err(|_| FmuError::bad("N", p.modes, "must be >= 1"))?;
    // 0 = the core's measured default for N (and S).
    let nodes = usize::try_from(p.nodes_per_panel).map_err(|_| FmuError::bad("nodes_per_panel", p.nodes_per_panel, "must be >= 0"))?;
    let tolerance = experiment.tolerance.unwrap_or(p.tolerance);
    let method = Method::from_settings(p.solver, tolerance, p.rk4_step).map_err(|e| FmuError::Initialisation(e.into()))?;
    let segments = u32::try_from(p.segments).map_err(|_| FmuError::bad("S", p.segments, "must be >= 1"))?;
    Ok(SimConfig {
        params: Params { beta: p.beta, gamma: p.gamma, mu: p.mu, segments, magnetisation: magnetisation_of(p)? },
        disc: Discretisation { modes, nodes_per_panel: nodes, panels_per_segment: 0 },
        fidelity,
        method,
        reduction,
        // Seconds to tau. With a lag the core's analyses (critical_velocity, stability_margin)
        // describe the field the pipe feels now, which lags the inputs.
        coil_time_constant: p.coil_time_constant / p.t0,
        work_limit: match u64::try_from(p.max_rhs_per_step) {
            Ok(0) => WorkLimit::Auto,
            Ok(n) => WorkLimit::Rhs(n),
            Err(_) => return Err(FmuError::bad("max_rhs_per_step", p.max_rhs_per_step, "must be >= 0")),
        },
        buckling_side: f64::from(p.buckling_side),
        model_tolerance: p.model_tolerance,
    })
}

/// The magnetisation the parameters describe (docs/model.md M3): the S alternating segments
/// for `magnetisation_segments = 0`, else the pattern of the first `magnetisation_segments`
/// slots of `segment_end`, `magnetisation` and `magnetisation_angle` (the rest are ignored),
/// checked as a whole by `Pattern::new` (the ends can only be checked together, once all are
/// set); an error names the FMU's variable, e.g. `segment_end[2]`.
pub(super) fn magnetisation_of(p: &Parameters) -> Result<Magnetisation, FmuError> {
    let count = p.magnetisation_segments;
    let n = usize::try_from(count)
        .ok()
        .filter(|&n| n <= MAX_PATTERN_SEGMENTS)
        .ok_or_else(|| FmuError::bad("magnetisation_segments", count, "must be in [0, 16]"))?;
    if n == 0 {
        return Ok(Magnetisation::Alternating);
    }
    let segments: Vec<Segment> =
        (0..n).map(|k| Segment { end: p.segment_end[k], strength: p.magnetisation[k], angle: p.magnetisation_angle[k] }).collect();
    Pattern::new(&segments).map(Magnetisation::Pattern).map_err(|e| match e {
        ParamError::Segment { segment, what, value, why } => {
            let (first, why) = match what {
                "end" => (vr::SEGMENT_END_FIRST, format!("{why} (magnetisation_segments = {count})")),
                "strength" => (vr::MAGNETISATION_FIRST, why),
                _ => (vr::MAGNETISATION_ANGLE_FIRST, why),
            };
            let name = lookup(first + segment as u32 - 1, VarType::Real).map_or("magnetisation", |v| v.name);
            FmuError::bad(name, value, why)
        }
        other => FmuError::bad("magnetisation_segments", count, other),
    })
}

/// Model Exchange integrates the full model's states with the master's solver: the exact or
/// cubic model, N of this build, and no coil lag (whose field would be two more states).
pub(super) fn check_model_exchange(p: &Parameters) -> Result<(), FmuError> {
    if !matches!(p.model, 0 | 1) {
        return Err(FmuError::bad("model", p.model, "Model Exchange integrates the full model: model must be 0 (exact) or 1 (cubic); the linear, quasistatic and auto rungs (2, 3, 4) are co-simulation only"));
    }
    if usize::try_from(p.modes).ok() != Some(ME_MODES) {
        return Err(FmuError::bad(
            "N",
            p.modes,
            format!("in Model Exchange N is fixed by modelDescription.xml: this FMU has {ME_MODES} modes (2N = {} states); build another with `cargo xtask fmu --modes N`", 2 * ME_MODES),
        ));
    }
    if p.coil_time_constant != 0.0 {
        return Err(FmuError::bad(
            "coil_time_constant",
            p.coil_time_constant,
            "Model Exchange has no coil lag: it must be 0 (use co-simulation for a lagged coil)",
        ));
    }
    Ok(())
}

/// The rung of the model ladder selected by the `model` parameter.
pub(super) fn model_rung(model: i32) -> Result<(Fidelity, Reduction), FmuError> {
    match model {
        0 => Ok((Fidelity::Exact, Reduction::Full)),
        1 => Ok((Fidelity::Cubic, Reduction::Full)),
        2 => Ok((Fidelity::Exact, Reduction::Linear)),
        3 => Ok((Fidelity::Exact, Reduction::Quasistatic)),
        4 => Ok((Fidelity::Exact, Reduction::Auto)),
        _ => Err(FmuError::bad("model", model, "must be 0 (exact), 1 (cubic), 2 (linear), 3 (quasistatic) or 4 (auto)")),
    }
}

/// The value of the model enumeration of a rung (the inverse of [`model_rung`]).
pub(super) fn model_code(rung: Reduction, fidelity: Fidelity) -> i32 {
    match (rung, fidelity) {
        (Reduction::Full, Fidelity::Cubic) => 1,
        (Reduction::Full, _) => 0,
        (Reduction::Linear, _) => 2,
        (Reduction::Quasistatic, _) => 3,
        (Reduction::Auto, _) => 4,
    }
}
