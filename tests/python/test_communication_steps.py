"""The communication step does not change the answer (docs/integrators.md, "Warm stepping"):
through FMPy, 5 tau of the flutter onset (v = 10, P = 10, alpha = pi/3, from the straight pipe
perturbed by 1e-3) stepped at h = 0.001 tau gives, at every 0.5 tau, the trace stepped at
h = 0.5 tau, for each solver at the FMU's default tolerance (1e-6). The integrator stays warm:
both runs take the same internal steps, so the samples agree to rounding (the sample times
differ by the rounding of 500 additions), far inside what a restart at every call would give
(the tolerance's reach, 1e-6 and more, shown by the staircase of the same run below)."""

import math

import pytest

from conftest import ALPHA

SOLVERS = {0: "auto", 1: "rk4", 2: "dopri5", 3: "radau5", 4: "dop853"}
SPAN, SAMPLE = 5.0, 0.5
OUT = ("eta1", "zeta1", "theta1")


def trace(slave, T0, Ba10, solver, h_tau, kick=False):
    s = slave()
    s.init(v=10.0, Ba=Ba10, alpha=ALPHA, solver=solver, initial_perturbation=1e-3)
    every = round(SAMPLE / h_tau)
    rows = []
    for k in range(round(SPAN / h_tau)):
        if kick:
            # A jump of alpha by rounding-level amounts each call: a discontinuity to the FMU
            # only if it is more than rounding (64 ulp); here 1e-9 rad, so every call restarts.
            s.set(alpha=ALPHA + (1e-9 if k % 2 else 0.0))
        s.step(h_tau * T0)
        if (k + 1) % every == 0:
            rows.append(s.get(*OUT))
    assert not any(status >= 2 for status, _, _ in s.messages), s.text()
    return rows


@pytest.mark.parametrize("solver", sorted(SOLVERS), ids=list(SOLVERS.values()))
def test_small_communication_steps_give_the_trace_of_large_ones(slave, T0, Ba10, solver):
    coarse = trace(slave, T0, Ba10, solver, 0.5)
    fine = trace(slave, T0, Ba10, solver, 0.001)
    assert len(coarse) == len(fine) == round(SPAN / SAMPLE)
    worst = max(abs(a - b) for rc, rf in zip(coarse, fine) for a, b in zip(rc, rf))
    scale = max(abs(x) for r in coarse for x in r)
    assert scale > 1e-3  # the pipe moves: the flutter grows from the perturbation
    # Rounding of the sample times (|dtau| < 1e-11) times slopes of order 10, with margin.
    print(f"{SOLVERS[solver]}: {worst:.2e} (scale {scale:.3f})")
    assert worst <= 1e-9, f"{SOLVERS[solver]}: h = 0.001 and h = 0.5 tau differ by {worst:.2e}"


def test_a_restart_at_every_call_would_be_visible(slave, T0, Ba10):
    # The contrast that makes the test above meaningful: the same run with an input jump at
    # every call (1e-9 rad, above rounding) restarts the integrator 500 times per sample; its
    # trace differs from the coarse one by far more than rounding, though by no more than the
    # tolerance's reach plus the jumps' own effect.
    coarse = trace(slave, T0, Ba10, 0, 0.5)
    kicked = trace(slave, T0, Ba10, 0, 0.001, kick=True)
    worst = max(abs(a - b) for rc, rf in zip(coarse, kicked) for a, b in zip(rc, rf))
    print(f"restarting at every call: {worst:.2e}")
    assert 1e-8 < worst < 1e-3, worst
    assert math.isfinite(worst)
