//! The census of equilibria: every equilibrium the branch search finds at the current loads
//! (`stable_equilibria` counts the stable ones), carried from the last loads by Newton's method
//! on each member.
//!
//! Tracking cannot see an equilibrium born away from the tracked ones (a saddle-node pair
//! appearing elsewhere), so the full search ([`crate::model::Model::equilibria`]) runs again
//! whenever the loads are more than [`CENSUS_TRUST`] from the last search, and whenever a
//! member is lost (Newton fails), two merge, one changes its stability or its sign of
//! `det K_q` (it nears a fold or branch point), or the followed equilibrium is not a member.
//! A member that a search no longer finds (it met a fold) stays as a ghost at the loads where
//! it was last seen: while the loads are near there, Newton from the ghost is tried at every
//! point, and a root it reaches that is not a member (the fold crossed back, the pair born
//! again) starts the full search at once. That catches every birth at a fold the census has
//! seen before (hysteresis loops); a birth never seen is found by the search that runs at least
//! every [`CENSUS_TRUST`]. Beyond [`crate::model::branches::SEARCH_VERIFIED_P`] there is no count (the search itself
//! is not complete there).

use super::cache::{LoadKey, CENSUS_TRUST};
use super::{AnalysisError, Tracker};
use crate::model::branches::check_countable;
use crate::model::statics::NewtonOptions;
use crate::model::Loads;

/// Two equilibria closer than this (max-norm, rad) are one (the branch search's own test).
const SAME_ROOT: f64 = 1e-7;

/// A member of the last search with no member of the new one within this (max-norm, rad) was
/// lost between the two.
const GHOST_MATCH: f64 = 0.05;

/// One member of the census.
#[derive(Debug, Clone)]
struct Member {
    q: Vec<f64>,
    stable: bool,
    det_positive: bool,
}

/// The equilibria found at one set of loads.
#[derive(Debug, Clone)]
pub(super) struct Census {
    key: LoadKey,
    /// The loads of the last full search.
    anchor: LoadKey,
    members: Vec<Member>,
    stable: i32,
    /// Members lost at a search: where they were last seen (q, loads).
    ghosts: Vec<(Vec<f64>, LoadKey)>,
}

/// Ghosts are watched within this many trust distances of where they were last seen.
const GHOST_REACH: f64 = 4.0;

/// The mirror image of a member is watched when Newton's first step from it is at most this
/// (max-norm, rad).
const MIRROR_REACH: f64 = 1.0;

/// Newton iterations from a member's mirror image (a root born there is near it).
const MIRROR_ITERATIONS: usize = 8;

/// The most ghosts kept (the newest).
const MAX_GHOSTS: usize = 8;

