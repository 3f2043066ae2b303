"""MagPipe3.fmu (FMI 3.0) against MagPipe.fmu (FMI 2.0): both are thin layers over one instance,
so with the same settings every trace must agree to 1e-12 (in fact bit for bit), in
co-simulation and in Model Exchange; arrays, Int32/Int64 and FMU states as FMI 3.0 has them;
bad calls answered with fmi3Error and a message."""

import os
import pathlib
import shutil
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU3 = pathlib.Path(os.environ.get("MAGPIPE_FMU3", ROOT / "target" / "fmu" / "MagPipe3.fmu"))
SCENE = {"v": 8.0, "initial_perturbation": 0.01}


@pytest.fixture(scope="module")
def fmu3():
    if not FMU3.is_file():
        pytest.fail(f"{FMU3} is missing: build it with `cargo xtask fmu --fmi3`")
    return str(FMU3)


@pytest.fixture(scope="module")
def md3(fmu3):
    return read_model_description(fmu3)


@pytest.fixture
def slave3(fmu3, md3, tmp_path):
    d = extract(fmu3, unzipdir=str(tmp_path / "u"))
    messages = []
    s = FMU3Slave(guid=md3.guid, unzipDirectory=d, modelIdentifier=md3.coSimulation.modelIdentifier, instanceName="t3")
    s.instantiate(logMessage=lambda env, status, category, message: messages.append((status, message.decode())))
    s.messages = messages
    s.vr = {v.name: v.valueReference for v in md3.modelVariables}
    yield s
    s.freeInstance()
    shutil.rmtree(d, ignore_errors=True)


def test_fmpy_validation_and_the_fmi3_schema(fmu3):
    # validate_fmu reads the description against FMPy's copy of the FMI 3.0 XSD, then checks it.
    assert validate_fmu(fmu3) == []
    from lxml import etree
    import fmpy

    schema = etree.XMLSchema(file=os.path.join(os.path.dirname(fmpy.__file__), "schema", "fmi3", "fmi3ModelDescription.xsd"))
    doc = etree.fromstring(zipfile.ZipFile(fmu3).read("modelDescription.xml"))
    assert schema.validate(doc), schema.error_log


def test_variables_as_fmi3_declares_them(fmu3, md3):
    assert md3.fmiVersion == "3.0"
    assert "binaries/x86_64-linux/MagPipe3.so" in zipfile.ZipFile(fmu3).namelist()
    by = {v.name: v for v in md3.modelVariables}
    assert by["time"].causality == "independent"
    assert (by["shape_x"].type, [int(d.start) for d in by["shape_x"].dimensions]) == ("Float64", [21])
    assert [int(d.start) for d in by["q"].dimensions] == [3] and by["der(p)"].derivative is by["p"]
    assert (by["S"].type, by["model"].type, by["flow_impulse"].type) == ("Int32", "Enumeration", "Boolean")
    assert (by["Ba"].unit, by["stability_margin"].unit) == ("T", "1/s")
    # The value reference of an array is that of its first element in the FMI 2.0 FMU.
    md2 = read_model_description(str(ROOT / "target" / "fmu" / "MagPipe.fmu"))
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    assert by["shape_y"].valueReference == vr2["shape_y[0]"] and by["q"].valueReference == vr2["q[1]"]


@pytest.mark.parametrize("fmi_type,solver", [("CoSimulation", None), ("ModelExchange", "CVode")])
@pytest.mark.parametrize("settings", [{}, {"solver": 3, "tolerance": 1e-8}])
def test_same_traces_as_the_fmi2_fmu(fmu3, fmi_type, solver, settings):
    """20 s of the v = 8 flutter onset, eta1 and the shape, in both FMUs with the same settings."""
    kw = dict(fmi_type=fmi_type, stop_time=20.0, output_interval=0.05, start_values={**SCENE, **settings})
    if solver:
        kw["solver"] = solver
    r2 = simulate_fmu(str(ROOT / "target" / "fmu" / "MagPipe.fmu"), output=["eta1", "shape_y[20]"], **kw)
    r3 = simulate_fmu(fmu3, output=["eta1", "shape_y"], **kw)
    assert len(r2) == len(r3) == 401
    assert np.max(np.abs(r3["eta1"])) > 0.05  # the pipe moves
    assert np.max(np.abs(r2["eta1"] - r3["eta1"])) <= 1e-12
    assert np.max(np.abs(r2["shape_y[20]"] - r3["shape_y"][:, 20])) <= 1e-12


def test_state_round_trip_continues_bit_identically(slave3):
    s, vr = slave3, slave3.vr
    s.setFloat64([vr["v"], vr["initial_perturbation"]], [8.0, 0.01])
    s.enterInitializationMode()
    s.exitInitializationMode()
    t, h = 0.0, 0.05
    for _ in range(40):
        s.doStep(t, h)
        t += h
    blob = s.serializeFMUState(s.getFMUState())
    ahead = []
    for k in range(40):
        s.doStep(t + k * h, h)
        ahead.append(s.getFloat64([vr["eta1"], vr["q"]], nValues=4))
    state = s.deserializeFMUState(blob)
    s.setFMUState(state)
    again = []
    for k in range(40):
        s.doStep(t + k * h, h)
        again.append(s.getFloat64([vr["eta1"], vr["q"]], nValues=4))
    assert ahead == again


