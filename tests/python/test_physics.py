"""Physics through FMPy's simulate_fmu, against the paper and against independent paths."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import ALPHA, P_FIELD

# Paper, limit cycles at v = 10, P = 10, alpha = pi/3 (mu = 5e-3, N = 3): eta1 ranges.
PAPER_RANGES = {1: (-0.54, 0.56), 2: (-0.20, 0.72)}


def initial_outputs(fmu_path, T0, **start_values):
    """The outputs at t = 0 (the initial state)."""
    r = simulate_fmu(fmu_path, stop_time=0.01 * T0, output_interval=0.01 * T0, start_values=start_values)
    return r[0]


def test_critical_velocity_without_field_is_the_papers(fmu_path, T0):
    row = initial_outputs(fmu_path, T0, Ba=0.0)
    assert abs(row["critical_velocity"] - 6.37) <= 0.01
    # Stable at rest, and still at rest: the straight pipe.
    assert row["stability_margin"] < 0
    assert row["eta1"] == 0.0


@pytest.mark.parametrize("S", [1, 2])
def test_limit_cycle_ranges_match_the_paper(fmu_path, T0, Ba10, S):
    # Start in the (unstable) static equilibrium of v = 10 with a small offset of q1 so that
    # flutter grows; 200 tau lets the transient die; the ranges are taken over the last 60 tau
    # sampled every 0.005 tau (the period is about 0.4 tau).
    r = simulate_fmu(
        fmu_path,
        stop_time=200 * T0,
        output_interval=0.005 * T0,
        start_values={"v": 10.0, "Ba": Ba10, "alpha": ALPHA, "S": S, "initial_state": 1, "initial_perturbation": 1e-3},
        output=["eta1", "stability_margin"],
    )
    assert r["stability_margin"][0] > 0, "the equilibrium at v = 10 is unstable"
    tail = r["eta1"][r["time"] >= 140 * T0]
    lo, hi = PAPER_RANGES[S]
    assert abs(tail.min() - lo) <= 0.01, f"S = {S}: min eta1 = {tail.min():.4f}, paper {lo}"
    assert abs(tail.max() - hi) <= 0.01, f"S = {S}: max eta1 = {tail.max():.4f}, paper {hi}"
    # A limit cycle, not a decaying or growing oscillation: the same range in two windows.
    early = r["eta1"][(r["time"] >= 140 * T0) & (r["time"] < 170 * T0)]
    late = r["eta1"][r["time"] >= 170 * T0]
    assert abs(early.max() - late.max()) < 1e-3 and abs(early.min() - late.min()) < 1e-3


def test_deflection_below_v_cr_settles_on_the_static_equilibrium(fmu_path, T0, Ba10):
    # Two independent paths to the same static state at v = 4 < v_cr (P = 10, alpha = pi/3):
    # (a) the dynamics from the straight pipe at rest, v ramped from 0 to 4 by an input table,
    #     then held until the motion has died out (mu = 0.5 so that it does within 150 tau);
    # (b) Newton's method on the static equations (initial_state = 1), read at t = 0.
    mu, v = 0.5, 4.0
    t = np.array([0.0, 20 * T0, 150 * T0])
    table = np.array(list(zip(t, [0.0, v, v])), dtype=[("time", float), ("v", float)])
    common = {"Ba": Ba10, "alpha": ALPHA, "mu": mu}
    dyn = simulate_fmu(fmu_path, stop_time=150 * T0, output_interval=0.05 * T0, input=table, start_values=common)
    static = initial_outputs(fmu_path, T0, v=v, initial_state=1, **common)
    assert static["stability_margin"] < 0 and dyn["critical_velocity"][-1] > v
    end = dyn[-1]
    assert static["eta1"] > 0.1, "the field deflects the pipe"
    names = ["zeta1", "eta1", "theta1", "tip_x", "tip_y"] + [f"shape_y[{k}]" for k in range(21)]
    for name in names:
        assert abs(end[name] - static[name]) < 1e-6, f"{name}: dynamics {end[name]}, statics {static[name]}"
    # Settled: the last 10 tau do not move.
    last = dyn["eta1"][dyn["time"] >= 140 * T0]
    assert np.ptp(last) < 1e-7


def test_stability_margin_changes_sign_at_the_critical_velocity(fmu_path, T0, Ba10):
    # critical_velocity (a scan plus bisection) and stability_margin (eigenvalues at one v) are
    # computed separately: the margin must change sign across the reported v_cr.
    base = {"Ba": Ba10, "alpha": ALPHA}
    vcr = initial_outputs(fmu_path, T0, **base)["critical_velocity"]
    assert 5.0 < vcr < 9.0
    below = initial_outputs(fmu_path, T0, v=vcr - 0.02, **base)["stability_margin"]
    above = initial_outputs(fmu_path, T0, v=vcr + 0.02, **base)["stability_margin"]
    assert below < 0 < above


def test_flow_staircase_with_impulses_converges_to_the_ramp(slave, T0, Ba10):
    # v ramped from 0 to 6 (below v_cr) over 30 tau: as a ramp inside each step
    # (fmi2SetRealInputDerivatives, dv/dt in 1/s), and as a staircase of jumps between steps.
    # With the flow impulse of each jump, the staircase is the exact response to a staircase
    # input and converges to the ramp at first order in the step; without it the dv/dtau term
    # is missing altogether and the difference does not vanish. (FMPy 0.3.32's
    # simulate_fmu(set_input_derivatives=True) assumes nine continuous inputs, so the master
    # loop is written out here.)
    rate = 6.0 / (30 * T0)

    def run(mode, dtau):
        h, n, every = dtau * T0, int(round(30 / dtau)), int(round(0.04 / dtau))
        s = slave()
        s.init(Ba=Ba10, alpha=ALPHA, initial_state=1, flow_impulse=(mode != "no impulse"))
        eta = []
        for k in range(n):
            s.set(v=rate * k * h)
            if mode == "ramp":
                s.fmu.setRealInputDerivatives([s.vr["v"]], [1], [rate])
            s.step(h)
            if (k + 1) % every == 0:
                eta.append(s.get("eta1")[0])
        if mode == "ramp":
            # v moved along its ramp inside the last step.
            assert abs(s.get("v")[0] - rate * n * h) < 1e-12
        return np.array(eta)

    err = {}
    for dtau in (0.02, 0.01):
        ramp = run("ramp", dtau)
        assert ramp[0] > 0.1
        err[dtau] = np.abs(run("stairs", dtau) - ramp).max()
    assert 1.8 < err[0.02] / err[0.01] < 2.2, err
    without = np.abs(run("no impulse", 0.01) - run("ramp", 0.01)).max()
    assert without > 3 * err[0.01], (without, err)


def test_slow_flow_sweep_follows_the_static_branch_then_flutters(fmu_path, T0, Ba10):
    # The demo scene: field on (P = 10, alpha = pi/3), at rest in its equilibrium, v from 0 to 10
    # over 60 s, through v_cr. Below v_cr the pipe follows the static equilibrium of the
    # instantaneous v (Newton, initial_state = 1); above it, flutter.
    table = np.array([(0.0, 0.0, Ba10, ALPHA), (60.0, 10.0, Ba10, ALPHA)], dtype=[("time", float), ("v", float), ("Ba", float), ("alpha", float)])
    start = {"Ba": Ba10, "alpha": ALPHA, "initial_state": 1}
    r = simulate_fmu(fmu_path, stop_time=60.0, output_interval=0.01, input=table, start_values=start)
    for name in r.dtype.names:
        assert np.all(np.isfinite(r[name])), name
    vcr = r["critical_velocity"][0]
    t_cr = 60.0 * vcr / 10.0
    margin_before = r["stability_margin"][r["time"] < t_cr - 0.5]
    margin_after = r["stability_margin"][r["time"] > t_cr + 0.5]
    assert margin_before.max() < 0 < margin_after.min()
    for t in (10.0, 25.0, 35.0):
        i = int(round(t / 0.01))
        static = initial_outputs(fmu_path, T0, v=10.0 * r["time"][i] / 60.0, **start)
        assert abs(r["eta1"][i] - static["eta1"]) < 5e-3, (t, r["eta1"][i], static["eta1"])
    after = r["eta1"][r["time"] > 55]
    assert np.ptp(after) > 0.5, "flutter after v_cr"
