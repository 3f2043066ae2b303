"""A worked co-design through MagPipe.fmu (FMPy + SciPy): the magnetisation of the pipe chosen
together with the field, and with a feedback controller (docs/codesign.md).

(a) Critical flow speed. A four-segment magnetisation (three free interior segment ends, four
    signed strengths in [-1, 1] of the remanence, four directions from the tangent) and the
    field Ba in [0, 20 mT] that maximise `critical_velocity` (the branch rule: the field applied
    at rest, then the flow raised). The field direction alpha = 0 is no loss of generality
    (turning every segment's direction by phi is turning the field by -phi, docs/model.md M3).
    Against the paper's S = 1..4 alternating patterns, each with its best Ba in the same budget
    and its best alpha. Two methods: multi-start SLSQP with central-difference gradients (the
    FMU's dvcr_dBa / dvcr_dalpha outputs for the field when it has them), and differential
    evolution (gradient-free) as the check.

(b) Holding the tip with the least field. At v = 4 the tip starts straight at rest and must
    reach eta1 = 0.15 within 2.5 s (+-0.005) and stay there to t = 10 s under the LQI + Kalman
    controller of examples/control_tracking.py (designed on the FMU's own linearisation at the
    target). Field energy = integral of Ba^2 dt. Baseline: the paper's S = 1 pipe with the
    controller alone tuned (set-point field direction and LQI weights). Co-design: the
    magnetisation (four segments), the set point and the weights together.

    python examples/codesign.py [--fmu target/fmu/MagPipe.fmu] [--quick] [--out-dir docs]

writes docs/codesign.json (every number), docs/codesign_pattern.png, docs/codesign_gain.png.
--quick (a smoke run for the test: fewer starts and evaluations) writes to --out-dir only.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys
import time

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, brentq, differential_evolution, minimize

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import control_tracking as ct  # noqa: E402
import magpipe_linear as ml  # noqa: E402
from magpipe_fmu import ROOT, Pipe, default_fmu  # noqa: E402

SEGMENTS = 4
MIN_SEGMENT = 0.02  # shortest segment, in units of L
BA_BUDGET = 0.020  # T: the field budget of (a), |Ba| <= 20 mT (P <= 4.83 for the default pipe)
V_SCAN_END = 30.0  # critical_velocity reports this (instability = 0) when stable up to it

# Central-difference steps (the v_cr bisection tolerance is 1e-7 in v).
STEP = dict(end=1e-3, strength=1e-3, angle=1e-3, Ba=1e-5, alpha=1e-4)


def flow_speed(v: float, pipe: Pipe) -> float:
    """The water speed U in m/s of a dimensionless flow v (eq. 20: v = sqrt(M/EI) U L), from the
    FMU's scales: U / v = 1 / (L sqrt(M/EI)) = L / (T0 sqrt(beta)) (docs/fmu.md: 1.3107 m/s)."""
    L, T0, beta = (pipe.start[k] for k in ("L", "T0", "beta"))
    return v * L / (T0 * math.sqrt(beta))


# ----- magnetisation patterns --------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Pattern:
    """A piecewise-constant magnetisation (docs/model.md M3): segment k ends at ends[k] (units
    of L, the last 1), strength strengths[k] relative to B^r, direction angles[k] (rad) from
    the tangent."""

    ends: tuple
    strengths: tuple
    angles: tuple

    def start_values(self) -> dict:
        """The FMU's magnetisation parameters for this pattern."""
        values = {"magnetisation_segments": len(self.ends)}
        for k, (e, m, phi) in enumerate(zip(self.ends, self.strengths, self.angles), start=1):
            values.update({f"segment_end[{k}]": float(e), f"magnetisation[{k}]": float(m), f"magnetisation_angle[{k}]": float(phi)})
        return values

    @staticmethod
    def alternating(S: int) -> "Pattern":
        """The paper's S equal segments alternately magnetised along the tangent (+1, -1, ...)."""
        return Pattern(tuple((r + 1) / S for r in range(S)), tuple(1.0 if r % 2 == 0 else -1.0 for r in range(S)), (0.0,) * S)

    def vector(self) -> np.ndarray:
        """(interior ends, strengths, angles): the decision variables of a pattern."""
        return np.concatenate([self.ends[:-1], self.strengths, self.angles])

    @staticmethod
    def from_vector(x, n: int = SEGMENTS) -> "Pattern":
        x = np.asarray(x, dtype=float)
        return Pattern(tuple(x[: n - 1]) + (1.0,), tuple(x[n - 1 : 2 * n - 1]), tuple(x[2 * n - 1 : 3 * n - 1]))

    def as_dict(self) -> dict:
        return {"ends": list(self.ends), "strengths": list(self.strengths), "angles": list(self.angles)}

    @staticmethod
    def from_dict(d: dict) -> "Pattern":
        return Pattern(tuple(d["ends"]), tuple(d["strengths"]), tuple(d["angles"]))


PATTERN_VARIABLES = 3 * SEGMENTS - 1
PATTERN_STEPS = np.array([STEP["end"]] * (SEGMENTS - 1) + [STEP["strength"]] * SEGMENTS + [STEP["angle"]] * SEGMENTS)


def pattern_bounds():
    """Bounds of (interior ends, strengths, angles): directions in [-pi/2, pi/2] with signed
    strengths cover every direction once."""
    lo = [MIN_SEGMENT] * (SEGMENTS - 1) + [-1.0] * SEGMENTS + [-math.pi / 2] * SEGMENTS
    hi = [1 - MIN_SEGMENT] * (SEGMENTS - 1) + [1.0] * SEGMENTS + [math.pi / 2] * SEGMENTS
    return lo, hi


def end_constraint(n_extra: int) -> LinearConstraint:
    """Segments at least MIN_SEGMENT long: e[k+1] - e[k] >= MIN_SEGMENT (the first and last by
    the bounds); n_extra decision variables follow the pattern's."""
    rows = []
    for k in range(SEGMENTS - 2):
        r = np.zeros(PATTERN_VARIABLES + n_extra)
        r[k], r[k + 1] = -1.0, 1.0
        rows.append(r)
    return LinearConstraint(np.array(rows), MIN_SEGMENT, np.inf)


def sorted_pattern(x) -> Pattern:
    """The pattern of an unordered vector (differential evolution): the ends sorted and spread
    to the shortest segment."""
    x = np.array(x, dtype=float)
    ends = np.sort(x[: SEGMENTS - 1])
    for k in range(1, SEGMENTS - 1):
        ends[k] = max(ends[k], ends[k - 1] + MIN_SEGMENT)
    ends = np.minimum(ends, 1 - MIN_SEGMENT * (SEGMENTS - 1 - np.arange(SEGMENTS - 1)))
    x[: SEGMENTS - 1] = ends
    return Pattern.from_vector(x)


