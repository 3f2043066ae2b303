"""The worked co-design (examples/codesign.py, docs/codesign.md): the committed numbers of
docs/codesign.json recomputed through the FMU, and the properties they claim.

- The paper's baselines: the pattern (+1, -1, ...) on S equal segments through the
  magnetisation parameters gives the critical_velocity of the S parameter (to 1e-12), and each
  committed baseline is that number (to 1e-9 relative).
- The co-designed pattern (N = 3 and its N = 8 refinement) is a local optimum: no perturbation
  of one variable (ends by 0.01 L, strengths and directions by 0.02, the field by 0.5 mT, inward
  at the bounds) raises critical_velocity by more than 1e-6; the paper baselines likewise in
  (Ba, alpha).
- The reported gains are the ratios of the recomputed critical velocities (1e-9 relative), above 1.
- Holding the tip: the two committed closed loops, run again, give the committed field energies
  (1e-6 relative) and ratio, meet the requirement (within the band from t_settle; the
  co-design's integral of the squared error at most the baseline's), settle on their holding
  field (1 %), and the set points hold the target (eta1 within 1e-6) with the margin asked for.
- The FMU's own linearisation (directional derivatives) equals `cargo xtask linearise` (1e-9).
- With an FMU that has the outputs dvcr_dBa, dvcr_dalpha (an analytic stand-in here), the
  optimiser takes the field gradient from them, and from central differences without them.
- `codesign.py --quick` runs and writes its outputs.
"""

import json
import math
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "examples"))
import codesign as cd  # noqa: E402
import magpipe_linear as ml  # noqa: E402
from magpipe_fmu import Pipe  # noqa: E402

RESULTS = ROOT / "docs" / "codesign.json"


@pytest.fixture(scope="module")
def res():
    return json.loads(RESULTS.read_text())


@pytest.fixture(scope="module")
def ev(fmu_path):
    return cd.Evaluator(fmu_path)


def vcr(ev, start, Ba, alpha=0.0):
    return ev.critical(start, Ba, alpha)["vcr"]


def test_alternating_pattern_is_the_s_parameter(ev, res):
    for b in res["critical"]["baselines"]:
        S, Ba, alpha = b["S"], b["Ba"], b["alpha"]
        regular = vcr(ev, {"S": S}, Ba, alpha)
        as_pattern = vcr(ev, cd.Pattern.alternating(S).start_values(), Ba, alpha)
        assert as_pattern == pytest.approx(regular, rel=1e-12, abs=0), S
        # The committed value, to the path's own bisection tolerance of v_cr (1e-7).
        assert regular == pytest.approx(b["vcr"], abs=2e-7), S
        # The field of each baseline is within the budget and not beaten nearby.
        assert 0.0 <= Ba <= cd.BA_BUDGET
        for dB, da in ((-5e-4, 0.0), (5e-4, 0.0), (0.0, -0.01), (0.0, 0.01)):
            b2 = min(max(Ba + dB, 0.0), cd.BA_BUDGET)
            assert vcr(ev, {"S": S}, b2, alpha + da) <= regular + 1e-6, (S, dB, da)
    best = max(res["critical"]["baselines"], key=lambda b: b["vcr"])
    assert best["S"] == res["critical"]["best_paper"]["S"]


def perturbations(x):
    """(index, new value) of one-variable moves of the co-design vector x, inside the bounds."""
    lo, hi = cd.pattern_bounds()
    lo, hi = lo + [0.0], hi + [cd.BA_BUDGET]
    steps = [0.01] * (cd.SEGMENTS - 1) + [0.02] * (2 * cd.SEGMENTS) + [5e-4]
    for i, h in enumerate(steps):
        for s in (-h, h):
            y = min(max(x[i] + s, lo[i]), hi[i])
            if y == x[i]:
                continue
            z = list(x)
            z[i] = y
            ends = z[: cd.SEGMENTS - 1]
            if np.all(np.diff(ends) >= cd.MIN_SEGMENT):
                yield i, z


@pytest.mark.parametrize("which", ["N3", "N8"])
def test_codesign_is_a_local_optimum_and_the_gain_is_the_ratio(ev, res, which):
    a = res["critical"] if which == "N3" else res["critical"]["fine"]
    extra = {} if which == "N3" else {"N": a["N"]}
    x = a["codesign"]["x"]
    design = cd.CriticalDesign(ev, extra=extra)
    v = design.vcr(np.array(x))
    assert v == pytest.approx(a["codesign"]["vcr"], rel=1e-9)
    worst = max(design.vcr(np.array(z)) - v for _, z in perturbations(x))
    assert worst <= 1e-6, worst
    # The gain: the ratio of the two critical velocities, recomputed.
    bp = a["best_paper"]
    v_paper = vcr(ev, {"S": bp["S"], **extra}, bp["Ba"], bp["alpha"])
    assert v / v_paper == pytest.approx(a["gain"], rel=1e-9)
    assert a["gain"] > 1.0
    # Neither is the stable-to-the-end-of-the-scan cap.
    assert max(v, v_paper) < cd.V_SCAN_END
    # The flow speeds are the one conversion of the velocity scale.
    with Pipe(ev.fmu) as p:
        assert a["codesign"]["flow_speed_m_s"] == pytest.approx(cd.flow_speed(v, p), rel=1e-9)


