//! The analysis outputs (critical velocity, stability margin, stable equilibria, sensitivities,
//! error estimates) as trackers over the branch rule of src/model/branches/: each is cached by
//! what it depends on ([`cache`]) and, when its inputs move, carried from the last answer by
//! Newton's method instead of searched for afresh; the full search runs where a tracker cannot
//! vouch for its answer (docs/fmu.md, "Analysis outputs"). Every answer is the one a fresh
//! [`crate::simulation::Simulation`] gives at the same loads, within the solve tolerances.
//!
//! - [`crossing`]: the flow path of a field and its v_cr, tracked as a Hopf point
//! - [`equilibrium`]: the followed equilibrium of the current loads and its stability margin
//! - [`census`]: the set of stable equilibria at the current loads
//! - [`accuracy`]: the discretisation error estimates from trackers at N and 2N + 2
//! - `predictor`: the trackers' extrapolation along a sweep
//!
//! The trackers are derived data: never part of an FMU state, rebuilt (by one full search)
//! after a restore.

pub mod accuracy;
pub mod cache;
pub mod census;
pub mod crossing;
pub mod equilibrium;
mod predictor;

use crate::model::branches::{BranchError, PathOptions};
use crate::model::sensitivity::{CriticalSensitivity, SensitivityError};
use crate::model::stability::CriticalOptions;
use crate::model::{Discretisation, Loads, Model, ModelError};
use crate::simulation::SimConfig;
pub use cache::Counts;
use thiserror::Error;

/// Why an analysis output could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalysisError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Branch(#[from] BranchError),
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
}

/// The analyses of one discretisation: a model of its own and the last answer of each tracker.
#[derive(Debug, Clone)]
pub struct Tracker {
    model: Model,
    opts: PathOptions,
    v_max: f64,
    field: Option<crossing::FieldAnalysis>,
    followed: Option<equilibrium::Followed>,
    census: Option<census::Census>,
    counts: Counts,
    notes: Vec<Note>,
    /// Whether equilibria come with their eigenvalues (false for the error estimate's
    /// trackers, which need the equilibrium's position only).
    margins: bool,
}

impl Tracker {
    /// Trackers for `config`'s model at the discretisation `disc`, none started.
    pub fn new(config: &SimConfig, disc: Discretisation) -> Result<Tracker, ModelError> {
        Ok(Tracker {
            model: Model::new(config.params, disc, config.fidelity)?,
            opts: PathOptions { side: config.buckling_side, ..PathOptions::default() },
            v_max: CriticalOptions::default().v_max,
            field: None,
            followed: None,
            census: None,
            counts: Counts::default(),
            notes: Vec::new(),
            margins: true,
        })
    }

    /// How often each analysis was computed, and how.
    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// Number of Galerkin modes of this tracker's model.
    pub fn modes(&self) -> usize {
        self.model.modes()
    }

    /// Forget every tracked answer: the next request runs the full search.
    pub fn forget(&mut self) {
        self.field = None;
        self.followed = None;
        self.census = None;
    }

    /// Why a tracker fell back to the full search since the last call (for a debug log).
    pub fn take_notes(&mut self) -> Vec<Note> {
        std::mem::take(&mut self.notes)
    }

    fn fell_back(&mut self, what: Tracked, loads: (f64, f64, f64), why: &str) {
        self.counts.fallbacks += 1;
        self.notes.push(Note { modes: self.modes(), what, loads, why: why.to_string() });
    }
}

/// The output a tracker follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracked {
    /// The critical velocity of a field (its loads have v = NaN).
    CriticalVelocity,
    /// The census of stable equilibria.
    Census,
    /// The followed equilibrium and its margin.
    Equilibrium,
}

/// Why a tracker fell back to the full search: which output, at which loads `(v, P, alpha)`,
/// and why (kept apart so that an FMU can name the loads in its own units).
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    pub modes: usize,
    pub what: Tracked,
    pub loads: (f64, f64, f64),
    pub why: String,
}

impl std::fmt::Display for Note {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.what {
            Tracked::CriticalVelocity => "the critical velocity",
            Tracked::Census => "the census of equilibria",
            Tracked::Equilibrium => "the followed equilibrium",
        };
        let (v, p, alpha) = self.loads;
        write!(f, "N = {}: {what} at v = {v}, P = {p}, alpha = {alpha}: {}; the full search is run", self.modes, self.why)
    }
}

/// The critical velocity outputs of one field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Critical {
    /// v_cr along the branch rule's path (`v_max` of the scan if it is stable up to it).
    pub critical_velocity: f64,
    /// True when no loss of stability was found up to `v_max`.
    pub stable_to_v_max: bool,
    /// The FMU's `instability`: 0 none, 1 flutter, 2 divergence or fold.
    pub instability: i32,
}