# ----- the FMU as an evaluator -------------------------------------------------------------


class Evaluator:
    """One FMU instance answering the design's queries; counts FMU evaluations (one analysis of
    new parameters or inputs each)."""

    def __init__(self, fmu: str | None = None):
        self.fmu = fmu or default_fmu()
        self.pipe = Pipe(self.fmu, name="codesign")
        self.has_field_derivatives = self.pipe.has("dvcr_dBa") and self.pipe.has("dvcr_dalpha")
        self.evaluations = 0
        self._start = None

    def _parameters(self, start: dict):
        if start != self._start:
            self.pipe.reinitialise(**start)
            self._start = dict(start)

    def critical(self, start: dict, Ba: float, alpha: float = 0.0) -> dict:
        """critical_velocity and instability (0: stable up to the end of the scan, v = 30, the
        cap) of the pipe with parameters `start` in the field (Ba, alpha); with the FMU's
        derivatives of critical_velocity when it has them."""
        self._parameters(start)
        self.pipe.set(Ba=Ba, alpha=alpha)
        self.evaluations += 1
        out = {"vcr": self.pipe.get1("critical_velocity"), "instability": self.pipe.get_integer("instability")[0]}
        if self.has_field_derivatives:
            out["dvcr_dBa"], out["dvcr_dalpha"] = self.pipe.get("dvcr_dBa", "dvcr_dalpha")
        return out

    def equilibrium(self, start: dict, v: float, Ba: float, alpha: float) -> dict:
        """The branch rule's static equilibrium (initial_state = 1): tip eta1, stability margin
        (1/tau), number of stable equilibria."""
        self.pipe.reinitialise(initial_state=1, v=v, Ba=Ba, alpha=alpha, **start)
        self._start = None
        self.evaluations += 1
        eta1, margin = self.pipe.get("eta1", "stability_margin")
        return {"eta1": eta1, "margin": margin * self.pipe.T0, "stable_equilibria": self.pipe.get_integer("stable_equilibria")[0]}


# ----- (a) the critical flow speed ---------------------------------------------------------


class CriticalDesign:
    """max critical_velocity over x = (pattern variables, Ba) at alpha = 0."""

    def __init__(self, ev: Evaluator, budget: float = BA_BUDGET, extra=None):
        self.ev = ev
        self.budget = budget
        self.extra = extra or {}  # more start values (N, say)
        self.capped = False  # a stable-to-the-cap evaluation was seen
        self.cache = {}

    def vcr(self, x) -> float:
        key = tuple(np.round(x, 14))
        if key not in self.cache:
            out = self.ev.critical({**Pattern.from_vector(x[:-1]).start_values(), **self.extra}, float(x[-1]))
            self.capped |= out["instability"] == 0
            self.cache[key] = out
        return self.cache[key]["vcr"]

    def gradient(self, x) -> np.ndarray:
        """Central differences of critical_velocity in the pattern variables; in Ba the FMU's
        dvcr_dBa when it has it, else a central difference too."""
        x = np.asarray(x, dtype=float)
        g = np.zeros_like(x)
        steps = np.append(PATTERN_STEPS, STEP["Ba"])
        n = len(x) if not self.ev.has_field_derivatives else len(x) - 1
        for i in range(n):
            xp, xm = x.copy(), x.copy()
            xp[i] += steps[i]
            xm[i] -= steps[i]
            g[i] = (self.vcr(xp) - self.vcr(xm)) / (2 * steps[i])
        if self.ev.has_field_derivatives:
            self.vcr(x)
            g[-1] = self.cache[tuple(np.round(x, 14))]["dvcr_dBa"]
        return g

    def bounds(self):
        lo, hi = pattern_bounds()
        return Bounds(lo + [0.0], hi + [self.budget])

    def slsqp(self, x0, maxiter: int = 60):
        r = minimize(
            lambda x: -self.vcr(x),
            x0,
            jac=lambda x: -self.gradient(x),
            method="SLSQP",
            bounds=self.bounds(),
            constraints=[end_constraint(1)],
            options=dict(maxiter=maxiter, ftol=1e-10),
        )
        return np.clip(r.x, self.bounds().lb, self.bounds().ub), r

    def evolution(self, maxiter: int, popsize: int, seed: int):
        """Differential evolution over unordered ends (sorted into a pattern), no gradients."""
        lo, hi = pattern_bounds()

        def f(x):
            p = sorted_pattern(x[:-1])
            return -self.vcr(np.append(p.vector(), x[-1]))

        r = differential_evolution(f, list(zip(lo + [0.0], hi + [self.budget])), maxiter=maxiter, popsize=popsize, seed=seed, polish=False, tol=1e-10)
        return np.append(sorted_pattern(r.x[:-1]).vector(), r.x[-1]), r


def start_points(rng, n_random: int):
    """The paper's S = 1..4 written as four segments, then random patterns; all at the budget."""
    starts = [
        Pattern((0.25, 0.5, 0.75, 1.0), (1.0,) * 4, (0.0,) * 4),
        Pattern((0.25, 0.5, 0.75, 1.0), (1.0, 1.0, -1.0, -1.0), (0.0,) * 4),
        Pattern((1 / 3, 0.5, 2 / 3, 1.0), (1.0, -1.0, -1.0, 1.0), (0.0,) * 4),
        Pattern((0.25, 0.5, 0.75, 1.0), (1.0, -1.0, 1.0, -1.0), (0.0,) * 4),
    ]
    lo, hi = pattern_bounds()
    while len(starts) < 4 + n_random:
        x = rng.uniform(lo, hi)
        starts.append(sorted_pattern(x))
    return [np.append(p.vector(), BA_BUDGET) for p in starts]


