"""The branch rule through FMPy (docs/physics.md, "Branches of equilibria"): the buckled pipe at
alpha = pi, both sides of the buckle, the Integer outputs, and outputs independent of history."""

import math

from fmpy import simulate_fmu


def P(start, p):
    """Ba (T) of the magnetic load P."""
    return p / start["P_per_Ba"]


def outputs(slave, names, **values):
    s = slave(logging_on=True)
    s.init(**values)
    reals = dict(zip(names, s.get(*names)))
    ints = s.fmu.getInteger([s.vr["instability"], s.vr["stable_equilibria"]])
    return s, reals, ints


def test_buckled_at_rest_past_the_branch_point_with_a_flutter_point_above(slave, start):
    # S = 1, alpha = pi, P = 10: the straight pipe buckles at rest (branch point P = 7.45), the
    # buckled pipe restabilises into the straight one at v = 2.10, which flutters at v = 3.52.
    names = ["eta1", "critical_velocity", "stability_margin"]
    s, r, (instability, stable) = outputs(slave, names, Ba=P(start, 10.0), alpha=math.pi, initial_state=1)
    assert abs(r["critical_velocity"] - 3.5229) < 1e-3, r
    assert instability == 1, "flutter"
    assert stable == 2, "buckled to either side"
    assert r["eta1"] > 0.7 and r["stability_margin"] < 0, r
    assert "no stable" not in s.text()
    # buckling_side = -1: the mirror image, the same stability outputs.
    _, m, (instability_m, stable_m) = outputs(slave, names, Ba=P(start, 10.0), alpha=math.pi, initial_state=1, buckling_side=-1)
    assert abs(m["eta1"] + r["eta1"]) < 1e-12
    # (the mirrored path's root finder rounds differently: within its tolerance 1e-7)
    assert abs(m["critical_velocity"] - r["critical_velocity"]) < 2e-7 and (instability_m, stable_m) == (instability, stable)


def test_a_fold_with_nothing_stable_reports_divergence(slave, start):
    # P = 15: the buckled branch folds at v = 2.94 where the straight pipe already flutters.
    _, r, (instability, _) = outputs(slave, ["critical_velocity"], Ba=P(start, 15.0), alpha=math.pi)
    assert abs(r["critical_velocity"] - 2.9376) < 1e-3, r
    assert instability == 2


def test_initial_state_past_v_cr_starts_in_the_unstable_equilibrium_and_says_so(slave, start):
    # A scene asked for, not a fault: fmi2ExitInitializationMode returns fmi2OK (FMPy would
    # raise on an error, and a strict master on a warning) and says so in logSolver.
    s = slave(logging_on=True)
    s.init(v=10.0, Ba=P(start, 10.0), alpha=math.pi / 3, initial_state=1)
    said = [(status, category) for status, category, m in s.messages if "no stable static equilibrium is left" in m]
    assert said == [(0, "logSolver")], s.messages
    assert not any(status != 0 for status, _, _ in s.messages), s.messages
    assert s.get("stability_margin")[0] > 0


def test_the_outputs_do_not_depend_on_how_the_inputs_were_reached(slave, start):
    names = ["critical_velocity", "stability_margin"]
    target = dict(v=1.5, Ba=P(start, 12.5), alpha=math.pi)
    fresh = slave()
    fresh.init(**target)
    a = fresh.get(*names)
    a_int = fresh.fmu.getInteger([fresh.vr["instability"], fresh.vr["stable_equilibria"]])
    stepped = slave()
    stepped.init(v=0.0, Ba=P(start, 5.0), alpha=0.0)
    for v, p, alpha in [(0.0, 12.5, 2.0), (3.0, 12.5, 3.5), (4.0, 12.5, math.pi), (2.6, 12.5, math.pi), (1.5, 12.5, math.pi)]:
        stepped.set(v=v, Ba=P(start, p), alpha=alpha)
        stepped.step(0.01)
        stepped.get(*names)
        stepped.fmu.getInteger([stepped.vr["instability"], stepped.vr["stable_equilibria"]])
    b = stepped.get(*names)
    b_int = stepped.fmu.getInteger([stepped.vr["instability"], stepped.vr["stable_equilibria"]])
    assert a[0] == b[0] and abs(a[1] - b[1]) < 1e-9 and a_int == b_int, (a, b, a_int, b_int)


def test_the_quasistatic_rung_snaps_through_the_fold_and_logs_it(slave, start, T0):
    # S = 1, P = 15, v = 1: alpha swept from 2.6 to 4.0 rad in 400 steps of one T0; the pipe
    # snaps from eta1 > 0 to eta1 < 0 past alpha = pi, without an error, and says where.
    s = slave(logging_on=True)
    s.init(model=3, v=1.0, Ba=P(start, 15.0), alpha=2.6, initial_state=1)
    first = s.get("eta1")[0]
    n = 400
    for k in range(1, n + 1):
        s.set(alpha=2.6 + 1.4 * k / n)
        s.step(T0)
    assert first > 0.5 and s.get("eta1")[0] < -0.5
    assert "snapped" in s.text() and "alpha = 3." in s.text(), s.text()[-500:]


def test_inputs_outside_the_validated_ranges_warn_once_at_the_steps_that_use_them(slave, start):
    s = slave(logging_on=True)
    s.init()
    s.messages.clear()
    s.set(v=-1.0)
    assert all(status == 0 for status, _, _ in s.messages), "a set call never warns"
    s.step(0.01)
    s.set(v=-2.0)  # the same excursion: no second message
    s.step(0.01)
    s.set(Ba=10.0)  # 10 mT typed as tesla
    s.step(0.01)
    warnings = [m for status, _, m in s.messages if status == 1]
    text = "\n".join(warnings)
    assert len(warnings) == 2, warnings
    assert text.count("outside the validated range [0, 20]") == 1 and "aspirating" in text
    assert "outside the validated |P| <= 100" in text and "10 mT would be Ba = 0.01" in text