/// The followed equilibrium's outputs at one set of loads.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// The branch rule's equilibrium.
    pub q: Vec<f64>,
    /// Whether it is stable (false: no stable equilibrium is left on the path).
    pub stable: bool,
    /// Largest real part of its eigenvalues, per tau (`stability_margin` is this over T0); NaN
    /// from a tracker that computes positions only.
    pub margin: f64,
}

/// Every analysis output of one FMU instance: trackers at the simulation's discretisation and,
/// for the error estimates, at the default quadrature of N (if the simulation's differs) and at
/// 2N + 2 (built on first use).
#[derive(Debug, Clone)]
pub struct OutputAnalysis {
    config: SimConfig,
    primary: Tracker,
    coarse: Option<Tracker>,
    fine: Option<Tracker>,
}

impl OutputAnalysis {
    /// The trackers of `config`, none started.
    pub fn new(config: &SimConfig) -> Result<OutputAnalysis, ModelError> {
        Ok(OutputAnalysis { config: *config, primary: Tracker::new(config, config.disc)?, coarse: None, fine: None })
    }

    /// v_cr, its kind and whether it was found, at the field of `loads`.
    pub fn critical(&mut self, loads: &Loads) -> Result<Critical, AnalysisError> {
        self.primary.critical(cache::field_key(loads))
    }

    /// The branch rule's equilibrium at `loads` and its stability margin.
    pub fn equilibrium(&mut self, loads: &Loads) -> Result<Equilibrium, AnalysisError> {
        self.primary.equilibrium(cache::load_key(loads))
    }

    /// How many stable equilibria the branch search finds at `loads`.
    pub fn stable_equilibria(&mut self, loads: &Loads) -> Result<i32, AnalysisError> {
        self.primary.stable_equilibria(cache::load_key(loads))
    }

    /// `dv_cr/dP` and `dv_cr/dalpha` at the field of `loads` (docs/model.md M36).
    pub fn critical_velocity_sensitivity(&mut self, loads: &Loads) -> Result<CriticalSensitivity, AnalysisError> {
        self.primary.critical_velocity_sensitivity(cache::field_key(loads))
    }

    /// The estimated discretisation error of v_cr at the field of `loads` (src/accuracy.rs).
    pub fn critical_velocity_error(&mut self, loads: &Loads) -> Result<f64, AnalysisError> {
        let (coarse, fine) = self.estimators()?;
        accuracy::critical_velocity_error(coarse, fine, cache::field_key(loads))
    }

    /// The estimated discretisation error of the static tip at `loads`, in units of L.
    pub fn tip_error(&mut self, loads: &Loads) -> Result<f64, AnalysisError> {
        let (coarse, fine) = self.estimators()?;
        accuracy::tip_error(coarse, fine, cache::load_key(loads))
    }

    /// The two trackers of the error estimate: N at its default quadrature, and 2N + 2.
    fn estimators(&mut self) -> Result<(&mut Tracker, &mut Tracker), AnalysisError> {
        let n = self.config.disc.modes;
        if self.fine.is_none() {
            let fine = Tracker::new(&self.config, Discretisation::for_modes(crate::accuracy::reference_modes(n)))?;
            self.fine = Some(Tracker { margins: false, ..fine });
        }
        let default = Discretisation::for_modes(n);
        if self.config.disc != default && self.coarse.is_none() {
            self.coarse = Some(Tracker { margins: false, ..Tracker::new(&self.config, default)? });
        }
        let fine = self.fine.as_mut().expect("built above");
        let coarse = match self.coarse.as_mut() {
            Some(c) => c,
            None => &mut self.primary,
        };
        Ok((coarse, fine))
    }

    /// How often each analysis was computed, over all trackers.
    pub fn counts(&self) -> Counts {
        let mut c = self.primary.counts();
        for t in [&self.coarse, &self.fine].into_iter().flatten() {
            c += t.counts();
        }
        c
    }

    /// The counts of the tracker at the simulation's discretisation alone.
    pub fn primary_counts(&self) -> Counts {
        self.primary.counts()
    }

    /// Forget every tracked answer (after a restored state or a jump the master asks to treat
    /// as such): the next requests run the full searches.
    pub fn forget(&mut self) {
        self.primary.forget();
        for t in [&mut self.coarse, &mut self.fine].into_iter().flatten() {
            t.forget();
        }
    }

    /// Why trackers fell back to the full search since the last call.
    pub fn take_notes(&mut self) -> Vec<Note> {
        let mut notes = self.primary.take_notes();
        for t in [&mut self.coarse, &mut self.fine].into_iter().flatten() {
            notes.extend(t.take_notes());
        }
        notes
    }
}