def paper_baseline(ev: Evaluator, S: int, budget: float = BA_BUDGET, n_ba: int = 11, n_alpha: int = 73, from_point=None, extra=None) -> dict:
    """The best (Ba, alpha) of the paper's S alternating segments (the FMU's S parameter): a
    grid (or from_point = (Ba, alpha)), then SLSQP from its best point (gradients: the FMU's
    dvcr_dBa, dvcr_dalpha if present, else central differences); `extra` start values (N, say)."""
    start = {"S": S, **(extra or {})}
    n0 = ev.evaluations
    cache = {}

    def crit(z):
        key = (round(float(z[0]), 15), round(float(z[1]), 15))
        if key not in cache:
            cache[key] = ev.critical(start, float(z[0]), float(z[1]))
        return cache[key]

    if from_point is None:
        grid = [(crit((b, a))["vcr"], b, a) for b in np.linspace(0.0, budget, n_ba) for a in np.linspace(-math.pi, math.pi, n_alpha)]
    else:
        grid = [(crit(from_point)["vcr"], *from_point)]
    v0, b0, a0 = max(grid)

    def grad(z):
        if ev.has_field_derivatives:
            c = crit(z)
            return -np.array([c["dvcr_dBa"], c["dvcr_dalpha"]])
        g = []
        for i, h in enumerate((STEP["Ba"], STEP["alpha"])):
            zp, zm = np.array(z, dtype=float), np.array(z, dtype=float)
            zp[i] += h
            zm[i] -= h
            g.append(-(crit(zp)["vcr"] - crit(zm)["vcr"]) / (2 * h))
        return np.array(g)

    step_a = 2 * math.pi / (n_alpha - 1)
    r = minimize(lambda z: -crit(z)["vcr"], [b0, a0], jac=grad, method="SLSQP", bounds=[(0.0, budget), (a0 - step_a, a0 + step_a)], options=dict(ftol=1e-12, maxiter=50))
    b, a = float(np.clip(r.x[0], 0.0, budget)), float(r.x[1])
    best = crit((b, a))
    if best["vcr"] < v0:  # the polish did not improve on the grid point
        b, a, best = b0, a0, crit((b0, a0))
    # Through the regular S parameter (as the FMU's users set it): the identity checked by the test.
    return {"S": S, "Ba": b, "alpha": a, "vcr": best["vcr"], "instability": best["instability"], "capped": best["instability"] == 0, "grid_best": v0,
            "evaluations": ev.evaluations - n0}


def design_critical(ev: Evaluator, quick: bool, seed: int = 1) -> dict:
    """Part (a): the baselines, the multi-start SLSQP and the differential-evolution check."""
    t0, n0 = time.perf_counter(), ev.evaluations
    baselines = [paper_baseline(ev, S, n_ba=6 if quick else 11, n_alpha=25 if quick else 73) for S in range(1, 5)]
    t_base, n_base = time.perf_counter() - t0, ev.evaluations - n0
    best_paper = max(baselines, key=lambda b: b["vcr"])

    design = CriticalDesign(ev)
    rng = np.random.default_rng(seed)
    t1, n1 = time.perf_counter(), ev.evaluations
    runs = []
    for x0 in start_points(rng, 1 if quick else 6):
        x, r = design.slsqp(x0, maxiter=15 if quick else 60)
        runs.append({"start": Pattern.from_vector(x0[:-1]).as_dict(), "x": x.tolist(), "vcr": design.vcr(x), "iterations": int(r.nit), "status": r.message})
    t_slsqp, n_slsqp = time.perf_counter() - t1, ev.evaluations - n1
    best = max(runs, key=lambda r: r["vcr"])

    t2, n2 = time.perf_counter(), ev.evaluations
    x_de, r_de = design.evolution(maxiter=5 if quick else 100, popsize=6 if quick else 10, seed=seed)
    v_de = design.vcr(x_de)
    t_de, n_de = time.perf_counter() - t2, ev.evaluations - n2
    # Its best point polished by SLSQP.
    x_dep, _ = design.slsqp(x_de, maxiter=15 if quick else 60)
    v_dep = design.vcr(x_dep)
    t_dep, n_dep = time.perf_counter() - t2 - t_de, ev.evaluations - n2 - n_de

    x = np.array(best["x"])
    # A gradient-free local check of the optimum: Nelder-Mead from it.
    t3, n3 = time.perf_counter(), ev.evaluations
    nm = nelder_mead(lambda z: -design.vcr(z) if np.all(np.diff(z[: SEGMENTS - 1]) >= MIN_SEGMENT) else 0.0, x, np.append(PATTERN_STEPS * 20, 1e-4),
                     maxfev=40 if quick else 400, bounds=design.bounds())
    v_nm = -float(nm.fun)
    t_nm, n_nm = time.perf_counter() - t3, ev.evaluations - n3
    if v_nm > best["vcr"] + 1e-7:  # above the bisection tolerance of v_cr
        x = np.array(nm.x)
    pattern = Pattern.from_vector(x[:-1])
    out = ev.critical(pattern.start_values(), float(x[-1]))
    speed = lambda v: flow_speed(v, ev.pipe)  # noqa: E731
    return {
        "budget_T": BA_BUDGET,
        "alpha": 0.0,
        "gradients": "FMU dvcr_dBa (field), central differences (pattern)" if ev.has_field_derivatives else "central differences of critical_velocity (pattern and field)",
        "baselines": [{**b, "flow_speed_m_s": speed(b["vcr"])} for b in baselines],
        "best_paper": {**best_paper, "flow_speed_m_s": speed(best_paper["vcr"])},
        "codesign": {"pattern": pattern.as_dict(), "Ba": float(x[-1]), "x": x.tolist(), "vcr": out["vcr"], "instability": out["instability"], "flow_speed_m_s": speed(out["vcr"])},
        "capped": bool(design.capped),
        "gain": out["vcr"] / best_paper["vcr"],
        "slsqp_runs": runs,
        "evolution": {"x": x_de.tolist(), "vcr": v_de, "pattern": Pattern.from_vector(x_de[:-1]).as_dict(), "Ba": float(x_de[-1]), "generations": int(r_de.nit)},
        "evolution_polished": {"x": x_dep.tolist(), "vcr": v_dep, "pattern": Pattern.from_vector(x_dep[:-1]).as_dict(), "Ba": float(x_dep[-1])},
        "nelder_mead_check": {"vcr": v_nm, "slsqp_vcr": best["vcr"], "improved": bool(v_nm > best["vcr"] + 1e-7)},
        "cost": {
            "baselines": {"evaluations": n_base, "seconds": t_base},
            "slsqp": {"evaluations": n_slsqp, "seconds": t_slsqp, "starts": len(runs)},
            "evolution": {"evaluations": n_de, "seconds": t_de},
            "evolution_polish": {"evaluations": n_dep, "seconds": t_dep},
            "nelder_mead_check": {"evaluations": n_nm, "seconds": t_nm},
        },
    }


MODES_FINE = 8  # Galerkin modes of the refinement (N = 3 -> 12 moves the designs' v_cr by 1.2 %, N = 8 -> 12 by 0.05 %)