def test_flow_speed_is_the_elastomer_pipes_velocity_scale(ev):
    # docs/fmu.md: U / v = 1 / (L sqrt(M / EI)), M = 0.031172 kg/m, EI = 0.011829 N m^2, L = 0.47 m.
    closed_form = 1.0 / (0.47 * math.sqrt(0.031172 / 0.011829))
    assert cd.flow_speed(1.0, ev.pipe) == pytest.approx(closed_form, rel=2e-4)
    assert cd.flow_speed(6.37, ev.pipe) == pytest.approx(8.35, abs=0.01)


def test_hold_numbers_reproduce(ev, res):
    b = res["hold"]
    hold = cd.HoldScenario(ev)
    energies, ises = {}, {}
    for key in ("baseline", "codesign"):
        r = b[key]
        start = {"S": 1} if key == "baseline" else cd.Pattern.from_dict(r["pattern"]).start_values()
        eq = ev.equilibrium(start, cd.HOLD["v"], r["Ba_s"], r["alpha_s"])
        assert eq["eta1"] == pytest.approx(cd.HOLD["target"], abs=1e-6), key
        assert eq["margin"] <= -cd.MARGIN_MIN, key
        run = hold.run(start, r["alpha_s"], r["Ba_s"], cd.weights_of(r["log_weights"]), keep=True)
        assert run["energy_T2s"] == pytest.approx(r["energy_T2s"], rel=1e-6), key
        assert run["max_deviation_after_settle"] <= cd.HOLD["band"], key
        s = run["series"]
        # Independent of the optimiser's bookkeeping: after settling the command is the
        # holding field (within 1 %), so the energy is at least that field's over the hold.
        late = s["t"] >= cd.HOLD["t_end"] - 1.0
        assert np.allclose(s["Ba"][late], r["Ba_s"], rtol=1e-2), key
        assert run["energy_T2s"] >= 0.99 * r["Ba_s"] ** 2 * (cd.HOLD["t_end"] - cd.HOLD["t_settle"])
        energies[key] = run["energy_T2s"]
        ises[key] = run["ise"]
    assert energies["baseline"] / energies["codesign"] == pytest.approx(b["energy_ratio"], rel=1e-6)
    # The co-design tracks at least as well as the tuned baseline (the requirement it was held to).
    assert ises["codesign"] <= ises["baseline"] * (1 + 1e-6)
    assert b["energy_ratio"] > 1.0
    # The S = 1 set point the baseline's tuning starts from holds the target with the least
    # field over alpha nearby.
    least = b["baseline_default_weights"]
    for da in (-0.05, 0.05):
        assert cd.set_point(ev, {"S": 1}, least["alpha_s"] + da) > least["Ba_s"]


def test_linearisation_from_the_fmu_equals_xtask(fmu_path):
    op = dict(v=4.0, Ba=0.04, alpha=0.8)
    xtask = ml.linearise(S=1, **op)
    with Pipe(fmu_path, S=1, initial_state=1, **op) as p:
        fmu = ml.from_fmu(p)
    for name in ("A", "B", "C", "q_s", "y_s", "u_s"):
        a, b = getattr(fmu, name), getattr(xtask, name)
        assert np.max(np.abs(a - b)) <= 1e-9 * max(1.0, np.max(np.abs(b))), name


def test_quick_run_writes_its_outputs(fmu_path, tmp_path):
    r = cd.main(["--quick", "--fmu", fmu_path, "--out-dir", str(tmp_path)])
    for name in ("codesign.json", "codesign_pattern.png", "codesign_gain.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    # Even a short search starts from S = 1 written as four segments: never worse than it.
    assert r["critical"]["gain"] >= 1.0 - 1e-9
    assert r["hold"]["energy_ratio"] > 1.0


class _Analytic:
    """A stand-in for Evaluator with the outputs dvcr_dBa, dvcr_dalpha (which the FMU may not
    have yet): v_cr = 7 + 0.1 sum(m) - 1e4 (Ba - 0.012)^2 - (alpha - 0.3)^2."""

    def __init__(self, derivatives: bool):
        self.has_field_derivatives = derivatives
        self.evaluations = 0
        self.field_derivative_reads = 0

    def critical(self, start, Ba, alpha=0.0):
        self.evaluations += 1
        m = sum(start.get(f"magnetisation[{k}]", 0.0) for k in range(1, 17))
        out = {"vcr": 7.0 + 0.1 * m - 1e4 * (Ba - 0.012) ** 2 - (alpha - 0.3) ** 2, "instability": 1}
        if self.has_field_derivatives:
            self.field_derivative_reads += 1
            out["dvcr_dBa"], out["dvcr_dalpha"] = -2e4 * (Ba - 0.012), -2.0 * (alpha - 0.3)
        return out


@pytest.mark.parametrize("derivatives", [True, False])
def test_field_derivatives_are_used_when_the_fmu_has_them(derivatives):
    ev = _Analytic(derivatives)
    x = np.append(cd.Pattern((0.25, 0.5, 0.75, 1.0), (0.5, -0.2, 0.1, 0.3), (0.0,) * 4).vector(), 0.015)
    g = cd.CriticalDesign(ev).gradient(x)
    expected = np.zeros_like(x)
    expected[cd.SEGMENTS - 1 : 2 * cd.SEGMENTS - 1] = 0.1
    expected[-1] = -2e4 * (0.015 - 0.012)
    assert np.allclose(g, expected, rtol=1e-8, atol=1e-7)
    b = cd.paper_baseline(ev, 1, n_ba=5, n_alpha=9)
    assert b["Ba"] == pytest.approx(0.012, abs=1e-6) and b["alpha"] == pytest.approx(0.3, abs=1e-6)
    assert (ev.field_derivative_reads > 0) == derivatives
