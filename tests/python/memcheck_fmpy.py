"""A full FMPy session with MagPipe.fmu, for valgrind memcheck (tests/python/test_memcheck.py).

Usage: python memcheck_fmpy.py MagPipe.fmu [--lose-an-instance]

1. simulate_fmu, co-simulation: the limit cycle (v = 10, P = 10, alpha = pi/3 from the
   perturbed equilibrium), 300 communication steps of 0.01 s;
2. simulate_fmu, Model Exchange with CVODE, 0.5 s of the same scene;
3. an FMU2Slave driven by hand: 100 steps, fmi2GetFMUstate / fmi2SerializeFMUstate /
   fmi2DeSerializeFMUstate / fmi2SetFMUstate / fmi2FreeFMUstate, a corrupt state buffer and a
   NaN input refused (error paths with their messages), fmi2Reset, a second run, a step that
   fails (fmi2Discard), fmi2Terminate, fmi2FreeInstance.

Prints one line per part; exits non-zero if a result is wrong.

With --lose-an-instance it only loads the library with ctypes, instantiates, drops the pointer
without fmi2FreeInstance and unloads the library: the positive control of the test, a leak that
valgrind must attribute to MagPipe.so.
"""

import math
import shutil
import sys

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

fmu = sys.argv[1]


def lose_an_instance():
    import _ctypes
    import ctypes
    import re
    import tempfile
    import zipfile

    with tempfile.TemporaryDirectory() as d, zipfile.ZipFile(fmu) as z:
        z.extractall(d)
        guid = re.search(rb'guid="([^"]+)"', z.read("modelDescription.xml")).group(1)
        lib = ctypes.CDLL(f"{d}/binaries/linux64/MagPipe.so")
        lib.fmi2Instantiate.restype = ctypes.c_void_p
        c = lib.fmi2Instantiate(b"lost", 1, guid, None, None, 0, 0)
        assert c, "fmi2Instantiate returned NULL"
        del c
        _ctypes.dlclose(lib._handle)
    print("lost one instance")


if sys.argv[2:] == ["--lose-an-instance"]:
    lose_an_instance()
    sys.exit(0)

md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
p_per_ba = float(next(v.start for v in md.modelVariables if v.name == "P_per_Ba"))
scene = {"v": 10.0, "Ba": 10.0 / p_per_ba, "alpha": math.pi / 3, "initial_state": 1, "initial_perturbation": 1e-2}

res = simulate_fmu(fmu, stop_time=3.0, output_interval=0.01, start_values=scene, output=["eta1", "tip_y", "critical_velocity"])
assert len(res) >= 300 and all(math.isfinite(x) for x in res["eta1"]), res
print(f"co-simulation: {len(res)} rows, eta1(3 s) = {res['eta1'][-1]:.6f}")

me = simulate_fmu(fmu, fmi_type="ModelExchange", stop_time=0.5, output_interval=0.01, start_values=scene, output=["eta1"])
assert len(me) >= 50 and all(math.isfinite(x) for x in me["eta1"]), me
print(f"model exchange: {len(me)} rows, eta1(0.5 s) = {me['eta1'][-1]:.6f}")

unzipped = extract(fmu)
s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="memcheck")
s.instantiate(loggingOn=True)


def run(steps):
    s.setReal([vr["v"], vr["Ba"], vr["alpha"], vr["initial_perturbation"]], [10.0, 10.0 / p_per_ba, math.pi / 3, 1e-2])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(steps):
        s.doStep(currentCommunicationPoint=0.01 * k, communicationStepSize=0.01)
    return s.getReal([vr["eta1"], vr["critical_velocity"]])


first = run(100)
state = s.getFMUstate()
data = s.serializeFMUstate(state)
copy = s.deSerializeFMUstate(data)
s.setFMUstate(copy)
assert s.getReal([vr["eta1"], vr["critical_velocity"]]) == first
corrupt = bytearray(data)
corrupt[len(corrupt) // 2] ^= 0xFF
for bad in (lambda: s.deSerializeFMUstate(bytes(corrupt)), lambda: s.setReal([vr["v"]], [math.nan])):
    try:
        bad()
        raise AssertionError("a bad call was accepted")
    except FMICallException:
        s.setFMUstate(state)
s.freeFMUstate(copy)
s.freeFMUstate(state)
s.reset()
assert run(100) == first, "fmi2Reset gives a fresh instance"
s.reset()
s.setInteger([vr["max_rhs_per_step"]], [200])
try:
    run(2)
    s.doStep(currentCommunicationPoint=0.02, communicationStepSize=5.0)
    raise AssertionError("the work limit did not stop the step")
except FMICallException as e:
    assert e.status == 2, e  # fmi2Discard
s.terminate()
s.freeInstance()
shutil.rmtree(unzipped, ignore_errors=True)
print(f"by hand: eta1 = {first[0]:.6f}, {len(data)}-byte state, errors refused, reset, discard")