def refine_critical(ev: Evaluator, a: dict, quick: bool, modes: int = MODES_FINE) -> dict:
    """Part (a) again with `modes` Galerkin modes, from the N = 3 results: each paper pattern's
    field polished, the co-design polished by SLSQP from the N = 3 optimum and from the
    differential-evolution point, then a Nelder-Mead check from the better."""
    t0, n0 = time.perf_counter(), ev.evaluations
    extra = {"N": modes}
    # Each paper pattern from a coarse grid and from its N = 3 optimum, the better kept.
    baselines = [
        max(paper_baseline(ev, b["S"], n_ba=3 if quick else 6, n_alpha=9 if quick else 25, extra=extra), paper_baseline(ev, b["S"], from_point=(b["Ba"], b["alpha"]), extra=extra),
            key=lambda r: r["vcr"])
        for b in a["baselines"]
    ]
    best_paper = max(baselines, key=lambda b: b["vcr"])
    design = CriticalDesign(ev, extra=extra)
    runs = []
    for x0 in (a["codesign"]["x"], a["evolution_polished"]["x"]):
        x, r = design.slsqp(np.array(x0), maxiter=3 if quick else 25)
        runs.append((design.vcr(x), x))
    v, x = max(runs, key=lambda r: r[0])
    nm = nelder_mead(lambda z: -design.vcr(z) if np.all(np.diff(z[: SEGMENTS - 1]) >= MIN_SEGMENT) else 0.0, x, np.append(PATTERN_STEPS * 20, 1e-4),
                     maxfev=10 if quick else 100, bounds=design.bounds())
    v_slsqp = v
    if -nm.fun > v:
        v, x = -float(nm.fun), np.array(nm.x)
    # Convergence in N of the designs (and the FMU's own error estimate of the N = 3 design).
    bp = best_paper
    pat3, pat = Pattern.from_dict(a["codesign"]["pattern"]).start_values(), Pattern.from_vector(x[:-1]).start_values()
    ev.critical(pat3, a["codesign"]["Ba"])
    convergence = {"n3_design_error_estimate_at_N3": ev.pipe.get1("critical_velocity_error")}
    for n in (3, modes, 12, 16):
        convergence[str(n)] = {
            "best_paper": ev.critical({"S": bp["S"], "N": n}, bp["Ba"], bp["alpha"])["vcr"],
            "codesign": ev.critical({**pat, "N": n}, float(x[-1]))["vcr"],
            "n3_design": ev.critical({**pat3, "N": n}, a["codesign"]["Ba"])["vcr"],
        }
    speed = lambda v: flow_speed(v, ev.pipe)  # noqa: E731
    return {
        "N": modes,
        "baselines": [{**b, "flow_speed_m_s": speed(b["vcr"])} for b in baselines],
        "best_paper": {**best_paper, "flow_speed_m_s": speed(best_paper["vcr"])},
        "codesign": {"pattern": Pattern.from_vector(x[:-1]).as_dict(), "Ba": float(x[-1]), "x": x.tolist(), "vcr": v, "flow_speed_m_s": speed(v)},
        "n3_design_vcr": design.vcr(np.array(a["codesign"]["x"])),
        "slsqp_vcr": [r[0] for r in runs],
        "nelder_mead_check": {"vcr": -float(nm.fun), "improved": bool(-nm.fun > v_slsqp + 1e-7)},
        "convergence": convergence,
        "capped": bool(design.capped),
        "gain": v / best_paper["vcr"],
        "cost": {"evaluations": ev.evaluations - n0, "seconds": time.perf_counter() - t0},
    }


# ----- (b) holding the tip with the least field --------------------------------------------

HOLD = dict(v=4.0, target=0.15, t_end=10.0, t_settle=2.5, band=0.005, h=0.01, Ba_max=0.08)
MARGIN_MIN = 1.0  # the design point's equilibrium decays at least as exp(-tau)
LOG_WEIGHTS0 = np.log10([ct.Weights().eta1, ct.Weights().integral, ct.Weights().alpha])
# The search box of (set-point alpha, log10 weights), the same for the baseline and the co-design.
SET_POINT_BOUNDS = ([0.0, -4.0, -4.0, -5.0], [math.pi, 2.0, 2.0, 1.0])


def weights_of(logw) -> ct.Weights:
    """LQI weights from log10 of the eta1-error, integral and alpha scales (Ba's scale stays
    10 mT: only their ratios matter)."""
    e, z, a = (10.0 ** float(w) for w in logw)
    return ct.Weights(eta1=e, integral=z, alpha=a)


def set_point(ev: Evaluator, start: dict, alpha: float):
    """The field Ba_s in (0, Ba_max] whose branch-rule equilibrium at v has eta1 = target, at
    this alpha; None where none is or where that equilibrium is not stable by MARGIN_MIN."""
    v, target = HOLD["v"], HOLD["target"]
    f = lambda b: ev.equilibrium(start, v, b, alpha)["eta1"] - target  # noqa: E731
    if f(HOLD["Ba_max"]) < 0:
        return None
    ba = brentq(f, 0.0, HOLD["Ba_max"], xtol=1e-9, rtol=1e-10)
    return ba if ev.equilibrium(start, v, ba, alpha)["margin"] <= -MARGIN_MIN else None


class HoldScenario:
    """The closed loop of (b) through the FMU: a design instance (the equilibrium at the set
    point and its linearisation) and a plant instance (the run from the straight pipe)."""

    def __init__(self, ev: Evaluator):
        self.ev = ev
        self.plant = Pipe(ev.fmu, name="plant")
        self.design = Pipe(ev.fmu, name="design")
        self.runs = 0

    def set_point(self, start: dict, alpha: float):
        return set_point(self.ev, start, alpha)

    def run(self, start: dict, alpha_s: float, Ba_s: float, weights: ct.Weights, keep: bool = False, plant_extra=None) -> dict:
        """The scene: LQI + Kalman designed at (Ba_s, alpha_s) on the FMU's linearisation there,
        the plant from the straight pipe at rest (Ba = 0), with `plant_extra` start values on
        the plant only (N, say: a model the controller was not designed on). Energy = integral
        of Ba^2 dt (the commands are held over each step, so the sum is exact)."""
        v, h = HOLD["v"], HOLD["h"]
        self.design.reinitialise(initial_state=1, v=v, Ba=Ba_s, alpha=alpha_s, **start)
        lin = ml.from_fmu(self.design)
        self.plant.reinitialise(initial_state=0, v=v, Ba=0.0, alpha=alpha_s, **start, **(plant_extra or {}))
        n = len(lin.q_s)
        ctrl = ct.LQITracker(lin, h, weights=weights, x0=np.concatenate([-lin.q_s, np.zeros(n)]))
        limits = (np.array([0.0, alpha_s - math.pi / 2]), np.array([HOLD["Ba_max"], alpha_s + math.pi / 2]))
        res = ct.closed_loop(self.plant, ctrl, lambda t: HOLD["target"], HOLD["t_end"], limits, h=h)
        self.runs += 1
        err = res["eta1"] - HOLD["target"]
        late = res["t"] >= HOLD["t_settle"] - 1e-12
        out = {
            "energy_T2s": float(h * np.sum(res["Ba"][:-1] ** 2)),
            "hold_energy_T2s": Ba_s**2 * HOLD["t_end"],
            "max_deviation_after_settle": float(np.max(np.abs(err[late]))),
            "ise": float(h * np.sum(err[:-1] ** 2)),
            "settling_time_s": ct.settling_time(res["t"], res["eta1"], HOLD["target"], 0.0, HOLD["band"]),
            "Ba_peak": float(res["Ba"].max()),
            "stable": bool(np.all(np.abs(ctrl.closed_loop_poles) < 1)),
            "set_point_margin_per_tau": self.design.get1("stability_margin") * self.design.T0,
            "set_point_stable_equilibria": self.design.get_integer("stable_equilibria")[0],
        }
        if keep:
            out["series"] = res
        return out

    def cost(self, start: dict, alpha_s: float, logw, ise_max: float | None = None) -> tuple[float, dict | None]:
        """Energy in mT^2 s, plus a penalty where the requirement is missed (within the band
        from t_settle; and, given ise_max, an integral of the squared error at most that);
        1e6 where no set point exists."""
        ba = self.set_point(start, alpha_s)
        if ba is None:
            return 1e6, None
        r = self.run(start, alpha_s, ba, weights_of(logw))
        r.update(Ba_s=ba, alpha_s=alpha_s, log_weights=list(map(float, logw)))
        miss = max(0.0, r["max_deviation_after_settle"] / HOLD["band"] - 1.0)
        if ise_max is not None:
            miss += max(0.0, r["ise"] / ise_max - 1.0)
        r["meets_requirement"] = miss == 0.0
        return 1e6 * r["energy_T2s"] * (1.0 + 10.0 * miss) + (1e4 * miss if miss > 0 else 0.0), r


