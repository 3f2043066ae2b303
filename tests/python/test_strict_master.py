"""A strict master: a co-simulation loop on FMPy's low-level API (fmpy.fmi2.FMU2Slave,
fmpy.fmi3.FMU3Slave) that raises on any status other than OK from any FMI call, as strict
importers do (fmusim, the Modelica Association's reference importer, stops at a warning). It runs
the README's scene (initial_state = 1 past v_cr), the demo's flow ramp (examples/demo.py) and the
default scene through MagPipe.fmu and MagPipe3.fmu, every output read at every point, and the
start values and the README's scene through MagPipePhysical.fmu and MagPipePhysical3.fmu."""

import math
import os
import pathlib
from ctypes import c_int

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions
from fmpy.fmi1 import calloc, free
from fmpy.fmi3 import FMU3Slave

import conftest
from conftest import ALPHA, ROOT
from test_physical import scales

FMUS = {
    "MagPipe.fmu": pathlib.Path(os.environ.get("MAGPIPE_FMU", ROOT / "target" / "fmu" / "MagPipe.fmu")),
    "MagPipe3.fmu": pathlib.Path(os.environ.get("MAGPIPE_FMU3", ROOT / "target" / "fmu" / "MagPipe3.fmu")),
    "MagPipePhysical.fmu": pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU", ROOT / "target" / "fmu" / "MagPipePhysical.fmu")),
    "MagPipePhysical3.fmu": pathlib.Path(os.environ.get("MAGPIPE_PHYSICAL_FMU3", ROOT / "target" / "fmu" / "MagPipePhysical3.fmu")),
}
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class NotOK(AssertionError):
    pass


def strict(cls):
    """`cls` whose every FMI call that returns a status raises NotOK unless it is OK (its name
    keeps cls's prefix: FMPy loads the functions of the FMI version the class name starts with)."""

    def _call(self, fname, *args):
        f = self._functions[fname]
        res = f(*args)
        if f.restype == c_int and res != 0:
            said = "\n".join(f"[{STATUS[s] if 0 <= s < len(STATUS) else s}] {m}" for s, m in self.messages)
            raise NotOK(f"{fname} returned {STATUS[res] if 0 <= res < len(STATUS) else res}; the FMU said:\n{said}")
        return res

    return type(cls.__name__ + "Strict", (cls,), {"_call": _call})


class Master:
    """One strict co-simulation instance: set, step, read every output."""

    def __init__(self, path, tmp_path):
        if not path.is_file():
            pytest.fail(f"{path} is missing: build it with `cargo xtask fmu` (--fmi3, --physical)")
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        unzipped = extract(str(path), unzipdir=str(tmp_path / path.stem))
        kw = dict(guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="strict")
        self.by = {v.name: v for v in self.md.modelVariables}
        if self.fmi3:
            self.fmu = strict(FMU3Slave)(**kw)
            self.fmu.messages = []
            self.fmu.instantiate(loggingOn=True, logMessage=lambda env, status, category, message: self.fmu.messages.append((status, message.decode())))
        else:
            # The messages through conftest's one logger proxy of the process (see there).
            self.fmu = strict(FMU2Slave)(**kw)
            self.fmu.messages = []
            conftest.register_logger()
            key = 10_000 + id(self) % 1_000_000
            conftest._sinks[key] = self._sink = []
            cb = fmi2CallbackFunctions()
            cb.logger = conftest.register_logger.proxy
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            cb.componentEnvironment = key
            self._callbacks = cb
            self.fmu.instantiate(callbacks=cb, loggingOn=True)
            self.fmu.messages = _Messages(self._sink)
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]
        self.time = 0.0
        self.freed = False

    def set(self, **values):
        for name, x in values.items():
            v = self.by[name]
            if v.type in ("Real", "Float64"):
                (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([v.valueReference], [float(x)])
            elif v.type in ("Int64",) or (self.fmi3 and v.type == "Enumeration"):
                self.fmu.setInt64([v.valueReference], [int(x)])
            elif v.type in ("Integer", "Int32", "Enumeration"):
                (self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger)([v.valueReference], [int(x)])
            else:
                raise ValueError(f"{name}: {v.type}")

    def get(self, name):
        v = self.by[name]
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([v.valueReference])[0]

    def read_all(self):
        """Every output, one call per variable: {name: value (a list for an array)}."""
        out = {}
        for v in self.outputs:
            r = [v.valueReference]
            if self.fmi3:
                n = math.prod(int(d.start) for d in v.dimensions) if v.dimensions else 1
                get = {"Float64": self.fmu.getFloat64, "Int32": self.fmu.getInt32, "Int64": self.fmu.getInt64,
                       "Enumeration": self.fmu.getInt64, "Boolean": self.fmu.getBoolean}[v.type]
                x = get(r, n)
                out[v.name] = x if v.dimensions else x[0]
            else:
                get = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger, "Enumeration": self.fmu.getInteger,
                       "Boolean": self.fmu.getBoolean}[v.type]
                out[v.name] = get(r)[0]
        return out

    def init(self, **values):
        if self.fmi3:
            self.set(**values)
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.set(**values)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = 0.0

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def run(self, stop, h, inputs=None):
        """Steps of h to `stop`, every output read at every point (`inputs(t)` set before each step)."""
        rows = [self.read_all()]
        for k in range(int(round(stop / h))):
            if inputs:
                self.set(**inputs(k * h))
            self.step(h)
            rows.append(self.read_all())
        return rows

    def close(self):
        self.fmu.terminate()
        self.free()

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()


