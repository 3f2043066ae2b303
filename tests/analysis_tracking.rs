//! The analysis outputs' trackers (src/analysis/): each output recomputed only when what it
//! depends on moves (counted, not timed), and every tracked answer equal to a fresh
//! simulation's at the same loads along paths that ramp, sweep through folds and branch points
//! and go back and forth, for S = 1..4 and a four-segment pattern.
//!
//! Tolerances: v_cr within 2e-7 (the path bisects the crossing to 1e-7, the tracker solves the
//! Hopf system to about 1e-10), the stability margin and the tip error within 1e-9, the
//! sensitivities within 1e-6 relative (both refined to 1e-12 at the crossing), the error of
//! v_cr within 1e-6 (two v_cr, each within 1e-7, over 1 - (N/M)^p), integers exactly.

use std::f64::consts::PI;

use magpipe::accuracy;
use magpipe::analysis::cache::{CENSUS_TRUST, FIELD_TRUST};
use magpipe::analysis::OutputAnalysis;
use magpipe::model::{Loads, Params, Pattern, Segment};
use magpipe::simulation::{SimConfig, Simulation};

fn config(s: u32) -> SimConfig {
    SimConfig { params: Params { segments: s, ..Params::PAPER }, ..SimConfig::default() }
}

fn pattern() -> SimConfig {
    let s = |end, strength, angle| Segment { end, strength, angle };
    let params =
        Params::PAPER.with_pattern(Pattern::new(&[s(0.23, 1.0, 0.0), s(0.51, -0.7, 0.3), s(0.74, 1.3, -0.5), s(1.0, -0.4, 1.1)]).unwrap());
    SimConfig { params, ..SimConfig::default() }
}

/// Every analysis output at one point.
#[derive(Debug, Clone, PartialEq)]
struct Outputs {
    critical_velocity: f64,
    instability: i32,
    margin: f64,
    stable_equilibria: i32,
    sensitivity: Option<(f64, f64)>,
    critical_velocity_error: f64,
    tip_error: f64,
}

fn tracked(a: &mut OutputAnalysis, l: &Loads) -> Outputs {
    let c = a.critical(l).unwrap();
    Outputs {
        critical_velocity: c.critical_velocity,
        instability: c.instability,
        margin: a.equilibrium(l).unwrap().margin,
        stable_equilibria: a.stable_equilibria(l).unwrap(),
        sensitivity: a.critical_velocity_sensitivity(l).ok().map(|s| (s.derivatives[0], s.derivatives[1])),
        critical_velocity_error: a.critical_velocity_error(l).unwrap(),
        tip_error: a.tip_error(l).unwrap(),
    }
}

fn fresh(config: &SimConfig, l: &Loads) -> Outputs {
    let mut sim = Simulation::new(*config).unwrap();
    sim.set_loads(l.v, l.p, l.alpha, false).unwrap();
    let a = sim.analysis().unwrap();
    let (_, e) = accuracy::error_estimate(config, l).unwrap();
    Outputs {
        critical_velocity: a.critical_velocity,
        instability: a.instability.code(),
        margin: a.stability_margin,
        stable_equilibria: sim.stable_equilibria().unwrap(),
        sensitivity: sim.critical_velocity_sensitivity().ok().map(|s| (s.derivatives[0], s.derivatives[1])),
        critical_velocity_error: e.critical_velocity,
        tip_error: e.tip,
    }
}