def best_alpha(hold: HoldScenario, start: dict, lo: float, hi: float, n: int) -> tuple[float, float]:
    """The set-point direction with the least holding field (a grid, then a bounded scalar search)."""
    from scipy.optimize import minimize_scalar

    grid = [(hold.set_point(start, a), a) for a in np.linspace(lo, hi, n)]
    feasible = [(b, a) for b, a in grid if b is not None]
    b0, a0 = min(feasible)
    da = (hi - lo) / (n - 1)
    r = minimize_scalar(lambda a: hold.set_point(start, a) or 1.0, bounds=(a0 - da, a0 + da), method="bounded", options=dict(xatol=1e-5))
    return (float(r.x), float(r.fun)) if r.fun < b0 else (float(a0), float(b0))


def static_pattern(hold: HoldScenario, starts, maxiter: int) -> list:
    """The magnetisation and set point (pattern, alpha, Ba) with the least holding field:
    min Ba subject to eta1 = target at v (the branch rule's equilibrium) and a margin of
    stability; SLSQP with central differences through the FMU, from several starts."""
    ev, v, target = hold.ev, HOLD["v"], HOLD["target"]
    cache = {}

    def eq(y):
        key = tuple(np.round(y, 14))
        if key not in cache:
            cache[key] = ev.equilibrium(Pattern.from_vector(y[:-2]).start_values(), v, float(y[-1]), float(y[-2]))
        return cache[key]

    steps = np.append(PATTERN_STEPS, [STEP["alpha"], STEP["Ba"]])

    def grad(fun, y):
        g = np.zeros(len(y))
        for i, h in enumerate(steps):
            yp, ym = np.array(y, dtype=float), np.array(y, dtype=float)
            yp[i] += h
            ym[i] -= h
            g[i] = (fun(yp) - fun(ym)) / (2 * h)
        return g

    shape = lambda y: (eq(y)["eta1"] - target) / 0.01  # noqa: E731
    margin = lambda y: -eq(y)["margin"] - MARGIN_MIN  # noqa: E731
    lo, hi = pattern_bounds()
    bounds = Bounds(lo + [0.0, 1e-4], hi + [math.pi, HOLD["Ba_max"]])
    results = []
    for y0 in starts:
        r = minimize(
            lambda y: y[-1] / 0.01,
            y0,
            jac=lambda y: np.eye(len(y))[-1] / 0.01,
            method="SLSQP",
            bounds=bounds,
            constraints=[end_constraint(2), {"type": "eq", "fun": shape, "jac": lambda y: grad(shape, y)}, {"type": "ineq", "fun": margin, "jac": lambda y: grad(margin, y)}],
            options=dict(maxiter=maxiter, ftol=1e-9),
        )
        y = np.clip(r.x, bounds.lb, bounds.ub)
        # Onto the constraint: the set point of the final pattern and direction (SLSQP stops
        # within its tolerance of it, or short of it when out of iterations).
        ba = hold.set_point(Pattern.from_vector(y[:-2]).start_values(), float(y[-2]))
        if ba is not None:
            y[-1] = ba
        e = eq(y)
        ok = ba is not None and abs(e["eta1"] - target) < 1e-6 and e["margin"] <= -MARGIN_MIN
        results.append({"y": y.tolist(), "Ba": float(y[-1]), "feasible": bool(ok), "eta1": e["eta1"], "margin": e["margin"], "iterations": int(r.nit), "slsqp_Ba": float(r.x[-1])})
    return results


def nelder_mead(fun, x0, scales, maxfev: int, bounds=None):
    """Nelder-Mead from x0 with an initial simplex of the given steps."""
    x0 = np.asarray(x0, dtype=float)
    simplex = [x0] + [x0 + np.eye(len(x0))[i] * scales[i] for i in range(len(x0))]
    if bounds is not None:
        simplex = [np.clip(s, bounds.lb, bounds.ub) for s in simplex]
    return minimize(fun, x0, method="Nelder-Mead", bounds=bounds, options=dict(maxfev=maxfev, initial_simplex=np.array(simplex), xatol=1e-4, fatol=1e-3))


def tune_controller(hold: HoldScenario, start: dict, alpha0: float, logw0, maxfev: int, ise_max: float | None = None) -> dict:
    """The controller alone for the pipe `start`: set-point direction and LQI weights by
    Nelder-Mead on the closed loop (least energy meeting the requirement); the best run."""
    best = {"J": math.inf}

    def j(z):
        J, r = hold.cost(start, z[0], z[1:], ise_max=ise_max)
        if r is not None and J < best["J"]:
            best.update(J=J, r=r)
        return J

    nelder_mead(j, np.concatenate([[alpha0], logw0]), [0.1, 0.3, 0.3, 0.3], maxfev=maxfev, bounds=Bounds(*SET_POINT_BOUNDS))
    return best["r"]


