"""Tip tracking: hold the transverse tip displacement eta1 at a target, follow a step of the
target and reject a flow disturbance, by commanding the field (Ba, alpha) of MagPipe.fmu
stepped from Python with FMPy.

Controller (designed from `cargo xtask linearise` about v = 4, Ba = 40 mT, alpha = 0.8 rad):
discrete LQR with integral action on the eta1 error (LQI) at the communication step h, and a
steady-state Kalman filter that estimates the Galerkin state (q - q_s, dq/dt) from the measured
(zeta1, eta1, theta1). Inputs are held over each step (zero-order hold), as the FMU holds them.
If the FMU has a coil time constant (first-order lag of Ba and alpha behind their commands) the
design model includes that lag (--coil-tau sets it; 0 means none).

    python examples/control_tracking.py [--fmu target/fmu/MagPipe.fmu] [--out docs/control_tracking.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

import numpy as np
from scipy.linalg import solve_discrete_are

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import magpipe_linear as ml  # noqa: E402
from magpipe_fmu import ROOT, Pipe, coil_setup, default_fmu  # noqa: E402

# Operating point of the design (FMU units) and the scene.
OP = dict(v=4.0, Ba=0.04, alpha=0.8)
S = 1
H = 0.01  # communication and control step, s
BA_MAX = 0.08  # T (P = 19)
ALPHA_MAX = math.pi / 2
# (time, reference eta1) changes, and a flow disturbance v: 4 -> 4.5 at T_DISTURB.
REFERENCE = [(0.0, 0.15), (6.0, 0.30)]
T_DISTURB, V_DISTURB = 12.0, 4.5
T_END = 18.0


def reference(t: float) -> float:
    r = REFERENCE[0][1]
    for t0, x in REFERENCE:
        if t >= t0 - 1e-12:
            r = x
    return r


@dataclasses.dataclass(frozen=True)
class Weights:
    """Scales of the LQI's quadratic cost (Bryson's rule, each term divided by its scale
    squared): eta1 error, its integral (s), Ba (T), alpha (rad); `states` weighs every state
    of the design model mildly."""

    eta1: float = 0.01
    integral: float = 0.004
    Ba: float = 0.01
    alpha: float = 0.3
    states: float = 1e-2


class LQITracker:
    """u = u_s - K [x_hat; z], z the integral of (r - eta1), x_hat from a Kalman filter."""

    def __init__(self, lin: ml.LinearModel, h: float, coil_tau: float = 0.0, weights: Weights | None = None, x0=None):
        weights = weights or Weights()
        self.lin = lin
        self.h = h
        cols = [lin.input_index("Ba"), lin.input_index("alpha")]
        A, B, C = lin.A, lin.B[:, cols], lin.C
        # The coil lag on both commanded inputs (columns 0, 1 of this B).
        A, B, C = ml.with_actuator_lag(A, B, C, coil_tau, lagged=(0, 1))
        Ad, Bd = ml.discretise(A, B, h)
        n, m = Bd.shape
        ce = C[lin.output_index("eta1")]
        # Integrator z[k+1] = z[k] + h (r - eta1[k]).
        Aa = np.block([[Ad, np.zeros((n, 1))], [-h * ce[None, :], np.ones((1, 1))]])
        Ba = np.vstack([Bd, np.zeros((1, m))])
        # Bryson weights: the eta1 error, its integral, the inputs in their scales; mode
        # excursions mildly.
        Qx = (C.T @ np.diag([0.0, 1.0 / weights.eta1**2, 0.0]) @ C) + weights.states * np.eye(n)
        Q = np.zeros((n + 1, n + 1))
        Q[:n, :n] = Qx
        Q[n, n] = 1.0 / weights.integral**2
        R = np.diag([1.0 / weights.Ba**2, 1.0 / weights.alpha**2])
        P = solve_discrete_are(Aa, Ba, Q, R)
        self.K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa)
        # Kalman filter (predictor form) on the plant model: process noise through the inputs
        # and on every state, measurement noise of 1e-4 on each output.
        W = Bd @ np.diag([0.005**2, 0.05**2]) @ Bd.T + 1e-8 * np.eye(n)
        V = np.diag([1e-4**2, 1e-4**2, 1e-4**2])
        Pf = solve_discrete_are(Ad.T, C.T, W, V)
        self.L = Ad @ Pf @ C.T @ np.linalg.inv(C @ Pf @ C.T + V)
        self.Ad, self.Bd, self.C = Ad, Bd, C
        # The estimate starts at x0 (the deviation from the equilibrium; lag states at 0).
        self.x = np.zeros(n)
        if x0 is not None:
            self.x[: len(x0)] = x0
        self.z = 0.0
        self.du = np.zeros(m)
        self.closed_loop_poles = np.linalg.eigvals(Aa - Ba @ self.K)
        self.observer_poles = np.linalg.eigvals(Ad - self.L @ C)
        self.u_s = lin.u_s[cols]
        self.eta_s = lin.y_s[lin.output_index("eta1")]

    def update(self, y: np.ndarray, r: float, limits) -> np.ndarray:
        """One control step: the measured outputs y (zeta1, eta1, theta1) after the last step,
        the reference r; returns the commanded (Ba, alpha)."""
        dy = y - self.lin.y_s
        # Filter: correct with the measurement, then use the corrected estimate.
        innov = dy - self.C @ self.x
        e = r - y[self.lin.output_index("eta1")]
        du = -self.K @ np.concatenate([self.x, [self.z]])
        u = self.u_s + du
        lo, hi = limits
        sat = np.clip(u, lo, hi)
        # Anti-windup: integrate only while the commands are not pushed further into a limit.
        if np.allclose(sat, u) or np.sign(e) != np.sign(self.z):
            self.z += self.h * e
        self.du = sat - self.u_s
        self.x = self.Ad @ self.x + self.Bd @ self.du + self.L @ innov
        return sat


def settling_time(t, y, target, t0, band):
    """First time after t0 from which |y - target| stays below band (None if never)."""
    mask = t >= t0
    tt, err = t[mask], np.abs(y[mask] - target)
    outside = np.nonzero(err > band)[0]
    if len(outside) == 0:
        return 0.0
    if outside[-1] == len(tt) - 1:
        return None
    return float(tt[outside[-1] + 1] - t0)


def closed_loop(pipe: Pipe, ctrl: LQITracker, reference, t_end: float, limits, before_step=None, emulator=None, h: float = H):
    """Step `pipe` for t_end seconds under `ctrl` tracking reference(t) with the commands
    clipped to limits = (lower, upper) of (Ba, alpha); before_step(t, pipe) may change other
    inputs first. Time series: t, eta1, ref, Ba, alpha (the commands held over the step from
    t), v, theta1; the last sample repeats the last commands."""
    rows = []
    y = np.array(pipe.get("zeta1", "eta1", "theta1"))
    n_steps = int(round(t_end / h))
    for k in range(n_steps):
        t = k * h
        if before_step is not None:
            before_step(t, pipe)
        r = reference(t)
        ba, alpha = ctrl.update(y, r, limits)
        if emulator is not None:
            pipe.set(**dict(zip(("Ba", "alpha"), emulator(ba, alpha, h))))
        else:
            pipe.set(Ba=ba, alpha=alpha)
        rows.append((t, y[1], r, ba, alpha, pipe.inputs["v"], y[2]))
        pipe.step(h)
        y = np.array(pipe.get("zeta1", "eta1", "theta1"))
    rows.append((n_steps * h, y[1], reference(n_steps * h), ba, alpha, pipe.inputs["v"], y[2]))
    a = np.array(rows)
    return dict(t=a[:, 0], eta1=a[:, 1], ref=a[:, 2], Ba=a[:, 3], alpha=a[:, 4], v=a[:, 5], theta1=a[:, 6])


def run(fmu: str | None = None, coil_tau: float = 0.0, t_end: float = T_END, lin=None, lag: str = "auto"):
    """Closed-loop run; returns a dict of time series and the measured settling metrics.
    coil_tau (s) > 0 adds a coil lag: the FMU's own (lag = 'fmu'), one emulated between the
    steps (lag = 'emulate'), or the FMU's when it has the parameter (lag = 'auto')."""
    lin = lin or ml.linearise(S=S, **OP)
    coil_start, emulator = coil_setup(fmu, coil_tau, lag, OP["Ba"], OP["alpha"])
    pipe = Pipe(fmu, S=S, initial_state=1, **coil_start, **OP)
    ctrl = LQITracker(lin, H, coil_tau)
    limits = (np.array([0.0, -ALPHA_MAX]), np.array([BA_MAX, ALPHA_MAX]))

    def disturb(t, pipe):
        if t >= T_DISTURB - 1e-12 and pipe.inputs["v"] != V_DISTURB:
            pipe.set(v=V_DISTURB)

    res = closed_loop(pipe, ctrl, reference, t_end, limits, before_step=disturb, emulator=emulator)
    pipe.free()
    res["poles"] = ctrl.closed_loop_poles
    res["observer_poles"] = ctrl.observer_poles
    events = [(t0, x) for t0, x in REFERENCE] + [(T_DISTURB, REFERENCE[-1][1])]
    starts = [lin.y_s[1]] + [x for _, x in REFERENCE]
    res["settling"] = []
    for i, (t0, target) in enumerate(events):
        t_next = events[i + 1][0] if i + 1 < len(events) else t_end
        seg = (res["t"] >= t0) & (res["t"] < t_next)
        band = 0.005  # absolute band on eta1 (a tenth of the smallest reference step)
        ts = settling_time(res["t"][seg], res["eta1"][seg], target, t0, band)
        step = target - starts[i] if i < len(REFERENCE) else 0.0
        peak_dev = float(np.max(np.abs(res["eta1"][seg] - target)))
        res["settling"].append(dict(t0=t0, target=target, step=step, band=band, settling_time=ts, peak_deviation=peak_dev, window=t_next - t0))
    res["coil_tau"] = coil_tau
    res["coil"] = "none" if coil_tau <= 0 else ("emulated" if emulator is not None else "FMU")
    return res


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    ax[0].plot(res["t"], res["ref"], "k--", lw=1, label="target")
    ax[0].plot(res["t"], res["eta1"], "C0", label="eta1 (FMU)")
    for s in res["settling"]:
        ax[0].axhspan(s["target"] - s["band"], s["target"] + s["band"], xmin=0, xmax=1, color="0.9", zorder=0)
        if s["settling_time"] is not None:
            ax[0].axvline(s["t0"] + s["settling_time"], color="C2", lw=0.8, ls=":")
    ax[0].set_ylabel("eta1")
    ax[0].legend(loc="lower right")
    title = f"LQI + Kalman tip tracking at v = 4 (v -> {V_DISTURB} at t = {T_DISTURB:g} s), S = {S}"
    if res["coil_tau"] > 0:
        title += f", coil time constant {res['coil_tau']:g} s ({res['coil']})"
    ax[0].set_title(title, fontsize=10)
    ax[1].plot(res["t"], 1e3 * res["Ba"], "C1")
    ax[1].set_ylabel("Ba command (mT)")
    ax[2].plot(res["t"], res["alpha"], "C3")
    ax[2].set_ylabel("alpha command (rad)")
    ax[2].set_xlabel("t (s)")
    txt = "; ".join(
        f"t={s['t0']:g}s: {'settled in %.2f s' % s['settling_time'] if s['settling_time'] is not None else 'not settled'}"
        for s in res["settling"]
    )
    fig.text(0.01, 0.005, f"band +-0.005: {txt}", fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--out", default=str(ROOT / "docs" / "control_tracking.png"))
    ap.add_argument("--coil-tau", type=float, default=0.0, help="coil time constant in s (0: none)")
    ap.add_argument("--lag", choices=("auto", "fmu", "emulate"), default="auto", help="the FMU's coil lag or one emulated between steps")
    args = ap.parse_args(argv)
    res = run(args.fmu, args.coil_tau, lag=args.lag)
    plot(res, args.out)
    print(f"closed-loop poles |z| max {np.abs(res['poles']).max():.4f}, observer |z| max {np.abs(res['observer_poles']).max():.4f}")
    for s in res["settling"]:
        print(f"t0 = {s['t0']:5.1f} s target {s['target']:.3f}: settling time (band {s['band']}) = {s['settling_time']}, peak deviation {s['peak_deviation']:.4f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
