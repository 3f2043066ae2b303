//! What each analysis output depends on, when it must be recomputed, and how far a tracker may
//! carry an answer before the full search is run again (docs/fmu.md, "Analysis outputs").
//!
//! | output | depends on |
//! |---|---|
//! | `critical_velocity`, `instability`, `dvcr_dBa`, `dvcr_dalpha`, `critical_velocity_error` | the field (P, alpha) |
//! | `stability_margin`, `stable_equilibria`, `tip_error` | the loads (v, P, alpha) |
//!
//! and every one on the parameters and the model (a new [`super::OutputAnalysis`] is built
//! when they change).

use crate::model::Loads;

/// The field (P, alpha) an output of the flow path depends on.
pub type FieldKey = (f64, f64);

/// The steady loads (v, P, alpha) an output at the current inputs depends on.
pub type LoadKey = (f64, f64, f64);

/// The field of `loads`.
pub fn field_key(loads: &Loads) -> FieldKey {
    (loads.p, loads.alpha)
}

/// The steady loads of `loads`.
pub fn load_key(loads: &Loads) -> LoadKey {
    (loads.v, loads.p, loads.alpha)
}

/// Whether the field angle reaches a multiple of pi between `a` and `b` (either end included):
/// the field along the pipe's axis, where an axial magnetisation makes the problem mirror
/// symmetric and the branch rule picks a side of its own, so that no tracker carries an answer
/// across it.
pub fn reaches_axis(a: f64, b: f64) -> bool {
    use std::f64::consts::PI;
    (a / PI).floor() != (b / PI).floor() || a.rem_euclid(PI) == 0.0 || b.rem_euclid(PI) == 0.0
}

/// How far (in each load) a tracked answer may move from the last full search before the
/// search is run again: the largest steps of the branch rule's own continuation
/// ([`crate::model::branches::PathOptions`]), so that a tracker never spans more of the load
/// space than one step of the fresh search does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrustRegion {
    /// Largest distance in v.
    pub v: f64,
    /// Largest distance in P, at every |P| (the fresh continuation's step grows with |P| beyond
    /// 10; a tracker's reach does not: births of folds and equilibria come closer together there).
    pub p: f64,
    /// Largest distance in alpha (rad).
    pub alpha: f64,
}

/// The flow path of a field is tracked within one continuation step of the last full path
/// (PathOptions::default(): 0.5 in P, 0.1 rad in alpha; v does not enter).
pub const FIELD_TRUST: TrustRegion = TrustRegion { v: f64::INFINITY, p: 0.5, alpha: 0.1 };

/// The set of stable equilibria is tracked within half a continuation step of the last full
/// branch search in every load (0.125 in v, 0.25 in P, 0.05 rad in alpha): the search is run
/// again at least that often, so an equilibrium born away from the tracked ones is found
/// within that distance of its birth.
pub const CENSUS_TRUST: TrustRegion = TrustRegion { v: 0.125, p: 0.25, alpha: 0.05 };

/// One tracked step of the followed equilibrium may move at most one continuation step in v
/// (0.25) and a field step (0.5 in P, 0.1 rad in alpha); farther, it is solved afresh.
pub const EQUILIBRIUM_STEP: TrustRegion = TrustRegion { v: 0.25, p: 0.5, alpha: 0.1 };

impl TrustRegion {
    /// The distance from `a` to `b` in units of the region (at most 1: inside).
    pub fn distance(&self, a: LoadKey, b: LoadKey) -> f64 {
        let p_scale = self.p;
        let dv = if self.v.is_finite() { (a.0 - b.0).abs() / self.v } else { 0.0 };
        dv.max((a.1 - b.1).abs() / p_scale).max((a.2 - b.2).abs() / self.alpha)
    }

    /// Whether `b` is within the region around `a`.
    pub fn contains(&self, a: LoadKey, b: LoadKey) -> bool {
        self.distance(a, b) <= 1.0
    }
}

/// How often each analysis was computed and how (deterministic counts, for tests and the
/// per-output cost table of docs/fmu.md).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Flow paths computed from scratch (the branch rule's scan in v with its Hopf search).
    pub full_paths: u64,
    /// Crossings (v_cr) carried to a new field by Newton on the Hopf system.
    pub tracked_crossings: u64,
    /// Equilibria on the path solved by the branch rule's continuation.
    pub fresh_equilibria: u64,
    /// Equilibria carried from the last loads by tangent-predicted Newton.
    pub tracked_equilibria: u64,
    /// Branch searches (every seed, deflated Newton).
    pub full_censuses: u64,
    /// Sets of stable equilibria carried from the last loads by Newton on each member.
    pub tracked_censuses: u64,
    /// Derivatives of v_cr (dvcr_dBa, dvcr_dalpha).
    pub sensitivities: u64,
    /// Trackers that could not vouch for their answer and fell back to the full search.
    pub fallbacks: u64,
}

impl std::ops::AddAssign for Counts {
    fn add_assign(&mut self, o: Counts) {
        self.full_paths += o.full_paths;
        self.tracked_crossings += o.tracked_crossings;
        self.fresh_equilibria += o.fresh_equilibria;
        self.tracked_equilibria += o.tracked_equilibria;
        self.full_censuses += o.full_censuses;
        self.tracked_censuses += o.tracked_censuses;
        self.sensitivities += o.sensitivities;
        self.fallbacks += o.fallbacks;
    }
}
