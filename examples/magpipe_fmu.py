"""A thin FMPy wrapper around MagPipe.fmu, shared by the control examples, the figures, the
sweeps and their tests: variables by name, the FMU unzipped once per process, FMU time in
seconds (t = T0 tau).

    from magpipe_fmu import Pipe, default_fmu
    pipe = Pipe(default_fmu(), S=2, initial_state=1, v=4.0, Ba=0.02, alpha=1.0)
    pipe.step(0.01)
    eta1, theta1 = pipe.get("eta1", "theta1")
"""

from __future__ import annotations

import atexit
import os
import pathlib
import shutil
import tempfile
import zipfile

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

ROOT = pathlib.Path(__file__).resolve().parents[1]

# Unzipped FMUs and model descriptions, one per FMU file and process (Dask workers included).
_UNZIPPED: dict[str, tuple[str, object]] = {}
# FMPy routes every FMU's log messages through ONE process-wide proxy that calls the callbacks
# of the last instance created; a garbage-collected callback would crash the next message, so
# the callbacks of every instance made here are kept for the life of the process.
_KEEP_ALIVE: list = []


def default_fmu() -> str:
    """MAGPIPE_FMU (set by `cargo xtask test`) or target/fmu/MagPipe.fmu."""
    return str(pathlib.Path(os.environ.get("MAGPIPE_FMU", ROOT / "target" / "fmu" / "MagPipe.fmu")))


def _cleanup():
    for d, _ in _UNZIPPED.values():
        shutil.rmtree(d, ignore_errors=True)


atexit.register(_cleanup)


def unzipped(fmu: str):
    """(unzip directory, model description) of an FMU, extracted once per process."""
    key = os.path.abspath(fmu)
    if key not in _UNZIPPED:
        md = read_model_description(key)
        d = tempfile.mkdtemp(prefix="magpipe-fmu-")
        with zipfile.ZipFile(key) as z:
            z.extractall(d)
        _UNZIPPED[key] = (d, md)
    return _UNZIPPED[key]


def start_values(fmu: str | None = None) -> dict:
    """Start values of the FMU's variables by name, as Python numbers."""
    _, md = unzipped(fmu or default_fmu())
    out = {}
    for v in md.modelVariables:
        if v.start is not None:
            out[v.name] = {"Real": float, "Integer": int, "Enumeration": int}.get(v.type, lambda s: str(s).lower() in ("true", "1"))(v.start)
    return out