/// The differences beyond the tolerances of the module's header, if any.
fn differences(t: &Outputs, f: &Outputs) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |name: &str, a: f64, b: f64, tol: f64| {
        if !((a - b).abs() <= tol || (a.is_nan() && b.is_nan())) {
            out.push(format!("{name}: tracked {a:e}, fresh {b:e}"));
        }
    };
    check("critical_velocity", t.critical_velocity, f.critical_velocity, 2e-7);
    check("stability_margin", t.margin, f.margin, 1e-9);
    check("critical_velocity_error", t.critical_velocity_error, f.critical_velocity_error, 1e-6);
    check("tip_error", t.tip_error, f.tip_error, 1e-9);
    match (t.sensitivity, f.sensitivity) {
        (Some(a), Some(b)) => {
            check("dvcr_dP", a.0, b.0, 1e-6 * b.0.abs().max(1e-3));
            check("dvcr_dalpha", a.1, b.1, 1e-6 * b.1.abs().max(1e-3));
        }
        (None, None) => {}
        (a, b) => out.push(format!("sensitivity: tracked {a:?}, fresh {b:?}")),
    }
    if t.instability != f.instability {
        out.push(format!("instability: tracked {}, fresh {}", t.instability, f.instability));
    }
    if t.stable_equilibria != f.stable_equilibria {
        out.push(format!("stable_equilibria: tracked {}, fresh {}", t.stable_equilibria, f.stable_equilibria));
    }
    out
}

/// How many times a search anchored at `points[0]` is run again along `points` when it is
/// re-anchored at the first point outside `trust` (in the loads `key` picks).
fn anchors(points: &[Loads], contains: impl Fn(&Loads, &Loads) -> bool) -> u64 {
    let mut anchor = points[0];
    let mut count = 1;
    for l in &points[1..] {
        if !contains(&anchor, l) {
            anchor = *l;
            count += 1;
        }
    }
    count
}

fn key(l: &Loads) -> (f64, f64, f64) {
    (l.v, l.p, l.alpha)
}

#[test]
fn a_flow_ramp_computes_the_field_outputs_once() {
    // The demo's ramp: P = 10, alpha = pi/3, v 0 -> 10 (past v_cr = 7.3) in 1001 points.
    let config = config(1);
    let points: Vec<Loads> = (0..=1000).map(|k| Loads::steady(k as f64 * 0.01, 10.0, PI / 3.0)).collect();
    let mut a = OutputAnalysis::new(&config).unwrap();
    for l in &points {
        tracked(&mut a, l);
    }
    let primary = a.primary_counts();
    let all = a.counts();
    eprintln!("primary {primary:?}\nall {all:?}");
    // v_cr, instability, dvcr and the error of v_cr depend on the field only: one path at N and
    // one at 2N + 2, one sensitivity, nothing tracked.
    assert_eq!((primary.full_paths, all.full_paths, all.tracked_crossings), (1, 2, 0));
    assert_eq!(all.sensitivities, 1);
    // The margin and the tip error follow v: the equilibrium at N and at 2N + 2 at every point,
    // solved on the path at the first point (v = 0) and carried by Newton at every other (no
    // point of the grid is within 1e-6 of v_cr).
    assert_eq!(primary.fresh_equilibria + primary.tracked_equilibria, 1001);
    assert_eq!((primary.fresh_equilibria, all.fresh_equilibria), (1, 2), "{all:?}");
    // The census: searched exactly where the loads leave its trust region.
    let expected = anchors(&points, |a, b| CENSUS_TRUST.contains(key(a), key(b)));
    assert_eq!(primary.full_censuses, expected);
    assert_eq!(primary.full_censuses + primary.tracked_censuses, 1001);
    assert_eq!(all.fallbacks, 0, "{:?}", a.take_notes());
}

#[test]
fn a_field_sweep_tracks_the_crossing() {
    // v = 3, alpha = 2, P 0 -> 12 in 601 points.
    let config = config(1);
    let points: Vec<Loads> = (0..=600).map(|k| Loads::steady(3.0, k as f64 * 0.02, 2.0)).collect();
    let mut a = OutputAnalysis::new(&config).unwrap();
    for l in &points {
        a.critical(l).unwrap();
        a.equilibrium(l).unwrap();
    }
    let c = a.primary_counts();
    eprintln!("{c:?}");
    let expected = anchors(&points, |a, b| FIELD_TRUST.contains(key(a), key(b)));
    assert_eq!(c.full_paths, expected);
    assert_eq!(c.tracked_crossings, 601 - expected);
    assert_eq!(c.fallbacks, 0, "{:?}", a.take_notes());
    assert!(c.tracked_equilibria >= 600 - 1, "{c:?}");
}

