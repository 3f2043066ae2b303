"""Load the linear model written by `cargo xtask linearise` (xtask/src/linearise.rs) and use it.

Conventions (FMU units, time in seconds):
    states   x = (q - q_s, dq/dt)          (N generalised coordinates, then their rates in 1/s)
    inputs   du = (v, Ba, alpha) - u_s      (1, T, rad)
    outputs  y = (zeta1, eta1, theta1)      (1, 1, rad)
    dx/dt = A x + B du + E dv/dt,   y = y_s + C x + D du   (D = 0)
A step dv of the flow between FMU steps (the FMU's flow impulse) is the jump x += E dv followed
by the v column of B.

MagPipePhysical.fmu's units (`linearise_physical`, `cargo xtask linearise --physical`): inputs
du = (U, Ba, alpha) - u_s in (m/s, T, rad), outputs y = (tip_x, tip_y, theta1) in (m, m, rad),
E per m/s^2 of dU/dt (a step dU of U is the jump x += E dU); states and time as above.

    import magpipe_linear as ml
    lin = ml.linearise(v=4.0, Ba=0.02, alpha=1.0)          # runs cargo xtask linearise
    t = np.linspace(0, 5, 501)
    y = ml.step_response(lin, "Ba", 1e-3, t)                # y - y_s for a step of Ba by 1 mT
    phys = ml.linearise_physical(U=5.0, Ba=0.02, alpha=1.0, L=0.5)  # a 0.5 m pipe, U in m/s
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import subprocess
import tempfile

import numpy as np
from scipy.linalg import expm

ROOT = pathlib.Path(__file__).resolve().parents[1]


@dataclasses.dataclass
class LinearModel:
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    u_s: np.ndarray
    y_s: np.ndarray
    q_s: np.ndarray
    T0: float
    P_per_Ba: float
    parameters: dict
    inputs: list
    outputs: list
    states: list
    eigenvalues: np.ndarray
    raw: dict

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def input_index(self, name_or_index) -> int:
        return self.inputs.index(name_or_index) if isinstance(name_or_index, str) else int(name_or_index)

    def output_index(self, name_or_index) -> int:
        return self.outputs.index(name_or_index) if isinstance(name_or_index, str) else int(name_or_index)

    def dc_gain(self) -> np.ndarray:
        """Static gain d(y)/d(u) (3 x 3), valid for a stable A."""
        return -self.C @ np.linalg.solve(self.A, self.B) + self.D


def from_dict(d: dict) -> LinearModel:
    ev = np.array([complex(re, im) for re, im in d["eigenvalues_per_s"]])
    return LinearModel(
        A=np.array(d["A"], dtype=float),
        B=np.array(d["B"], dtype=float),
        C=np.array(d["C"], dtype=float),
        D=np.array(d["D"], dtype=float),
        E=np.array(d["E"], dtype=float),
        u_s=np.array(d["u_s"], dtype=float),
        y_s=np.array(d["y_s"], dtype=float),
        q_s=np.array(d["q_s"], dtype=float),
        T0=float(d["parameters"]["T0"]),
        P_per_Ba=float(d["parameters"]["P_per_Ba"]),
        parameters=d["parameters"],
        inputs=list(d["inputs"]),
        outputs=list(d["outputs"]),
        states=list(d["states"]),
        eigenvalues=ev,
        raw=d,
    )


def load(path) -> LinearModel:
    """Read a JSON file written by `cargo xtask linearise --out path`."""
    with open(path, encoding="utf-8") as f:
        return from_dict(json.load(f))


def linearise(v: float, Ba: float, alpha: float, S: int | None = None, N: int | None = None, **params) -> LinearModel:
    """Run `cargo xtask linearise` for these inputs (FMU units) and load the result.

    Extra keyword arguments: beta, gamma, mu, P_per_Ba, T0 (the FMU's defaults otherwise).
    """
    return _run(["--v", repr(float(v))], Ba, alpha, S, N, params)


def linearise_physical(U: float, Ba: float, alpha: float, S: int | None = None, N: int | None = None, **pipe) -> LinearModel:
    """Run `cargo xtask linearise --physical` for these inputs (U in m/s, Ba in T, alpha in rad)
    and load the result, in MagPipePhysical.fmu's units.

    Extra keyword arguments: the pipe's properties by their names in MagPipePhysical.fmu (L,
    outer_diameter, inner_diameter, matrix_youngs_modulus, particle_volume_fraction,
    matrix_density, particle_density, composite_remanence, kelvin_voigt_coefficient,
    fluid_density, gravity; its defaults otherwise).
    """
    return _run(["--physical", "--U", repr(float(U))], Ba, alpha, S, N, pipe)


def _run(flow: list, Ba: float, alpha: float, S, N, params: dict) -> LinearModel:
    with tempfile.TemporaryDirectory() as d:
        out = pathlib.Path(d) / "lin.json"
        cmd = [os.environ.get("CARGO", "cargo"), "xtask", "linearise", *flow, "--Ba", repr(float(Ba)), "--alpha", repr(float(alpha))]
        if S is not None:
            cmd += ["--S", str(int(S))]
        if N is not None:
            cmd += ["--N", str(int(N))]
        for k, x in params.items():
            flag = {"P_per_Ba": "--P-per-Ba"}.get(k, "--" + k)
            cmd += [flag, repr(float(x))]
        cmd += ["--out", str(out)]
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{r.stderr}")
        return load(out)


def from_fmu(pipe) -> LinearModel:
    """The linear model about the current state of an initialised `magpipe_fmu.Pipe` (at rest
    in the equilibrium of its inputs: start it with initial_state = 1), from the FMU's analytic
    directional derivatives of der(q), der(p) and of (zeta1, eta1, theta1) with respect to the
    states q, p and the inputs, converted to the convention above (the FMU's p = dq/dtau
    becomes dq/dt = p / T0). Any parameter of the pipe (a magnetisation pattern, say) is used,
    which `linearise` (the xtask) cannot take. E (the dv/dt column) is not among the FMU's
    directional derivatives: it is NaN."""
    n = pipe.get_integer("modes_used")[0]
    q = [f"q[{i}]" for i in range(1, n + 1)]
    p = [f"p[{i}]" for i in range(1, n + 1)]
    ders = [f"der({x})" for x in q + p]
    outputs, inputs = ["zeta1", "eta1", "theta1"], ["v", "Ba", "alpha"]
    vr = lambda names: [pipe.vars[k].valueReference for k in names]  # noqa: E731

    def jacobian(unknowns, knowns):
        return np.array([pipe.fmu.getDirectionalDerivative(vr(unknowns), vr([k]), [1.0]) for k in knowns]).T

    # x = T (q, p) with T = diag(I, I / T0).
    scale = np.concatenate([np.ones(n), np.full(n, 1.0 / pipe.T0)])
    A = scale[:, None] * jacobian(ders, q + p) / scale[None, :]
    B = scale[:, None] * jacobian(ders, inputs)
    C = jacobian(outputs, q + p) / scale[None, :]
    u_s = np.array([pipe.inputs[k] for k in inputs])
    return LinearModel(
        A=A,
        B=B,
        C=C,
        D=np.zeros((3, 3)),
        E=np.full(2 * n, np.nan),
        u_s=u_s,
        y_s=np.array(pipe.get(*outputs)),
        q_s=np.array(pipe.get(*q)),
        T0=pipe.T0,
        P_per_Ba=pipe.P_per_Ba,
        parameters={"T0": pipe.T0, "P_per_Ba": pipe.P_per_Ba, "N": n, "source": "FMU directional derivatives"},
        inputs=inputs,
        outputs=outputs,
        states=[f"{x} - {x}_s" for x in q] + [f"d{x}/dt" for x in q],
        eigenvalues=np.linalg.eigvals(A),
        raw={},
    )


def discretise(A: np.ndarray, B: np.ndarray, h: float):
    """Zero-order-hold discretisation (inputs held over each step of h seconds, as the FMU
    holds its inputs over a communication step): x[k+1] = Ad x[k] + Bd u[k]."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * h
    M[:n, n:] = B * h
    Md = expm(M)
    return Md[:n, :n], Md[:n, n:]