def test_enumerations_are_int64_and_integers_int32(slave3):
    s, vr = slave3, slave3.vr
    s.setInt64([vr["model"], vr["solver"]], [1, 3])
    s.setInt32([vr["N"]], [4])
    assert s.getInt64([vr["model"], vr["solver"]]) == [1, 3] and s.getInt32([vr["N"]]) == [4]
    with pytest.raises(Exception):
        s.getInt32([vr["model"]])  # an Enumeration is not an Int32
    assert any("no Int32 variable has value reference" in m for _, m in s.messages)


def test_adjoint_is_the_transpose_of_the_directional_derivative(fmu3, md3, tmp_path):
    d = extract(fmu3, unzipdir=str(tmp_path / "m"))
    m = FMU3Model(guid=md3.guid, unzipDirectory=d, modelIdentifier=md3.modelExchange.modelIdentifier, instanceName="me")
    m.instantiate()
    vr = {v.name: v.valueReference for v in md3.modelVariables}
    m.setFloat64([vr["v"], vr["Ba"], vr["alpha"], vr["initial_perturbation"]], [6.0, 0.03, 1.0, 0.2])
    m.enterInitializationMode()
    m.exitInitializationMode()
    unknowns, knowns = [vr["der(p)"], vr["eta1"]], [vr["q"], vr["p"], vr["Ba"]]
    n_u, n_k = 3 + 1, 6 + 1
    jac = np.array([m.getDirectionalDerivative(unknowns, knowns, list(e), nSensitivity=n_u) for e in np.eye(n_k)]).T
    adj = np.array([m.getAdjointDerivative(unknowns, knowns, list(e), nSensitivity=n_k) for e in np.eye(n_u)])
    assert np.linalg.norm(jac) > 1.0
    assert np.max(np.abs(adj - jac)) <= 1e-12 * np.max(np.abs(jac))
    # d(eta1)/dBa = 0 (the tip depends on the state only), d(der p)/dBa != 0.
    assert jac[3, 6] == 0.0 and np.max(np.abs(jac[:3, 6])) > 0.0
    m.terminate()
    m.freeInstance()


def test_bad_calls_give_fmi3_error_with_a_message(slave3):
    from fmpy.fmi3 import fmi3Float64, fmi3ValueReference

    s, vr = slave3, slave3.vr
    shape = (fmi3ValueReference * 1)(vr["shape_x"])
    for call, words in [
        (lambda: s.getFloat32([vr["v"]]), "MagPipe has no Float32 variables"),
        (lambda: s.fmi3GetFloat64(s.component, shape, 1, (fmi3Float64 * 5)(), 5), "nValues = 5"),
        (lambda: s.setFloat64([vr["eta1"]], [1.0]), "eta1 cannot be set at all"),
        (lambda: s.enterStepMode(), "hasEventMode = false"),
    ]:
        with pytest.raises(Exception):
            call()
        assert any(words in m for _, m in s.messages), (words, s.messages)
        s.reset()  # back from the error state
    s.setFloat64([vr["v"]], [1.0])


def test_wrong_token_is_refused(fmu3, md3, tmp_path):
    d = extract(fmu3, unzipdir=str(tmp_path / "w"))
    s = FMU3Slave(guid="{not-the-token}", unzipDirectory=d, modelIdentifier="MagPipe3", instanceName="w")
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(logMessage=lambda env, status, category, message: messages.append(message.decode()))
    assert any("does not match this FMU's" in m for m in messages)


def test_the_sensitivity_outputs_are_those_of_the_fmi2_fmu(slave3, slave):
    # dvcr_dBa and dvcr_dalpha (docs/sensitivity.md) come from the same instance code: bit for bit.
    fields = [(10.0, 1.0472), (15.0, 3.141592653589793)]
    s, vr = slave3, slave3.vr
    p_per_ba = s.getFloat64([vr["P_per_Ba"]])[0]
    s.setFloat64([vr["Ba"], vr["alpha"]], [fields[0][0] / p_per_ba, fields[0][1]])
    s.enterInitializationMode()
    s.exitInitializationMode()
    two = slave()
    two.init(Ba=fields[0][0] / p_per_ba, alpha=fields[0][1])
    for p, alpha in fields:
        s.setFloat64([vr["Ba"], vr["alpha"]], [p / p_per_ba, alpha])
        two.set(Ba=p / p_per_ba, alpha=alpha)
        got = s.getFloat64([vr["dvcr_dBa"], vr["dvcr_dalpha"], vr["critical_velocity"]])
        assert got == two.get("dvcr_dBa", "dvcr_dalpha", "critical_velocity") and got[0] != 0.0