/// A small deterministic generator (xorshift) for the random paths.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A random path of `count` points from `start`: ramps of 5-30 points in a random direction
/// (steps up to 0.08 in v, 0.15 in P, 0.03 rad in alpha), now and then a jump, kept in
/// v in [0.5, 9], P in [0, 18].
fn random_path(rng: &mut Rng, start: Loads, count: usize) -> Vec<Loads> {
    let mut out = vec![start];
    let mut l = start;
    while out.len() < count {
        let len = rng.between(5.0, 30.0) as usize;
        let jump = rng.next() < 0.1;
        let d = if jump {
            (rng.between(-1.5, 1.5), rng.between(-3.0, 3.0), rng.between(-0.5, 0.5))
        } else {
            (rng.between(-0.08, 0.08), rng.between(-0.15, 0.15), rng.between(-0.03, 0.03))
        };
        for _ in 0..if jump { 1 } else { len } {
            l = Loads::steady((l.v + d.0).clamp(0.5, 9.0), (l.p + d.1).clamp(0.0, 18.0), l.alpha + d.2);
            out.push(l);
        }
    }
    out.truncate(count);
    out
}

#[test]
fn tracked_outputs_equal_a_fresh_simulation_at_1000_points() {
    let sweep = |n: usize, f: &dyn Fn(f64) -> Loads| -> Vec<Loads> { (0..n).map(|k| f(k as f64 / (n - 1) as f64)).collect() };
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let mut scenes: Vec<(&str, SimConfig, Vec<Loads>)> = vec![
        // Through v_cr and back.
        ("flow ramp S = 1", config(1), sweep(100, &|s| Loads::steady(10.0 * (1.0 - (2.0 * s - 1.0).abs()), 10.0, PI / 3.0))),
        // The field sweep of the benchmark.
        ("field sweep S = 1", config(1), sweep(100, &|s| Loads::steady(3.0, 12.0 * s, 2.0))),
        // Back and forth through the bistable window of S = 1 at P = 15, v = 1: the fold of the
        // eta1 > 0 branch at alpha = 3.8505, and its mirror image at 2 pi - 3.8505.
        ("hysteresis S = 1", config(1), sweep(150, &|s| Loads::steady(1.0, 15.0, 2.3 + 1.7 * (1.0 - (2.0 * s - 1.0).abs())))),
        // Near-symmetric fields: alpha through pi at P = 12 (the buckled branches' branch point).
        ("through pi S = 1", config(1), sweep(100, &|s| Loads::steady(2.0, 12.0, PI - 0.2 + 0.4 * s))),
    ];
    for (name, c, start, count) in [
        ("random S = 2", config(2), Loads::steady(3.0, 8.0, 1.0), 130),
        ("random S = 3", config(3), Loads::steady(2.0, 10.0, 0.8), 130),
        ("random S = 4", config(4), Loads::steady(2.0, 10.0, PI / 3.0), 130),
        ("random pattern", pattern(), Loads::steady(3.0, 6.0, 0.5), 160),
    ] {
        scenes.push((name, c, random_path(&mut rng, start, count)));
    }
    let total: usize = scenes.iter().map(|s| s.2.len()).sum();
    assert_eq!(total, 1000);
    let mut failures = Vec::new();
    for (name, config, points) in &scenes {
        let mut a = OutputAnalysis::new(config).unwrap();
        for l in points {
            let t = tracked(&mut a, l);
            let f = fresh(config, l);
            let d = differences(&t, &f);
            if !d.is_empty() {
                failures.push(format!("{name} at v = {}, P = {}, alpha = {}: {}", l.v, l.p, l.alpha, d.join("; ")));
            }
        }
        eprintln!("{name}: {:?}", a.counts());
    }
    assert!(failures.is_empty(), "{} of {total} points differ:\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn a_stable_equilibrium_born_away_from_the_tracked_ones_is_found() {
    // S = 1, P = 15, v = 1, alpha swept down from 4.0: the eta1 > 0 branch is born at its fold
    // alpha_f = 3.8505, away from the followed (eta1 < 0) equilibrium. First sweep: a birth never
    // seen, found by the search that runs every CENSUS_TRUST.alpha; second sweep after going back
    // up past the fold: found at the first point past it (the ghost).
    let config = config(1);
    let mut a = OutputAnalysis::new(&config).unwrap();
    let count = |a: &mut OutputAnalysis, alpha: f64| a.stable_equilibria(&Loads::steady(1.0, 15.0, alpha)).unwrap();
    let fresh_count = |alpha: f64| fresh(&config, &Loads::steady(1.0, 15.0, alpha)).stable_equilibria;
    let step = 0.002;
    let down: Vec<f64> = (0..=200).map(|k| 4.0 - step * k as f64).collect();
    let mut first_birth = None;
    for &alpha in &down {
        if count(&mut a, alpha) == 2 && first_birth.is_none() {
            first_birth = Some(alpha);
        }
    }
    let born = first_birth.expect("the second stable equilibrium is found");
    let fresh_birth = *down.iter().find(|&&al| fresh_count(al) == 2).expect("fresh finds it");
    assert!(fresh_birth - born <= CENSUS_TRUST.alpha + step, "found at {born}, born at {fresh_birth}");
    // Up past the fold again (the branch is lost there), then down once more.
    for &alpha in down.iter().rev() {
        count(&mut a, alpha);
    }
    let mut second = None;
    for &alpha in &down {
        if count(&mut a, alpha) == 2 && second.is_none() {
            second = Some(alpha);
        }
    }
    assert_eq!(second, Some(fresh_birth), "the ghost of the lost branch finds it at the first point past the fold");
}

/// Every analysis output at one point, with an output that cannot be computed as NaN (reals) or
/// -1 (integers), the FMU's unknown values; `unknown` names them.
fn tracked_or_unknown(a: &mut OutputAnalysis, l: &Loads) -> (Outputs, Vec<&'static str>) {
    let mut unknown = Vec::new();
    let mut real = |name, r: Result<f64, magpipe::analysis::AnalysisError>| {
        r.unwrap_or_else(|_| {
            unknown.push(name);
            f64::NAN
        })
    };
    let (critical_velocity, instability) = match a.critical(l) {
        Ok(c) => (c.critical_velocity, c.instability),
        Err(_) => (f64::NAN, -1),
    };
    let margin = real("stability_margin", a.equilibrium(l).map(|e| e.margin));
    let critical_velocity_error = real("critical_velocity_error", a.critical_velocity_error(l));
    let tip_error = real("tip_error", a.tip_error(l));
    let stable_equilibria = a.stable_equilibria(l).unwrap_or(-1);
    if instability < 0 {
        unknown.push("critical_velocity");
    }
    if stable_equilibria < 0 {
        unknown.push("stable_equilibria");
    }
    let sensitivity = a.critical_velocity_sensitivity(l).ok().map(|s| (s.derivatives[0], s.derivatives[1]));
    (Outputs { critical_velocity, instability, margin, stable_equilibria, sensitivity, critical_velocity_error, tip_error }, unknown)
}

/// [`fresh`] with the unknown values of [`tracked_or_unknown`].
fn fresh_or_unknown(config: &SimConfig, l: &Loads) -> (Outputs, Vec<&'static str>) {
    let mut unknown = Vec::new();
    let mut sim = Simulation::new(*config).unwrap();
    sim.set_loads(l.v, l.p, l.alpha, false).unwrap();
    let (critical_velocity, instability, margin) = match sim.analysis() {
        Ok(a) => (a.critical_velocity, a.instability.code(), a.stability_margin),
        Err(_) => {
            unknown.extend(["critical_velocity", "stability_margin"]);
            (f64::NAN, -1, f64::NAN)
        }
    };
    let (critical_velocity_error, tip_error) = match accuracy::error_estimate(config, l) {
        Ok((_, e)) => (e.critical_velocity, e.tip),
        Err(_) => {
            unknown.extend(["critical_velocity_error", "tip_error"]);
            (f64::NAN, f64::NAN)
        }
    };
    let stable_equilibria = sim.stable_equilibria().unwrap_or(-1);
    if stable_equilibria < 0 {
        unknown.push("stable_equilibria");
    }
    let sensitivity = sim.critical_velocity_sensitivity().ok().map(|s| (s.derivatives[0], s.derivatives[1]));
    (Outputs { critical_velocity, instability, margin, stable_equilibria, sensitivity, critical_velocity_error, tip_error }, unknown)
}

/// Strong fields, up to the validated |P| <= 100 (src/fmu/plausibility.rs, VALIDATED_P): a field
/// sweep P 20 -> 100 and back in steps of 1 at v = 3, alpha = 2, an alpha sweep through a full
/// turn in 5-degree steps at P = 60, v = 2, and two sweeps in steps the trackers carry (P 40 -> 46
/// by 0.1; alpha 2.9 -> 3.4 rad by 0.02 at P = 60), for S = 1..4, every output of the tracker
/// against a fresh instance with the tolerances of the module's header (`stable_equilibria` is
/// unknown on both sides beyond |P| = 20, where the branch search is not complete). About 11 min,
/// so run by `cargo xtask test` in CI and with MAGPIPE_LONG_TESTS=1: `cargo test --release --test
/// analysis_tracking -- --ignored`.
#[test]
#[ignore = "11 min: run by cargo xtask test in CI or with MAGPIPE_LONG_TESTS=1"]
fn tracked_outputs_equal_a_fresh_simulation_at_strong_fields() {
    let sweep = |n: usize, f: &dyn Fn(f64) -> Loads| -> Vec<Loads> { (0..n).map(|k| f(k as f64 / (n - 1) as f64)).collect() };
    let mut failures = Vec::new();
    let mut total = 0;
    for s in 1..=4u32 {
        let scenes = [
            ("field sweep", sweep(161, &|x| Loads::steady(3.0, 20.0 + 80.0 * (1.0 - (2.0 * x - 1.0).abs()), 2.0))),
            ("alpha sweep", sweep(73, &|x| Loads::steady(2.0, 60.0, 2.0 * PI * x))),
            // Steps inside the trust regions, so that the trackers carry their answers.
            ("fine field sweep", sweep(61, &|x| Loads::steady(3.0, 40.0 + 6.0 * x, 2.0))),
            ("fine alpha sweep", sweep(26, &|x| Loads::steady(2.0, 60.0, 2.9 + 0.5 * x))),
        ];
        for (name, points) in scenes {
            let config = config(s);
            let mut a = OutputAnalysis::new(&config).unwrap();
            let mut unknowns = 0;
            for l in &points {
                total += 1;
                let (t, tu) = tracked_or_unknown(&mut a, l);
                let (f, fu) = fresh_or_unknown(&config, l);
                let (mut tu, mut fu) = (tu, fu);
                tu.sort_unstable();
                fu.sort_unstable();
                let mut d = differences(&t, &f);
                unknowns += tu.len();
                if tu != fu {
                    d.push(format!("unknown: tracked {tu:?}, fresh {fu:?}"));
                }
                if !d.is_empty() {
                    failures.push(format!("{name} S = {s} at v = {}, P = {}, alpha = {}: {}", l.v, l.p, l.alpha, d.join("; ")));
                }
            }
            eprintln!("{name} S = {s}: {unknowns} unknown outputs, {:?}", a.counts());
        }
    }
    assert!(failures.is_empty(), "{} of {total} points differ:\n{}", failures.len(), failures.join("\n"));
}