impl Tracker {
    /// How many stable equilibria the branch search finds at `key`.
    pub(super) fn stable_equilibria(&mut self, key: LoadKey) -> Result<i32, AnalysisError> {
        check_countable(key.1)?;
        let eq = self.equilibrium(key)?;
        let followed = Member { q: eq.q, stable: eq.stable, det_positive: true };
        if let Some(c) = self.census.as_ref().filter(|c| c.key == key) {
            return Ok(c.stable);
        }
        let prev = self.census.take();
        let tracked = match &prev {
            Some(prev) if CENSUS_TRUST.contains(prev.anchor, key) => match self.track_census(prev, key, &followed) {
                Ok(next) => Some(next),
                Err(why) => {
                    self.fell_back(super::Tracked::Census, key, why);
                    None
                }
            },
            _ => None,
        };
        let next = match tracked {
            Some(c) => {
                self.counts.tracked_censuses += 1;
                c
            }
            None => {
                self.counts.full_censuses += 1;
                let loads = Loads::steady(key.0, key.1, key.2);
                let found = self.model.equilibria(&loads, std::slice::from_ref(&followed.q))?;
                let mut members = Vec::with_capacity(found.len());
                for (q, stable) in found {
                    let n = q.len();
                    let mut kq = nalgebra::DMatrix::zeros(n, n);
                    self.model.static_residual(&q, &loads, Some(&mut kq))?;
                    members.push(Member { q, stable, det_positive: kq.lu().determinant() > 0.0 });
                }
                let stable = members.iter().filter(|m| m.stable).count() as i32;
                let mut ghosts = Vec::new();
                if let Some(prev) = prev {
                    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < GHOST_MATCH);
                    for m in &prev.members {
                        if !members.iter().any(|n| near(&n.q, &m.q)) {
                            ghosts.push((m.q.clone(), prev.key));
                        }
                    }
                    ghosts.extend(
                        prev.ghosts
                            .into_iter()
                            .filter(|(q, at)| CENSUS_TRUST.distance(*at, key) <= GHOST_REACH && !members.iter().any(|n| near(&n.q, q))),
                    );
                    ghosts.truncate(MAX_GHOSTS);
                }
                Census { key, anchor: key, members, stable, ghosts }
            }
        };
        let stable = next.stable;
        self.census = Some(next);
        Ok(stable)
    }

    /// The census at `key` carried from `prev`, or why it cannot be.
    fn track_census(&mut self, prev: &Census, key: LoadKey, followed: &Member) -> Result<Census, &'static str> {
        let loads = Loads::steady(key.0, key.1, key.2);
        let mut members: Vec<Member> = Vec::with_capacity(prev.members.len());
        for m in &prev.members {
            let sol = self.model.newton_static(&loads, &m.q, NewtonOptions::default()).map_err(|_| "a member was lost (Newton failed)")?;
            if (sol.stiffness.clone().lu().determinant() > 0.0) != m.det_positive {
                return Err("det K_q of a member changed sign (a fold or branch point)");
            }
            // A change of stability through a complex pair (det K_q keeps its sign) creates no
            // equilibrium: the member is counted with its new stability (the followed
            // equilibrium's, if it is that one).
            let stable = if sol.q.iter().zip(&followed.q).all(|(x, y)| (x - y).abs() < SAME_ROOT) {
                followed.stable
            } else {
                self.model.is_stable(&sol.q, &loads).map_err(|_| "no eigenvalues at a member")?
            };
            let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 10.0 * SAME_ROOT);
            if members.iter().any(|o| same(&o.q, &sol.q)) {
                return Err("two members merged");
            }
            members.push(Member { q: sol.q, stable, det_positive: m.det_positive });
        }
        if !members.iter().any(|m| m.q.iter().zip(&followed.q).all(|(x, y)| (x - y).abs() < SAME_ROOT)) {
            return Err("the followed equilibrium is not a member");
        }
        let ghosts: Vec<_> = prev.ghosts.iter().filter(|(_, at)| CENSUS_TRUST.distance(*at, key) <= GHOST_REACH).cloned().collect();
        // The branch search seeds the mirror image of every root (near-symmetric fields have
        // mirror pairs, one of which may be born while the other is tracked): a short Newton run
        // from each stable member's mirror image watches for such a birth.
        // (Only where the first Newton step from the mirror image is short: a root born at the
        // mirror image is close to it.)
        let mut mirrors: Vec<Vec<f64>> = Vec::new();
        for m in members.iter().filter(|m| m.stable) {
            let mirror: Vec<f64> = m.q.iter().map(|x| -x).collect();
            let n = mirror.len();
            let mut kq = nalgebra::DMatrix::zeros(n, n);
            let Ok(k) = self.model.static_residual(&mirror, &loads, Some(&mut kq)) else { continue };
            if kq.lu().solve(&k).is_some_and(|step| step.amax() <= MIRROR_REACH) {
                mirrors.push(mirror);
            }
        }
        let short = NewtonOptions { max_iterations: MIRROR_ITERATIONS, ..NewtonOptions::default() };
        for (q, opts) in ghosts.iter().map(|(q, _)| (q, NewtonOptions::default())).chain(mirrors.iter().map(|q| (q, short))) {
            if let Ok(sol) = self.model.newton_static(&loads, q, opts) {
                if !members.iter().any(|m| m.q.iter().zip(&sol.q).all(|(x, y)| (x - y).abs() < 10.0 * SAME_ROOT)) {
                    return Err("Newton from a lost member or a mirror image found a root that is not a member");
                }
            }
        }
        let stable = members.iter().filter(|m| m.stable).count() as i32;
        Ok(Census { key, anchor: prev.anchor, members, stable, ghosts })
    }
}