class _Messages(list):
    """The sink of conftest's proxy, as (status, message) pairs."""

    def __init__(self, sink):
        super().__init__()
        self._sink = sink

    def __iter__(self):
        return iter([(s, m) for s, _, m in self._sink])


@pytest.fixture
def master(tmp_path):
    made = []

    def make(name):
        m = Master(FMUS[name], tmp_path)
        made.append(m)
        return m

    yield make
    for m in made:
        try:
            m.free()
        except Exception:
            pass


def column(rows, name):
    return np.array([r[name] for r in rows])


def ppb_of(m):
    return m.get("P_per_Ba")


@pytest.mark.parametrize("fmu", ["MagPipe.fmu", "MagPipe3.fmu"])
def test_the_readme_scene_is_all_ok(master, fmu):
    # v = 10 is past v_cr = 7.06 at P = 10, alpha = pi/3: the pipe starts at rest in the unstable
    # equilibrium, as initial_state = 1 asks, and flutters onto the paper's limit cycle.
    m = master(fmu)
    m.init(v=10.0, Ba=10.0 / ppb_of(m), alpha=ALPHA, initial_state=1, initial_perturbation=1e-3)
    rows = m.run(20.0, 0.05)
    m.close()
    eta1 = column(rows, "eta1")
    assert rows[0]["stability_margin"] > 0 and abs(rows[0]["critical_velocity"] - 7.06) < 0.01, rows[0]
    late = eta1[-100:]
    assert late.max() > 0.4 and late.min() < -0.4, (late.min(), late.max())
    assert late.max() < 0.57 and late.min() > -0.55, (late.min(), late.max())
    assert rows[-1]["instability"] == 1 and rows[-1]["modes_used"] == 3
    # initial_state's start in the unstable equilibrium is said in logSolver, with fmi2OK.
    said = [(s, t) for s, t in m.fmu.messages if "no stable static equilibrium is left" in t]
    assert said and all(s == 0 for s, _ in said), list(m.fmu.messages)


@pytest.mark.parametrize("fmu", ["MagPipe.fmu", "MagPipe3.fmu"])
def test_the_demo_scene_is_all_ok(master, fmu):
    # examples/demo.py: P = 10, alpha = pi/3, the pipe in its equilibrium, v ramped from 0 to 10
    # over 60 s (set at each communication point, as FMPy's input table does), through v_cr.
    m = master(fmu)
    m.init(Ba=10.0 / ppb_of(m), alpha=ALPHA, initial_state=1)
    rows = m.run(60.0, 0.1, inputs=lambda t: {"v": 10.0 * t / 60.0})
    m.close()
    eta1, margin = column(rows, "eta1"), column(rows, "stability_margin")
    vcr = rows[0]["critical_velocity"]
    assert abs(vcr - 7.06) < 0.01 and rows[0]["stable_equilibria"] >= 1, rows[0]
    # Static deflection below v_cr (stable, still), flutter past it.
    t_cr = 60.0 * vcr / 10.0
    before = slice(0, int(0.9 * t_cr / 0.1))
    assert abs(eta1[0]) > 0.05 and np.all(margin[before] < 0), (eta1[0], margin[before].max())
    assert np.ptp(eta1[-50:]) > 0.2, np.ptp(eta1[-50:])
    assert margin[-1] > 0


@pytest.mark.parametrize("fmu", ["MagPipe.fmu", "MagPipe3.fmu", "MagPipePhysical.fmu", "MagPipePhysical3.fmu"])
def test_the_start_values_are_all_ok(master, fmu):
    # Every start value: the straight pipe at rest with no flow and no field stays so.
    m = master(fmu)
    m.init()
    rows = m.run(20.0, 0.05)
    m.close()
    assert np.all(column(rows, "eta1") == 0.0) and np.max(np.abs(column(rows, "zeta1"))) < 1e-12
    vcr = rows[-1]["critical_flow_speed"] / scales_of(m)["U_per_v"] if "Physical" in fmu else rows[-1]["critical_velocity"]
    assert abs(vcr - 6.375) < 0.01, vcr


def scales_of(m):
    return scales({n: float(m.by[n].start) for n in ("L", "outer_diameter", "inner_diameter", "matrix_youngs_modulus",
                                                      "particle_volume_fraction", "matrix_density", "particle_density",
                                                      "composite_remanence", "kelvin_voigt_coefficient", "fluid_density", "gravity")})


@pytest.mark.parametrize("fmu", ["MagPipePhysical.fmu", "MagPipePhysical3.fmu"])
def test_the_readme_scene_in_si_units_is_all_ok(master, fmu):
    # The same scene with the flow speed in m/s: U = 10 U_per_v = 13.1 m/s of water.
    m = master(fmu)
    g = scales_of(m)
    m.init(U=10.0 * g["U_per_v"], Ba=10.0 / g["P_per_Ba"], alpha=ALPHA, initial_state=1, initial_perturbation=1e-3)
    rows = m.run(20.0, 0.05)
    m.close()
    late = column(rows, "eta1")[-100:]
    assert late.max() > 0.4 and late.min() < -0.4, (late.min(), late.max())
    assert abs(rows[0]["critical_flow_speed"] - 9.25) < 0.01, rows[0]["critical_flow_speed"]