def design_hold(ev: Evaluator, quick: bool, seed: int = 2) -> dict:
    """Part (b): the controller alone tuned on S = 1, then the co-design: the pattern with the
    least holding field, the controller tuned for it, then all together."""
    hold = HoldScenario(ev)
    t0, n0, r0 = time.perf_counter(), ev.evaluations, hold.runs
    s1 = {"S": 1}
    alpha1, ba1 = best_alpha(hold, s1, 0.6, 2.6, 6 if quick else 11)
    default = hold.run(s1, alpha1, ba1, ct.Weights())
    baseline = tune_controller(hold, s1, alpha1, LOG_WEIGHTS0, maxfev=12 if quick else 80)
    # The co-design must track at least as well as the tuned baseline.
    ise_max = baseline["ise"]
    cost_base = {"evaluations": ev.evaluations - n0, "closed_loop_runs": hold.runs - r0, "seconds": time.perf_counter() - t0}

    # Co-design, 1: the pattern and set point that hold the target with the least field.
    t1, n1 = time.perf_counter(), ev.evaluations
    rng = np.random.default_rng(seed)
    starts = [np.concatenate([Pattern((0.25, 0.5, 0.75, 1.0), (1.0,) * 4, (0.0,) * 4).vector(), [alpha1, ba1]])]
    lo, hi = pattern_bounds()
    while len(starts) < (2 if quick else 6):
        p = sorted_pattern(rng.uniform(lo, hi))
        a = rng.uniform(0.5, 2.8)
        b = hold.set_point(p.start_values(), a)
        if b is not None:
            starts.append(np.concatenate([p.vector(), [a, b]]))
    statics = static_pattern(hold, starts, maxiter=10 if quick else 40)
    st = min((s for s in statics if s["feasible"]), key=lambda s: s["Ba"])
    y = np.array(st["y"])
    static_start = Pattern.from_vector(y[:-2]).start_values()
    # With the baseline's weights, as they are.
    static_run = hold.run(static_start, float(y[-2]), float(y[-1]), weights_of(baseline["log_weights"]))
    t_static, n_static = time.perf_counter() - t1, ev.evaluations - n1

    # Co-design, 2: the controller tuned for that pattern (as the baseline's for S = 1).
    t2, n2, r2 = time.perf_counter(), ev.evaluations, hold.runs
    tuned = tune_controller(hold, static_start, float(y[-2]), baseline["log_weights"], maxfev=12 if quick else 80, ise_max=ise_max)
    cost_tuned = {"evaluations": ev.evaluations - n2, "closed_loop_runs": hold.runs - r2, "seconds": time.perf_counter() - t2}

    # Co-design, 3: magnetisation, set point and weights together on the closed loop.
    t3, n3, r3 = time.perf_counter(), ev.evaluations, hold.runs
    best = {"J": math.inf}

    def j_joint(z):
        if np.any(np.diff(z[: SEGMENTS - 1]) < MIN_SEGMENT):  # keep the segment order (Nelder-Mead has bounds only)
            return 1e6
        J, r = hold.cost(Pattern.from_vector(z[:PATTERN_VARIABLES]).start_values(), z[PATTERN_VARIABLES], z[PATTERN_VARIABLES + 1 :], ise_max=ise_max)
        if r is not None and J < best["J"]:
            best.update(J=J, r=r, z=z.copy())
        return J

    jb = Bounds(lo + SET_POINT_BOUNDS[0], hi + SET_POINT_BOUNDS[1])
    scales = np.concatenate([[0.05] * (SEGMENTS - 1), [0.1] * SEGMENTS, [0.1] * SEGMENTS, [0.05, 0.3, 0.3, 0.3]])
    z0 = np.concatenate([y[:-2], [tuned["alpha_s"]], tuned["log_weights"]])
    nelder_mead(j_joint, z0, scales, maxfev=20 if quick else 200, bounds=jb)
    co = best["r"]
    pattern = Pattern.from_vector(best["z"][:PATTERN_VARIABLES])
    cost_joint = {"evaluations": ev.evaluations - n3, "closed_loop_runs": hold.runs - r3, "seconds": time.perf_counter() - t3}
    return {
        "scenario": HOLD,
        "margin_min_per_tau": MARGIN_MIN,
        "ise_max": ise_max,
        "baseline_default_weights": {**default, "Ba_s": ba1, "alpha_s": alpha1},
        "baseline": {**baseline, "S": 1},
        "static": {**st, "pattern": Pattern.from_vector(y[:-2]).as_dict(), "alpha_s": float(y[-2]), "closed_loop_with_baseline_weights": static_run},
        "static_runs": statics,
        "static_tuned": {**tuned, "pattern": Pattern.from_vector(y[:-2]).as_dict()},
        "codesign": {**co, "pattern": pattern.as_dict()},
        "energy_ratio": baseline["energy_T2s"] / co["energy_T2s"],
        "cost": {
            "baseline": cost_base,
            "static": {"evaluations": n_static, "seconds": t_static, "starts": len(starts)},
            "static_tuned": cost_tuned,
            "joint": cost_joint,
        },
    }


def finer_hold(ev: Evaluator, b: dict, modes: int = MODES_FINE) -> dict:
    """Part (b)'s two controllers (designed on the N = 3 model) on a plant of `modes` Galerkin
    modes (the co-simulation FMU takes any N; its linearisation has the build's 3): the closed
    loop's energy and error, and the holding field of that plant (the same rule, for reference:
    the integral action finds it)."""
    hold = HoldScenario(ev)
    out = {"N": modes}
    for key in ("baseline", "codesign"):
        r = b[key]
        start = {"S": 1} if key == "baseline" else Pattern.from_dict(r["pattern"]).start_values()
        run = hold.run(start, r["alpha_s"], r["Ba_s"], weights_of(r["log_weights"]), plant_extra={"N": modes})
        out[key] = {"Ba_s": hold.set_point({**start, "N": modes}, r["alpha_s"]), **run}
    out["energy_ratio"] = out["baseline"]["energy_T2s"] / out["codesign"]["energy_T2s"]
    return out


# ----- figures -----------------------------------------------------------------------------


def centreline(pipe: Pipe):
    """(x, y) of the centreline in units of L and the tangent angle theta at xi = k/20."""
    x, y = pipe.shape()
    theta = np.unwrap(np.arctan2(np.gradient(y), np.gradient(x)))
    return x, y, theta


