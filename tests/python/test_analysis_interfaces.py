"""The analysis outputs are the same in every interface: read at every communication point of a
field sweep (P 2 -> 12 at v = 3, alpha = 2) and of a flow ramp through v_cr, the FMI 2.0 and
FMI 3.0 co-simulation FMUs and Model Exchange (FMPy's CVODE, outputs read between its steps)
give the same critical_velocity, stability_margin, instability, stable_equilibria,
critical_velocity_error and tip_error, equal to a fresh instance's at the same inputs; after an
FMU state is restored (the trackers start afresh) too.

Tolerances: critical_velocity and its error 1e-6 (the path bisects v_cr to 1e-7, the trackers
solve it to about 1e-10), stability_margin and tip_error 1e-8 (relative to 1), integers exactly;
FMI 2 and FMI 3 co-simulation bit for bit (the same code on the same inputs).
"""

import math
import os
import pathlib

import numpy as np
import pytest
from fmpy import simulate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU3 = pathlib.Path(os.environ.get("MAGPIPE_FMU3", ROOT / "target" / "fmu" / "MagPipe3.fmu"))

REALS = ["critical_velocity", "stability_margin", "critical_velocity_error", "tip_error"]
INTEGERS = ["instability", "stable_equilibria"]
TOL = {"critical_velocity": 1e-6, "critical_velocity_error": 1e-6, "stability_margin": 1e-8, "tip_error": 1e-8}


def scene(name, ppb):
    if name == "field sweep":
        sig = np.array([(0.0, 3.0, 2 / ppb, 2.0), (2.0, 3.0, 12 / ppb, 2.0)], dtype=[("time", float), ("v", float), ("Ba", float), ("alpha", float)])
    else:
        sig = np.array([(0.0, 5.0, 10 / ppb, math.pi / 3), (2.0, 9.0, 10 / ppb, math.pi / 3)], dtype=[("time", float), ("v", float), ("Ba", float), ("alpha", float)])
    return sig, {"v": sig["v"][0], "Ba": sig["Ba"][0], "alpha": sig["alpha"][0]}


def fresh(fmu, inputs):
    r = simulate_fmu(fmu, stop_time=0.0, output_interval=1.0, start_values=inputs, output=REALS + INTEGERS)
    return {k: r[k][0] for k in REALS + INTEGERS}


def compare(a, b, what):
    for k in REALS:
        assert abs(a[k] - b[k]) <= TOL[k], f"{what}: {k} {a[k]} against {b[k]}"
    for k in INTEGERS:
        assert a[k] == b[k], f"{what}: {k} {a[k]} against {b[k]}"


def points(name):
    """(v, P, alpha) of 25 communication points of the scene."""
    if name == "field sweep":
        return [(3.0, 2.0 + 10.0 * k / 24, 2.0) for k in range(25)]
    return [(5.0 + 4.0 * k / 24, 10.0, math.pi / 3) for k in range(25)]


def read(get_real, get_integer, vr):
    reals = get_real([vr[k] for k in REALS])
    ints = get_integer([vr[k] for k in INTEGERS])
    return dict(zip(REALS, reals)) | dict(zip(INTEGERS, ints))


@pytest.mark.parametrize("name", ["field sweep", "flow ramp"])
def test_co_simulation_fmi2_fmi3_and_model_exchange_agree_with_fresh_instances(fmu_path, md, unzipped, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    if not FMU3.is_file():
        pytest.fail(f"{FMU3} is missing: build it with `cargo xtask fmu --fmi3`")
    ppb = 241.358611401
    vr = {v.name: v.valueReference for v in md.modelVariables}
    md3 = read_model_description(str(FMU3))
    vr3 = {v.name: v.valueReference for v in md3.modelVariables}
    cs = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    me = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    cs3 = FMU3Slave(guid=md3.guid, unzipDirectory=extract(str(FMU3)), modelIdentifier=md3.coSimulation.modelIdentifier, instanceName="cs3")
    (v0, p0, a0) = points(name)[0]
    for f, ids in ((cs, vr), (me, vr)):
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.setReal([ids["v"], ids["Ba"], ids["alpha"]], [v0, p0 / ppb, a0])
        f.enterInitializationMode()
        f.exitInitializationMode()
    cs3.instantiate()
    cs3.enterInitializationMode(startTime=0.0)
    cs3.setFloat64([vr3["v"], vr3["Ba"], vr3["alpha"]], [v0, p0 / ppb, a0])
    cs3.exitInitializationMode()
    me.enterContinuousTimeMode()
    t = 0.0
    for k, (v, p, alpha) in enumerate(points(name)):
        inputs = [v, p / ppb, alpha]
        # Each interface is given the point's inputs and read there (Model Exchange between steps
        # of its master: at a time, without integrating; the analysis depends on the inputs).
        cs.setReal([vr["v"], vr["Ba"], vr["alpha"]], inputs)
        cs.doStep(t, 0.02)
        cs3.setFloat64([vr3["v"], vr3["Ba"], vr3["alpha"]], inputs)
        cs3.doStep(t, 0.02)
        t += 0.02
        me.setTime(t)
        me.setReal([vr["v"], vr["Ba"], vr["alpha"]], inputs)
        a = read(cs.getReal, cs.getInteger, vr)
        b = read(cs3.getFloat64, cs3.getInt32, vr3)
        c = read(me.getReal, me.getInteger, vr)
        assert a == b, f"{name} point {k}: FMI 2 {a} against FMI 3 {b}"
        f = fresh(fmu_path, {"v": v, "Ba": p / ppb, "alpha": alpha})
        compare(a, f, f"{name} point {k} co-simulation")
        compare(c, f, f"{name} point {k} Model Exchange")
    for f in (cs, me, cs3):
        f.terminate()
        f.freeInstance()


def test_a_restored_state_gives_the_same_analysis(slave):
    s = slave()
    ppb = 241.358611401
    s.init(Ba=10 / ppb, alpha=math.pi / 3, v=4.0)
    for k in range(10):
        s.set(v=4.0 + 0.1 * k)
        s.step(0.05)
    state = s.fmu.getFMUstate()
    before = s.get(*REALS)
    for k in range(10):
        s.set(v=5.0 + 0.2 * k, Ba=(10 + k) / ppb)
        s.step(0.05)
    s.fmu.setFMUstate(state)
    after = s.get(*REALS)
    for n, a, b in zip(REALS, before, after):
        assert abs(a - b) <= TOL[n], f"{n}: {a} before, {b} after the restore"
    s.fmu.freeFMUstate(state)
