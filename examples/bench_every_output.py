"""What recording every output costs against recording the tip alone, through FMPy's
simulate_fmu at an output interval of 0.01 s, on the demo's flow ramp (P = 10, alpha = pi/3,
v 0 -> 10 over 60 s, initial_state 1, 6001 points) and a field sweep (v = 3, alpha = 2,
P 0 -> 12 over 20 s, 2001 points) and with constant inputs (v = 5, 6001 points: what FMPy's
recording of every output costs by itself), at N = 3 and N = 10; then the cost each analysis output adds
to the tip alone (the table of docs/fmu.md), and the Fig. 5 sweep of critical_velocity over P
(S = 1, alpha = 0, pi/3, 2pi/3, pi; P = 0..15 in 28 points each, 112 in all) read from one
instance as Ba is stepped (the tracker) against a fresh instance at every point, with the chart
docs/critical_velocity_tracked.png.

Run by `cargo xtask bench`; CPU time of this process (time.process_time), the least of three
runs each, every ratio from runs made one after the other in this run.
"""

import argparse
import math
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
ANALYSIS = ["critical_velocity", "stability_margin", "stable_equilibria", "dvcr_dBa", "critical_velocity_error", "tip_error"]


def scene(name, ppb):
    if name == "flow ramp":
        sig = np.array([(0.0, 0.0), (60.0, 10.0)], dtype=[("time", float), ("v", float)])
        return sig, {"Ba": 10 / ppb, "alpha": math.pi / 3, "initial_state": 1}, 60.0
    if name == "constant inputs":
        sig = np.array([(0.0, 5.0), (60.0, 5.0)], dtype=[("time", float), ("v", float)])
        return sig, {"v": 5.0}, 60.0
    sig = np.array([(0.0, 0.0), (20.0, 12 / ppb)], dtype=[("time", float), ("Ba", float)])
    return sig, {"v": 3.0, "alpha": 2.0}, 20.0


def cost(fmu, name, ppb, outputs, n_modes, runs=3):
    """The least CPU time of `runs` runs (the machine is shared: the least is the least disturbed)."""
    sig, start, stop = scene(name, ppb)
    start = dict(start, N=n_modes)
    best = math.inf
    for _ in range(runs):
        t = time.process_time()
        simulate_fmu(fmu, stop_time=stop, output_interval=0.01, start_values=start, input=sig, output=outputs)
        best = min(best, time.process_time() - t)
    return best


def fig5(fmu, out_png):
    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ppb = float(next(v.start for v in md.modelVariables if v.name == "P_per_Ba"))
    unzip = extract(fmu)

    def instance(alpha, ba):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fig5")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.setReal([vr["alpha"], vr["Ba"]], [alpha, ba])
        s.enterInitializationMode()
        s.exitInitializationMode()
        return s

    ps = np.linspace(0.0, 15.0, 28)
    rows, worst = [], 0.0
    t_tracked = t_fresh = 0.0
    for alpha in [0.0, math.pi / 3, 2 * math.pi / 3, math.pi]:
        s = instance(alpha, 0.0)
        tracked = []
        t = time.process_time()
        for k, p in enumerate(ps):
            s.setReal([vr["Ba"]], [p / ppb])
            s.doStep(k * 0.01, 0.01)
            tracked.append(s.getReal([vr["critical_velocity"]])[0])
        t_tracked += time.process_time() - t
        s.terminate()
        s.freeInstance()
        fresh = []
        t = time.process_time()
        for p in ps:
            f = instance(alpha, p / ppb)
            fresh.append(f.getReal([vr["critical_velocity"]])[0])
            f.terminate()
            f.freeInstance()
        t_fresh += time.process_time() - t
        worst = max(worst, float(np.max(np.abs(np.array(tracked) - np.array(fresh)))))
        rows.append((alpha, tracked, fresh))
    print(f"Fig. 5 sweep, 112 points: largest |tracked - fresh| of critical_velocity {worst:.2e}; "
          f"CPU {t_tracked:.3f} s along one instance, {t_fresh:.3f} s with a fresh instance per point")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for alpha, tracked, fresh in rows:
        line, = ax.plot(ps, tracked, lw=1.2, label=f"alpha = {alpha:.3f}: one instance, Ba stepped")
        ax.plot(ps, fresh, "o", ms=3.5, mfc="none", color=line.get_color())
    ax.set_xlabel("P")
    ax.set_ylabel("critical_velocity")
    ax.set_title(f"S = 1: tracked (lines) against fresh instances (circles), max diff {worst:.1e}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    print(f"wrote {out_png}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "MagPipe.fmu"))
    ap.add_argument("--png", default=str(ROOT / "out" / "critical_velocity_tracked.png"))
    ap.add_argument("--quick", action="store_true", help="the N = 3 ratios only")
    args = ap.parse_args()
    md = read_model_description(args.fmu)
    ppb = float(next(v.start for v in md.modelVariables if v.name == "P_per_Ba"))
    every = [v.name for v in md.modelVariables if v.causality == "output"]
    print("| scene | N | tip only (s) | every output (s) | ratio |")
    print("|---|---|---|---|---|")
    for n_modes in [3] if args.quick else [3, 10]:
        for name in ["flow ramp", "field sweep", "constant inputs"]:
            tip = cost(args.fmu, name, ppb, ["eta1"], n_modes)
            allo = cost(args.fmu, name, ppb, every, n_modes)
            print(f"| {name} | {n_modes} | {tip:.3f} | {allo:.3f} | {allo / tip:.2f} |", flush=True)
    if args.quick:
        return
    print()
    print("| output added to the tip (N = 3) | flow ramp (s) | field sweep (s) |")
    print("|---|---|---|")
    base = {name: cost(args.fmu, name, ppb, ["eta1"], 3) for name in ["flow ramp", "field sweep"]}
    for o in ANALYSIS:
        extra = [cost(args.fmu, name, ppb, ["eta1", o], 3) - base[name] for name in ["flow ramp", "field sweep"]]
        print(f"| `{o}` | {extra[0]:+.3f} | {extra[1]:+.3f} |", flush=True)
    print()
    pathlib.Path(args.png).parent.mkdir(parents=True, exist_ok=True)
    fig5(args.fmu, args.png)


if __name__ == "__main__":
    main()