def draw_pattern(ax, pipe: Pipe, pattern: Pattern, title: str, field_angle: float, arrows: int = 16):
    """The pipe's centreline with arrows of magnetisation (direction theta + phi, length and
    colour by the signed strength) and the field direction."""
    x, y, theta = centreline(pipe)
    xi = np.linspace(0, 1, len(x))
    ax.plot(y, -x, color="0.6", lw=6, solid_capstyle="round", zorder=1)
    s = (np.arange(arrows) + 0.5) / arrows
    ends = np.array(pattern.ends)
    seg = np.searchsorted(ends, s)
    m = np.array(pattern.strengths)[seg]
    phi = np.array(pattern.angles)[seg]
    px, py, th = np.interp(s, xi, x), np.interp(s, xi, y), np.interp(s, xi, theta)
    d = th + phi
    L = 0.05 * m
    # Gravity (x0) points down the page: page coordinates (y, -x); arrows centred on the line.
    ax.quiver(py - 0.5 * L * np.sin(d), -px + 0.5 * L * np.cos(d), L * np.sin(d), -L * np.cos(d), m, cmap="coolwarm", clim=(-1, 1),
              angles="xy", scale_units="xy", scale=1, width=0.012, zorder=3)
    for e in ends[:-1]:
        ex, ey, et = np.interp(e, xi, x), np.interp(e, xi, y), np.interp(e, xi, theta)
        nx, ny = math.cos(et), math.sin(et)  # the normal (-sin, cos) of the tangent, on the page
        ax.plot([ey - 0.04 * nx, ey + 0.04 * nx], [-ex - 0.04 * ny, -ex + 0.04 * ny], "k-", lw=1.5, zorder=4)
    ax.annotate("", xy=(0.42 + 0.12 * math.sin(field_angle), -0.1 - 0.12 * math.cos(field_angle)), xytext=(0.42, -0.1), arrowprops=dict(arrowstyle="->", color="C2", lw=2))
    ax.text(0.44, -0.04, "Ba", color="C2", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(-0.4, 0.6)
    ax.set_ylim(-1.08, 0.05)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=8)