class Pipe:
    """One MagPipe instance, initialised and ready to step.

    Keyword arguments are start values of any variable (parameters and inputs) by name; the
    inputs v, Ba, alpha given here hold from t = 0 (and are the static state's loads when
    initial_state = 1).
    """

    INPUTS = ("v", "Ba", "alpha")

    def __init__(self, fmu: str | None = None, name: str = "pipe", start_time: float = 0.0, **start):
        fmu = fmu or default_fmu()
        directory, md = unzipped(fmu)
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.start = start_values(fmu)
        self.T0 = float(start.get("T0", self.start["T0"]))
        self.P_per_Ba = float(start.get("P_per_Ba", self.start["P_per_Ba"]))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        _KEEP_ALIVE.append(self.fmu.callbacks)
        self.fmu.setupExperiment(startTime=start_time)
        self.set(**start)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = start_time
        self.inputs = {k: float(start.get(k, self.start.get(k, 0.0))) for k in self.INPUTS}

    def has(self, name: str) -> bool:
        return name in self.vars

    def set(self, **values):
        """Set variables by name (Real, Integer or Boolean by their declared type)."""
        for name, x in values.items():
            var = self.vars.get(name)
            if var is None:
                raise KeyError(f"MagPipe has no variable {name!r}")
            if var.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([var.valueReference], [int(x)])
            elif var.type == "Boolean":
                self.fmu.setBoolean([var.valueReference], [bool(x)])
            else:
                self.fmu.setReal([var.valueReference], [float(x)])
            if name in self.INPUTS and hasattr(self, "inputs"):
                self.inputs[name] = float(x)

    def get(self, *names):
        """Real values by name, as a list in the order given."""
        return list(self.fmu.getReal([self.vars[n].valueReference for n in names]))

    def get1(self, name):
        return self.get(name)[0]

    def get_integer(self, *names):
        """Integer (and Enumeration) values by name, as a list in the order given."""
        return list(self.fmu.getInteger([self.vars[n].valueReference for n in names]))

    def reinitialise(self, **start):
        """fmi2Reset, then initialise again with these start values (as the constructor's
        keyword arguments); cheaper than a new instance when only parameters change."""
        self.fmu.reset()
        self.fmu.setupExperiment(startTime=0.0)
        self.set(**start)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.time = 0.0
        self.inputs = {k: float(start.get(k, self.start.get(k, 0.0))) for k in self.INPUTS}

    def shape(self):
        """Centreline (x, y) at xi = k/20 in units of L (the FMU gives metres)."""
        import numpy as np

        nx = [n for n in self.vars if n.startswith("shape_x[")]
        ny = [n for n in self.vars if n.startswith("shape_y[")]
        key = lambda n: int(n[n.index("[") + 1 : -1])  # noqa: E731
        nx.sort(key=key)
        ny.sort(key=key)
        L = float(self.start["L"])
        return np.array(self.get(*nx)) / L, np.array(self.get(*ny)) / L

    def step(self, h: float):
        """One communication step of h seconds (inputs held)."""
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def free(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


COIL_LAG_NAMES = ("coil_time_constant", "coil_tau", "T_coil", "tau_coil")


def coil_lag_variable(pipe_or_fmu) -> str | None:
    """Name of the FMU's coil time-constant parameter (first-order lag of the applied field
    behind its command), or None for an FMU without one."""
    names = pipe_or_fmu.vars if isinstance(pipe_or_fmu, Pipe) else {v.name for v in unzipped(pipe_or_fmu)[1].modelVariables}
    for name in COIL_LAG_NAMES:
        if name in names:
            return name
    return None


def coil_lag_start(fmu: str | None, seconds: float) -> dict:
    """Start values that give a coil time constant of `seconds` ({} for 0); the parameter is
    converted if the FMU declares it in units of tau rather than seconds."""
    if seconds <= 0:
        return {}
    fmu = fmu or default_fmu()
    name = coil_lag_variable(fmu)
    if name is None:
        raise SystemExit("this MagPipe.fmu has no coil time-constant parameter; run without --coil-tau")
    var = next(v for v in unzipped(fmu)[1].modelVariables if v.name == name)
    unit = getattr(var, "unit", None) or getattr(getattr(var, "declaredType", None), "unit", None)
    value = seconds if unit == "s" else seconds / start_values(fmu)["T0"]
    return {name: value}


class CoilEmulator:
    """A coil lag applied on the Python side, for FMUs without the parameter: the field set on
    the FMU relaxes towards the command as an exact first-order lag sampled at the communication
    points (held over each step, so it trails a continuous lag by up to one step)."""

    def __init__(self, seconds: float, ba: float, alpha: float):
        self.tau = seconds
        self.field = [ba, alpha]

    def __call__(self, ba_cmd: float, alpha_cmd: float, h: float):
        """The field for the next step of h seconds after the commands (ba_cmd, alpha_cmd)."""
        import math

        d = math.exp(-h / self.tau)
        self.field = [ba_cmd + (self.field[0] - ba_cmd) * d, alpha_cmd + (self.field[1] - alpha_cmd) * d]
        return tuple(self.field)


def coil_setup(fmu: str | None, seconds: float, lag: str, ba: float, alpha: float):
    """(start values, emulator or None) for a coil lag of `seconds`: lag = 'fmu' uses the FMU's
    parameter, 'emulate' a CoilEmulator, 'auto' the FMU's parameter when it has one."""
    if seconds <= 0:
        return {}, None
    has = coil_lag_variable(fmu or default_fmu()) is not None
    if lag == "fmu" or (lag == "auto" and has):
        return coil_lag_start(fmu, seconds), None
    if lag in ("emulate", "auto"):
        return {}, CoilEmulator(seconds, ba, alpha)
    raise ValueError(f"lag must be 'fmu', 'emulate' or 'auto', not {lag!r}")
