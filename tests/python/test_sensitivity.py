"""dvcr_dBa and dvcr_dalpha through FMPy (docs/sensitivity.md): the FMU's derivatives of
critical_velocity against central differences of critical_velocity read from the same FMU.

The FMU locates a flutter crossing to 1e-7 in v (Illinois regula falsi), so a difference of
critical_velocity with step h carries up to about 1e-7 / h of noise: at a flutter point the
bound is 1e-6 relative plus that noise (about 1e-4 relative with the steps used); at a fold the
FMU's v_cr is exact to about 1e-11 and the bound is 1e-6 relative. The library's derivatives are
checked to 1e-6 against differences of exactly located crossings in tests/physics_sensitivity.rs.
"""

import math

import pytest


def P(start, p):
    """Ba (T) of the magnetic load P."""
    return p / start["P_per_Ba"]


def critical(s, Ba, alpha):
    s.set(Ba=Ba, alpha=alpha)
    return s.get("critical_velocity")[0]


def differences(s, Ba, alpha, hB, ha):
    """Central differences of critical_velocity in Ba and alpha with steps h and 2h."""
    out = []
    for k in (1, 2):
        dB = (critical(s, Ba + k * hB, alpha) - critical(s, Ba - k * hB, alpha)) / (2 * k * hB)
        da = (critical(s, Ba, alpha + k * ha) - critical(s, Ba, alpha - k * ha)) / (2 * k * ha)
        out.append((dB, da))
    return out


FOUR_SEGMENTS = dict(
    magnetisation_segments=4,
    **{f"segment_end[{k + 1}]": e for k, e in enumerate([0.23, 0.51, 0.74, 1.0])},
    **{f"magnetisation[{k + 1}]": m for k, m in enumerate([1.0, -0.7, 1.3, -0.4])},
    **{f"magnetisation_angle[{k + 1}]": a for k, a in enumerate([0.0, 0.3, -0.5, 1.1])},
)


@pytest.mark.parametrize(
    "p, alpha, params, kind",
    [
        (10.0, math.pi / 3, {}, 1),  # S = 1, the paper's scene: flutter on the buckled branch
        (5.0, 1.0, {"S": 2}, 1),
        (6.0, 0.8, FOUR_SEGMENTS, 1),  # four unequal segments with directions
        (35.0, math.pi / 2, {}, 2),  # S = 1: the buckled branch folds with nothing stable past it
        (15.0, math.pi, {}, 2),  # the same, mirror-symmetric: a kink in alpha (dvcr_dalpha = 0)
    ],
)
def test_the_derivatives_match_central_differences_of_critical_velocity(slave, start, vrs, p, alpha, params, kind):
    s = slave()
    Ba = P(start, p)
    s.init(Ba=Ba, alpha=alpha, **params)
    assert s.fmu.getInteger([vrs["instability"]])[0] == kind
    dB, da = s.get("dvcr_dBa", "dvcr_dalpha")
    # Steps 0.02 in P and 0.005 rad; the differences with h and 2h extrapolated (Richardson,
    # truncation h^4). Noise: each critical_velocity within 5e-8 of the crossing (flutter), which
    # the extrapolation turns into at most 1.5 * 5e-8 / h; at a fold the rounding, 1e-14 / h.
    hB, ha = P(start, 0.02), 0.005
    (fB, fa), (fB2, fa2) = differences(s, Ba, alpha, hB, ha)
    for got, fd, fd2, h in [(dB, fB, fB2, hB), (da, fa, fa2, ha)]:
        extrapolated = (4 * fd - fd2) / 3
        noise = 1e-7 / h if kind == 1 else 1e-14 / h
        bound = 1e-6 * abs(extrapolated) + noise
        error = abs(got - extrapolated)
        print(f"P = {p}, alpha = {alpha:.4f}: {got:.9e} against {extrapolated:.9e}: relative error {error / max(abs(extrapolated), 1e-300):.1e}, bound {bound:.1e}")
        assert error <= bound, (got, extrapolated, fd, fd2, bound)


def test_a_kink_of_a_mirror_symmetric_field_is_reported_as_zero_and_explained(slave, start):
    # S = 1, alpha = pi, P = 15: the rule buckles to eta1 > 0; alpha = pi +- h buckle to either
    # side, so v_cr is even in alpha - pi with one-sided slopes -+2.43: dvcr_dalpha = 0.
    s = slave(logging_on=True)
    s.fmu.setDebugLogging(True, ["logSolver"])
    s.init(Ba=P(start, 15.0), alpha=math.pi)
    assert s.get("dvcr_dalpha")[0] == 0.0 and s.get("dvcr_dBa")[0] > 0
    assert "kink in alpha" in s.text() and "2.427" in s.text()


def test_stable_to_the_end_of_the_scan_gives_zero_and_says_why(slave, start, vrs):
    # S = 1, alpha = 0, P = 1000 (a strong field along the pipe): stable up to v = 30, where
    # critical_velocity is 30 for every nearby field, so both derivatives are 0.
    s = slave(logging_on=True)
    s.fmu.setDebugLogging(True, ["logSolver"])
    s.init(P_per_Ba=1000.0 / 0.05, Ba=0.05, alpha=0.0)
    assert s.get("critical_velocity")[0] == 30.0
    assert s.fmu.getInteger([vrs["instability"]])[0] == 0
    assert s.get("dvcr_dBa", "dvcr_dalpha") == [0.0, 0.0]
    assert "dvcr_dBa and dvcr_dalpha are 0" in s.text()


def test_the_outputs_follow_the_field_and_are_units_per_tesla(slave, start):
    # dvcr_dBa is P_per_Ba dv_cr/dP: doubling P_per_Ba at the same P halves Ba's step and doubles it.
    a, b = slave(), slave()
    a.init(Ba=P(start, 10.0), alpha=math.pi / 3)
    b.init(P_per_Ba=2 * start["P_per_Ba"], Ba=P(start, 10.0) / 2, alpha=math.pi / 3)
    assert a.get("critical_velocity") == b.get("critical_velocity")
    assert abs(b.get("dvcr_dBa")[0] - 2 * a.get("dvcr_dBa")[0]) <= 1e-12 * abs(a.get("dvcr_dBa")[0])
    # A new field gives new values; the old field the old ones again (a function of the inputs).
    first = a.get("dvcr_dBa", "dvcr_dalpha")
    a.set(alpha=1.3)
    moved = a.get("dvcr_dBa", "dvcr_dalpha")
    a.set(alpha=math.pi / 3)
    assert moved != first and a.get("dvcr_dBa", "dvcr_dalpha") == first