def plot_pattern(res: dict, fmu: str, out: pathlib.Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = res["critical"], res["hold"]
    fine = a["fine"]
    fig, ax = plt.subplots(1, 5, figsize=(14, 4.4))
    bp = a["best_paper"]
    with Pipe(fmu, initial_state=1, v=0.0, Ba=bp["Ba"], alpha=bp["alpha"], **Pattern.alternating(bp["S"]).start_values()) as p:
        draw_pattern(ax[0], p, Pattern.alternating(bp["S"]), f"(a) best paper pattern S = {bp['S']}, {1e3 * bp['Ba']:.0f} mT, alpha = {bp['alpha']:.2f}\n"
                     f"v_cr = {bp['vcr']:.4f} (N = 3), {fine['best_paper']['vcr']:.4f} (N = {fine['N']})", bp["alpha"])
    for i, (co, gain, n) in enumerate(((a["codesign"], a["gain"], 3), (fine["codesign"], fine["gain"], fine["N"])), start=1):
        pat = Pattern.from_dict(co["pattern"])
        with Pipe(fmu, initial_state=1, v=0.0, Ba=co["Ba"], alpha=0.0, **pat.start_values()) as p:
            draw_pattern(ax[i], p, pat, f"(a) co-designed with N = {n}, Ba = {1e3 * co['Ba']:.0f} mT\nalpha = 0: v_cr = {co['vcr']:.4f} ({100 * (gain - 1):+.2f} %)", 0.0)
    base, cd = b["baseline"], b["codesign"]
    v = b["scenario"]["v"]
    with Pipe(fmu, initial_state=1, v=v, Ba=base["Ba_s"], alpha=base["alpha_s"], S=1) as p:
        draw_pattern(ax[3], p, Pattern.alternating(1), f"(b) S = 1 holding eta1 = {b['scenario']['target']} (v = {v:g})\nBa_s = {1e3 * base['Ba_s']:.1f} mT, alpha = {base['alpha_s']:.2f}", base["alpha_s"])
    pat = Pattern.from_dict(cd["pattern"])
    with Pipe(fmu, initial_state=1, v=v, Ba=cd["Ba_s"], alpha=cd["alpha_s"], **pat.start_values()) as p:
        draw_pattern(ax[4], p, pat, f"(b) co-designed, holding the same\nBa_s = {1e3 * cd['Ba_s']:.1f} mT, alpha = {cd['alpha_s']:.2f}", cd["alpha_s"])
    fig.text(0.5, 0.01, "arrows: magnetisation (direction from the tangent, length and colour = signed strength; red +, blue -); "
             "bars: segment ends; green: field direction; gravity down the page. (a) at rest in the field, (b) the static shape at the target.", ha="center", fontsize=7)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(out, dpi=110)
    plt.close(fig)


def plot_gain(res: dict, series: dict, out: pathlib.Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = res["critical"], res["hold"]
    fig = plt.figure(figsize=(11, 6.5))
    g = fig.add_gridspec(2, 2, width_ratios=[1, 1.6])
    ax = fig.add_subplot(g[:, 0])
    fine = a["fine"]
    labels = [f"S = {x['S']}" for x in a["baselines"]] + ["co-design"]
    pos = np.arange(len(labels))
    vals = []
    for k, (r, n) in enumerate(((a, 3), (fine, fine["N"]))):
        vs = [x["vcr"] for x in r["baselines"]] + [r["codesign"]["vcr"]]
        vals += vs
        bars = ax.bar(pos + (k - 0.5) * 0.4, vs, 0.4, color=[("C0", "C9")[k]] * 4 + [("C3", "C1")[k]], label=f"N = {n}: {100 * (r['gain'] - 1):+.2f} %")
        for bar, x in zip(bars, vs):
            ax.text(bar.get_x() + bar.get_width() / 2, x + 0.01, f"{x:.3f}", ha="center", fontsize=6, rotation=90, va="bottom")
    ax.set_xticks(pos, labels)
    ax.set_ylim(min(vals) - 0.3, max(vals) + 0.4)
    ax.set_ylabel("critical flow velocity v_cr")
    ratio = a["codesign"]["flow_speed_m_s"] / a["codesign"]["vcr"]
    sec = ax.secondary_yaxis("right", functions=(lambda v: v * ratio, lambda u: u / ratio))
    sec.set_ylabel("water speed (m/s)")
    ax.legend(fontsize=8, loc="upper right", title="co-design over the best paper pattern", title_fontsize=7)
    ax.set_title(f"(a) |Ba| <= {1e3 * a['budget_T']:.0f} mT, each pattern with its best field", fontsize=9)
    ax1 = fig.add_subplot(g[0, 1])
    ax2 = fig.add_subplot(g[1, 1], sharex=ax1)
    for key, label, c, ls in (("baseline_default_weights", "S = 1, control_tracking.py's weights", "0.5", "--"), ("baseline", "S = 1, controller tuned", "C0", "-"),
                              ("codesign", "co-designed", "C3", "-")):
        s = series[key]
        e = b[key]["energy_T2s"] * 1e6
        ax1.plot(s["t"], s["eta1"], color=c, ls=ls, label=f"{label}: {e:.0f} mT^2 s, ISE {1e3 * b[key]['ise']:.2f}e-3 s")
        ax2.step(s["t"], 1e3 * s["Ba"], where="post", color=c, ls=ls)
    sc = b["scenario"]
    ax1.axhspan(sc["target"] - sc["band"], sc["target"] + sc["band"], color="0.9", zorder=0)
    ax1.axvline(sc["t_settle"], color="k", ls=":", lw=0.8)
    ax1.set_ylabel("tip eta1")
    ax1.legend(fontsize=8, loc="lower right")
    ax1.set_title(f"(b) hold eta1 = {sc['target']} at v = {sc['v']:g} from the straight pipe: field energy / {b['energy_ratio']:.2f}", fontsize=9)
    ax2.set_ylabel("Ba command (mT)")
    top = 1e3 * 1.6 * max(b["baseline"]["Ba_s"], b["codesign"]["Ba_s"])
    ax2.set_ylim(0, top)
    off = [f"{name} {1e3 * b[key]['Ba_peak']:.0f} mT" for key, name in (("baseline_default_weights", "dashed"), ("baseline", "blue"), ("codesign", "red"))
           if 1e3 * b[key]["Ba_peak"] > top]
    if off:
        ax2.text(0.3, 0.95 * top, "peaks off the scale in the first 0.1 s: " + ", ".join(off), fontsize=7, va="top")
    ax2.set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--out-dir", default=str(ROOT / "docs"))
    ap.add_argument("--quick", action="store_true", help="few starts and evaluations (a smoke test)")
    ap.add_argument("--replot", action="store_true", help="redraw the figures from OUT_DIR/codesign.json (no optimisation)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ev = Evaluator(args.fmu)
    if args.replot:
        res = json.loads((out / "codesign.json").read_text())
        plot(res, ev, args.fmu, out)
        return res
    print(f"gradients of critical_velocity in the field: {'the FMU outputs dvcr_dBa, dvcr_dalpha' if ev.has_field_derivatives else 'central differences'}")
    a = design_critical(ev, args.quick)
    bp, co = a["best_paper"], a["codesign"]
    for b in a["baselines"]:
        print(f"(a) S = {b['S']}: v_cr = {b['vcr']:.5f} at Ba = {1e3 * b['Ba']:.2f} mT, alpha = {b['alpha']:+.4f} ({b['flow_speed_m_s']:.3f} m/s)")
    print(f"(a) co-design: v_cr = {co['vcr']:.5f} ({co['flow_speed_m_s']:.3f} m/s) at Ba = {1e3 * co['Ba']:.2f} mT; pattern {co['pattern']}")
    print(f"(a) gain over S = {bp['S']}: {a['gain']:.5f}; differential evolution: v_cr = {a['evolution']['vcr']:.5f}, polished {a['evolution_polished']['vcr']:.5f}; "
          f"Nelder-Mead from the optimum: {a['nelder_mead_check']['vcr']:.5f}; stable to the cap seen: {a['capped']}")
    print(f"(a) cost: {json.dumps(a['cost'])}")
    fine = refine_critical(ev, a, args.quick)
    print(f"(a) with N = {fine['N']}: best paper S = {fine['best_paper']['S']} v_cr = {fine['best_paper']['vcr']:.5f} ({fine['best_paper']['flow_speed_m_s']:.3f} m/s); "
          f"co-design v_cr = {fine['codesign']['vcr']:.5f} ({fine['codesign']['flow_speed_m_s']:.3f} m/s), gain {fine['gain']:.5f}; the N = 3 design there: {fine['n3_design_vcr']:.5f}; "
          f"{fine['cost']['evaluations']} evaluations, {fine['cost']['seconds']:.1f} s")
    a["fine"] = fine
    b = design_hold(ev, args.quick)
    for key in ("baseline_default_weights", "baseline", "codesign"):
        r = b[key]
        print(f"(b) {key}: energy {1e6 * r['energy_T2s']:.1f} mT^2 s (holding field {1e3 * r['Ba_s']:.2f} mT at alpha {r['alpha_s']:.3f}), "
              f"max deviation after {HOLD['t_settle']} s: {r['max_deviation_after_settle']:.4f}, settling {r['settling_time_s']}")
    sr, tu = b["static"]["closed_loop_with_baseline_weights"], b["static_tuned"]
    print(f"(b) static optimum: Ba_s = {1e3 * b['static']['Ba']:.2f} mT; with the baseline's weights: energy {1e6 * sr['energy_T2s']:.1f} mT^2 s, ISE {sr['ise']:.3e} s "
          f"(at most {b['ise_max']:.3e} asked); controller tuned for it: {1e6 * tu['energy_T2s']:.1f} mT^2 s, ISE {tu['ise']:.3e} s")
    print(f"(b) energy ratio baseline / co-design: {b['energy_ratio']:.3f}; cost: {json.dumps(b['cost'])}")
    b["fine"] = finer_hold(ev, b)
    f = b["fine"]
    print(f"(b) with N = {f['N']}: holding field {1e3 * f['baseline']['Ba_s']:.2f} -> {1e3 * f['codesign']['Ba_s']:.2f} mT, energy {1e6 * f['baseline']['energy_T2s']:.1f} -> "
          f"{1e6 * f['codesign']['energy_T2s']:.1f} mT^2 s (ratio {f['energy_ratio']:.3f}), max deviation after {HOLD['t_settle']} s "
          f"{f['baseline']['max_deviation_after_settle']:.4f} / {f['codesign']['max_deviation_after_settle']:.4f}")
    wall = time.perf_counter() - t0
    res = {"fmu_evaluations": ev.evaluations, "wall_seconds": wall, "quick": args.quick, "critical": a, "hold": b}
    with open(out / "codesign.json", "w", encoding="utf-8") as f:
        json.dump(res, f, indent=1, default=float)
    plot(res, ev, args.fmu, out)
    print(f"{ev.evaluations} FMU evaluations, {wall:.1f} s; wrote {out / 'codesign.json'}, codesign_pattern.png, codesign_gain.png")
    return res


def plot(res: dict, ev: Evaluator, fmu: str, out: pathlib.Path):
    """Both figures; the closed-loop series are run again (the same runs as the numbers)."""
    b = res["hold"]
    hold = HoldScenario(ev)
    series = {}
    for key in ("baseline_default_weights", "baseline", "codesign"):
        r = b[key]
        start = Pattern.from_dict(r["pattern"]).start_values() if key == "codesign" else {"S": 1}
        weights = weights_of(r["log_weights"]) if "log_weights" in r else ct.Weights()
        series[key] = hold.run(start, r["alpha_s"], r["Ba_s"], weights, keep=True)["series"]
    plot_pattern(res, fmu, out / "codesign_pattern.png")
    plot_gain(res, series, out / "codesign_gain.png")


if __name__ == "__main__":
    main()