def step_response(lin: LinearModel, input_name, du: float, t: np.ndarray, outputs=None) -> np.ndarray:
    """y(t) - y_s for a step of one input by du at t = 0 from the equilibrium (exact, by the
    matrix exponential). A step of v (or U) includes the flow-impulse jump x(0+) = E dv.
    Returns an array of shape (len(t), number of outputs)."""
    j = lin.input_index(input_name)
    n = lin.n
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = lin.A
    M[:n, n] = lin.B[:, j] * du
    z0 = np.zeros(n + 1)
    z0[n] = 1.0
    if lin.inputs[j] in ("v", "U"):
        z0[:n] = lin.E * du
    rows = [lin.C @ (expm(M * ti) @ z0)[:n] for ti in t]
    y = np.array(rows)
    if outputs is not None:
        y = y[:, [lin.output_index(o) for o in outputs]]
    return y


def with_actuator_lag(A: np.ndarray, B: np.ndarray, C: np.ndarray, time_constant: float, lagged=(1, 2)):
    """Augment (A, B, C) with a first-order lag of time constant `time_constant` (seconds) on
    the given input columns (default Ba and alpha): the actual input a follows the command c as
    da/dt = (c - a) / time_constant. Returns (A', B', C') with the lag states appended;
    time_constant = 0 returns the model unchanged."""
    if time_constant <= 0:
        return A, B, C
    n, m = B.shape
    k = len(lagged)
    Aa = np.zeros((n + k, n + k))
    Ba = np.zeros((n + k, m))
    Aa[:n, :n] = A
    for i, j in enumerate(lagged):
        Aa[:n, n + i] = B[:, j]
        Aa[n + i, n + i] = -1.0 / time_constant
        Ba[n + i, j] = 1.0 / time_constant
    for j in range(m):
        if j not in lagged:
            Ba[:n, j] = B[:, j]
    Ca = np.hstack([C, np.zeros((C.shape[0], k))])
    return Aa, Ba, Ca
