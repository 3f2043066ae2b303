//! The discretisation error estimates (src/accuracy.rs, docs/accuracy.md) from trackers at N
//! and at 2N + 2: the same error model, each solution carried by its own tracker, so the
//! estimate costs two tracked analyses instead of two fresh simulations.

use super::cache::{FieldKey, LoadKey};
use super::{AnalysisError, Tracker};
use crate::accuracy::{critical_velocity_error_between, tip_error_between};

/// The estimated error of v_cr at N (`coarse`) at the field `key`, from `fine` at M > N.
pub fn critical_velocity_error(coarse: &mut Tracker, fine: &mut Tracker, key: FieldKey) -> Result<f64, AnalysisError> {
    let (n, m) = (coarse.modes(), fine.modes());
    let vn = coarse.critical(key)?.critical_velocity;
    let vm = fine.critical(key)?.critical_velocity;
    Ok(critical_velocity_error_between(vn, n, vm, m))
}

/// The estimated error of the static tip at N (`coarse`) at the loads `key`, in units of L.
pub fn tip_error(coarse: &mut Tracker, fine: &mut Tracker, key: LoadKey) -> Result<f64, AnalysisError> {
    let (n, m) = (coarse.modes(), fine.modes());
    let tip = |t: &mut Tracker| -> Result<(f64, f64), AnalysisError> {
        let q = t.equilibrium(key)?.q;
        let tip = t.model.tip_displacement(&q)?;
        Ok((tip.zeta1, tip.eta1))
    };
    let (a, b) = (tip(coarse)?, tip(fine)?);
    Ok(tip_error_between(a, n, b, m))
}
