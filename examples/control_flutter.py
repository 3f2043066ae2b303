"""Flutter suppression: at v = 7, above the field-free critical flow velocity v_cr = 6.37, the
pipe flutters in a limit cycle; a supervisory controller that reads the FMU's
`critical_velocity` and `stability_margin` outputs picks a field (Ba, alpha) that makes the
static equilibrium stable with a margin, applies it, and the oscillation decays.

The controller asks the FMU "what if" on a second, never-stepped instance of the same FMU
(the planner): it sets candidate inputs there and reads critical_velocity (v_cr at that Ba,
alpha) and stability_margin (largest Re of the eigenvalues at the current v, in 1/s; used here
in 1/tau); those
outputs depend on the inputs only. (The plant instance itself cannot answer what-ifs when it has
a coil lag: its analyses describe the field the pipe feels now, which lags the command.) The
plant's own critical_velocity and stability_margin are recorded and plotted.
It raises Ba in steps of 5 mT and, at the first level where some alpha in [-pi/2, pi/2] gives
v_cr >= (1 + V_MARGIN) v and stability_margin <= -DECAY_MARGIN, takes the alpha with the most
negative margin. It keeps checking the margin at every step and picks again when the
equilibrium becomes unstable: at t = 30 s the flow rises to v = 8, past the v_cr of the first
choice.

    python examples/control_flutter.py [--fmu target/fmu/MagPipe.fmu] [--out docs/control_flutter.png]
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from magpipe_fmu import ROOT, Pipe, coil_setup, default_fmu  # noqa: E402

V = 7.0
S = 1
H = 0.01  # s
T_ON = 20.0  # the controller is switched on here (flutter has grown into its limit cycle)
T_FLOW, V_FLOW = 30.0, 8.0  # then the flow rises past the v_cr of the first choice
T_END = 40.0
BA_STEP, BA_MAX = 0.005, 0.08  # T
ALPHAS = np.linspace(-math.pi / 2, math.pi / 2, 13)
V_MARGIN = 0.10  # v_cr at least 10 % above the flow
DECAY_MARGIN = 1.0  # stability_margin at most -1 / tau


class FlutterSupervisor:
    """Chooses (Ba, alpha) from the stability outputs of a planner instance of the FMU."""

    def __init__(self, planner: Pipe):
        self.planner = planner
        self.choice = None
        self.queries = 0
        self.log = []

    def query(self, v, ba, alpha):
        """critical_velocity and stability_margin (converted from 1/s to 1/tau) for these inputs
        (the planner is not stepped)."""
        self.planner.set(v=v, Ba=ba, alpha=alpha)
        self.queries += 1
        vcr, margin = self.planner.get("critical_velocity", "stability_margin")
        return vcr, margin * self.planner.T0

    def choose(self, v):
        for level in range(1, int(round(BA_MAX / BA_STEP)) + 1):
            ba = level * BA_STEP
            feasible = []
            for a in ALPHAS:
                vcr, margin = self.query(v, ba, a)
                if vcr >= (1 + V_MARGIN) * v and margin <= -DECAY_MARGIN:
                    feasible.append((margin, a, vcr))
            if feasible:
                margin, a, vcr = min(feasible)
                return dict(Ba=ba, alpha=float(a), critical_velocity=vcr, stability_margin=margin)
        return None

    def update(self, t, v, active):
        """The commanded (Ba, alpha) for the next step at flow v, or None while inactive."""
        if not active:
            return None
        if self.choice is not None:
            _, margin = self.query(v, self.choice["Ba"], self.choice["alpha"])
        if self.choice is None or margin > 0:
            self.choice = self.choose(v)
            if self.choice is None:
                raise RuntimeError(f"no field up to {BA_MAX} T stabilises v = {v}")
            self.log.append((t, dict(self.choice)))
        return self.choice["Ba"], self.choice["alpha"]


def amplitude(t, y, t0, t1):
    """Half the peak-to-peak of y over [t0, t1)."""
    m = (t >= t0) & (t < t1)
    return 0.5 * float(np.ptp(y[m]))


def run(fmu: str | None = None, coil_tau: float = 0.0, t_on: float = T_ON, t_end: float = T_END, lag: str = "auto"):
    """The scene; coil_tau (s) > 0 adds a coil lag (lag: 'fmu', 'emulate' or 'auto', as in
    control_tracking.run)."""
    coil_start, emulator = coil_setup(fmu, coil_tau, lag, 0.0, 0.0)
    start = dict(S=S, v=V, Ba=0.0, alpha=0.0, initial_perturbation=0.3, **coil_start)
    pipe = Pipe(fmu, **start)
    planner = Pipe(fmu, name="planner", S=S, v=V)
    sup = FlutterSupervisor(planner)
    vcr0, margin0 = pipe.get("critical_velocity", "stability_margin")
    margin0 *= pipe.T0  # 1/s -> 1/tau
    rows = []
    n = int(round(t_end / H))
    for k in range(n + 1):
        t = k * H
        if t >= T_FLOW - 1e-12 and pipe.inputs["v"] != V_FLOW:
            pipe.set(v=V_FLOW)  # a step of the flow (the FMU applies its impulse)
        eta1, theta1 = pipe.get("eta1", "theta1")
        if k % 10 == 0:  # the plant's own analyses, for the record (each new field costs a v_cr scan)
            vcr, margin = pipe.get("critical_velocity", "stability_margin")
            margin *= pipe.T0  # 1/s -> 1/tau
        command = sup.update(t, pipe.inputs["v"], active=t >= t_on - 1e-12)
        if command is not None and emulator is not None:
            pipe.set(**dict(zip(("Ba", "alpha"), emulator(command[0], command[1], H))))
        elif command is not None:
            pipe.set(Ba=command[0], alpha=command[1])
        rows.append((t, eta1, theta1, pipe.inputs["Ba"], pipe.inputs["alpha"], vcr, margin, pipe.inputs["v"]))
        if k == n:
            break
        pipe.step(H)
    pipe.free()
    planner.free()
    a = np.array(rows)
    res = dict(t=a[:, 0], eta1=a[:, 1], theta1=a[:, 2], Ba=a[:, 3], alpha=a[:, 4], critical_velocity=a[:, 5], stability_margin=a[:, 6], v_t=a[:, 7])
    res.update(v=V, t_on=t_on, t_end=t_end, coil_tau=coil_tau, coil="none" if coil_tau <= 0 else ("emulated" if emulator else "FMU"), queries=sup.queries, choices=sup.log, vcr0=vcr0, margin0=margin0)
    res["amp_before"] = amplitude(res["t"], res["eta1"], t_on - 5.0, t_on)
    # Amplitude 5-10 s after switching on (before the flow change), and the decay factor.
    res["amp_after"] = amplitude(res["t"], res["eta1"], t_on + 5.0, min(t_on + 10.0, T_FLOW))
    res["decay_factor"] = res["amp_before"] / max(res["amp_after"], 1e-300)
    # Time after t_on from which |eta1 - its value just before the flow change| stays below
    # 1 % of the limit-cycle amplitude.
    before_flow = res["t"] < T_FLOW
    settled = res["eta1"][before_flow][-1]
    dev = np.abs(res["eta1"] - settled)
    late = np.nonzero((res["t"] >= t_on) & before_flow & (dev > 0.01 * res["amp_before"]))[0]
    res["t_decay_1pct"] = float(res["t"][late[-1]] + H - t_on) if len(late) else 0.0
    # After the flow change: the amplitude over the last 5 s.
    res["amp_end"] = amplitude(res["t"], res["eta1"], t_end - 5.0, t_end + H)
    res["peak_after_flow_change"] = float(np.max(np.abs(res["eta1"][res["t"] >= T_FLOW] - res["eta1"][-1])))
    return res


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    t = res["t"]
    ax[0].plot(t, res["eta1"], "C0", lw=0.8)
    ax[0].axvline(res["t_on"], color="k", ls="--", lw=0.8)
    ax[0].axvline(T_FLOW, color="C4", ls=":", lw=0.8)
    ax[0].text(T_FLOW, ax[0].get_ylim()[1], f" v -> {V_FLOW:g}", va="top", fontsize=8, color="C4")
    ax[0].set_ylabel("eta1")
    ch = res["choices"][0][1] if res["choices"] else {}
    ax[0].set_title(
        f"Flutter suppression at v = {res['v']:g} (field-free v_cr = {res['vcr0']:.2f}), S = {S}: controller on at "
        f"t = {res['t_on']:g} s\nchosen Ba = {1e3 * ch.get('Ba', float('nan')):.0f} mT, alpha = {ch.get('alpha', float('nan')):.2f} rad "
        f"(v_cr = {ch.get('critical_velocity', float('nan')):.2f}); amplitude {res['amp_before']:.3f} -> {res['amp_after']:.1e} "
        f"5-10 s after (factor {res['decay_factor']:.1e})",
        fontsize=9,
    )
    ax[1].plot(t, 1e3 * res["Ba"], "C1", label="Ba (mT)")
    ax[1].plot(t, 10 * res["alpha"], "C3", label="10 x alpha (rad)")
    ax[1].legend(loc="upper left", fontsize=8)
    ax[1].set_ylabel("field command")
    ax[2].plot(t, res["stability_margin"], "C2", label="stability_margin (1/tau)")
    ax[2].plot(t, res["critical_velocity"] - res["v_t"], "C4", label="critical_velocity - v")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].legend(loc="upper left", fontsize=8)
    ax[2].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--out", default=str(ROOT / "docs" / "control_flutter.png"))
    ap.add_argument("--coil-tau", type=float, default=0.0, help="coil time constant in s (0: none)")
    ap.add_argument("--lag", choices=("auto", "fmu", "emulate"), default="auto", help="the FMU's coil lag or one emulated between steps")
    args = ap.parse_args(argv)
    res = run(args.fmu, args.coil_tau, lag=args.lag)
    plot(res, args.out)
    print(f"field-free: v_cr = {res['vcr0']:.3f}, stability_margin at v = {V}: {res['margin0']:+.3f} /tau")
    for t, c in res["choices"]:
        print(f"t = {t:.2f} s: chose Ba = {c['Ba']:.3f} T, alpha = {c['alpha']:.3f} rad -> v_cr = {c['critical_velocity']:.3f}, margin {c['stability_margin']:+.3f} /tau")
    print(f"{res['queries']} what-if queries; eta1 amplitude {res['amp_before']:.4f} -> {res['amp_after']:.3e} 5-10 s after switching on "
          f"(factor {res['decay_factor']:.3e}); within 1 % of the limit-cycle amplitude after {res['t_decay_1pct']:.2f} s")
    print(f"after v -> {V_FLOW:g} at t = {T_FLOW:g} s: peak deviation {res['peak_after_flow_change']:.4f}, amplitude over the last 5 s {res['amp_end']:.3e}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
