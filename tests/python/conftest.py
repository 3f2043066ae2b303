"""Shared fixtures for the tests that drive MagPipe.fmu through FMPy (and libcosimpy).

The FMU is target/fmu/MagPipe.fmu (built by `cargo xtask fmu`; `cargo xtask test` builds it and
passes its path in MAGPIPE_FMU).
"""

import math
import os
import pathlib
import zipfile
from ctypes import byref

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi1 import calloc, free
from fmpy.logging import addLoggerProxy

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU = pathlib.Path(os.environ.get("MAGPIPE_FMU", ROOT / "target" / "fmu" / "MagPipe.fmu"))

# The paper's acceptance scenes (docs/model.md, "What the paper reports").
P_FIELD = 10.0
ALPHA = math.pi / 3

# The magnetic constant (T m/A).
MU_0 = 1.25663706212e-6


def pipe_groups(p):
    """The groups, T0, P_per_Ba and U per v of a pipe by hand, from the paper: eq. 35 (E), eq. 36 (rho), eq. 20
    (the independent values the physical FMU and `linearise --physical` are checked against)."""
    psi = p["particle_volume_fraction"]
    e = p["matrix_youngs_modulus"] * math.exp(2.5 * psi / (1 - 1.35 * psi))
    rho = (1 - psi) * p["matrix_density"] + psi * p["particle_density"]
    do, di, length = p["outer_diameter"], p["inner_diameter"], p["L"]
    area, inertia = math.pi / 4 * (do**2 - di**2), math.pi / 64 * (do**4 - di**4)
    ei, m, big_m = e * inertia, rho * area, p["fluid_density"] * math.pi / 4 * di**2
    return {
        "beta": big_m / (m + big_m),
        "gamma": (m + big_m) / ei * length**3 * p["gravity"],
        "mu": math.sqrt(ei / (m + big_m)) * p["kelvin_voigt_coefficient"] / length**2,
        "P_per_Ba": area * length**2 * p["composite_remanence"] / (ei * MU_0),
        "T0": length**2 * math.sqrt((m + big_m) / ei),
        "U_per_v": 1 / (math.sqrt(big_m / ei) * length),
    }


@pytest.fixture(scope="session")
def fmu_path():
    if not FMU.is_file():
        pytest.fail(f"{FMU} is missing: build it with `cargo xtask fmu`")
    return str(FMU)


@pytest.fixture(scope="session")
def md(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture(scope="session")
def start(md):
    """Start values by name, as numbers."""
    out = {}
    for v in md.modelVariables:
        if v.start is None:
            continue
        out[v.name] = {"Real": float, "Integer": int, "Enumeration": int}.get(v.type, lambda s: s in ("true", "1", True))(v.start)
    return out


@pytest.fixture(scope="session")
def vrs(md):
    return {v.name: v.valueReference for v in md.modelVariables}


@pytest.fixture(scope="session")
def T0(start):
    return start["T0"]


@pytest.fixture(scope="session")
def Ba10(start):
    """The applied field that gives P = 10."""
    return P_FIELD / start["P_per_Ba"]


def unzip(fmu_path, tmp_path_factory, name):
    """The FMU unpacked into a fresh temporary folder."""
    d = tmp_path_factory.mktemp(name)
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(d)
    return str(d)


@pytest.fixture(scope="session")
def unzipped(fmu_path, tmp_path_factory):
    return unzip(fmu_path, tmp_path_factory, "MagPipe")


# FMPy's logger proxy (which formats the variadic message) keeps ONE Python callback for the
# whole process: every FMU's messages go to the last callback registered, and a registered
# callback that is garbage-collected crashes the next message. So one session-wide callback is
# registered (again before every test: simulate_fmu(logger=...) replaces it) and routes each
# message by componentEnvironment to the Slave it belongs to.
_sinks = {}


def _dispatch(env, instance, status, category, message):
    sink = _sinks.get(env)
    if sink is None:
        print(f"[{['OK', 'WARNING', 'DISCARD', 'ERROR', 'FATAL', 'PENDING'][status]}] {message.decode()}")
    else:
        sink.append((status, category.decode(), message.decode()))


_DISPATCH = fmi2CallbackLoggerTYPE(_dispatch)


def register_logger():
    cb = fmi2CallbackFunctions()
    cb.logger = _DISPATCH
    addLoggerProxy(byref(cb))
    register_logger.proxy = cb.logger  # the native proxy, for the Slaves' callbacks


@pytest.fixture(autouse=True)
def _logger_proxy():
    register_logger()
    yield
    register_logger()


class Slave:
    """An FMU2Slave with the FMU's log messages collected in `messages`."""

    _next_id = 1

    def __init__(self, md, unzipped, name="test", logging_on=False):
        self.messages = []
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        register_logger()
        self._id = Slave._next_id
        Slave._next_id += 1
        _sinks[self._id] = self.messages
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = register_logger.proxy
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks.componentEnvironment = self._id
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.time = 0.0

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def set(self, **values):
        for name, x in values.items():
            if isinstance(x, bool):
                self.fmu.setBoolean([self.vr[name]], [x])
            elif isinstance(x, int):
                self.fmu.setInteger([self.vr[name]], [x])
            else:
                self.fmu.setReal([self.vr[name]], [float(x)])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def init(self, start_time=0.0, **values):
        self.fmu.setupExperiment(startTime=start_time)
        self.set(**values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = start_time

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def free(self):
        self.fmu.freeInstance()


def slaves(md, unzipped):
    """The generator of a fixture that makes Slaves of one unpacked FMU and frees them after the test."""
    made = []

    def make(**kw):
        s = Slave(md, unzipped, **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        try:
            s.free()
        except Exception:
            pass


@pytest.fixture
def slave(md, unzipped):
    yield from slaves(md, unzipped)
