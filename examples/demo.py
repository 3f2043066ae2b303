"""The default MagPipe scene through FMPy: the field on (P = 10, alpha = pi/3), the pipe at rest in
its deflected equilibrium, and the flow ramped from v = 0 to 10 over 60 s, through the critical
velocity (about 7.06 here): static deflection, then flutter.

Run by `cargo xtask demo` (which builds the FMU and the venv). Writes out/demo.csv and the plots
out/demo_tip.png and out/demo_shapes.png (`--plots docs` regenerates the README's figures).
"""

import argparse
import math
import pathlib
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.util import write_csv  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=str(ROOT / "target" / "fmu" / "MagPipe.fmu"))
    ap.add_argument("--csv", default=str(ROOT / "out" / "demo.csv"))
    ap.add_argument("--plots", default=str(ROOT / "out"), help="folder of the PNG plots (docs/ for the README's)")
    ap.add_argument("--stop", type=float, default=60.0, help="stop time in s (v reaches 10 at the end)")
    ap.add_argument("--P", type=float, default=10.0, help="dimensionless magnetic load")
    ap.add_argument("--alpha", type=float, default=math.pi / 3, help="field angle (rad)")
    args = ap.parse_args()

    md = read_model_description(args.fmu)
    start = {v.name: v.start for v in md.modelVariables}
    ppb, T0, L = float(start["P_per_Ba"]), float(start["T0"]), float(start["L"])
    Ba = args.P / ppb
    dt = 0.01
    table = np.array([(0.0, 0.0, Ba, args.alpha), (args.stop, 10.0, Ba, args.alpha)], dtype=[("time", float), ("v", float), ("Ba", float), ("alpha", float)])
    wall, cpu = time.perf_counter(), time.process_time()
    r = simulate_fmu(args.fmu, stop_time=args.stop, output_interval=dt, input=table, start_values={"Ba": Ba, "alpha": args.alpha, "initial_state": 1})
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    csv = pathlib.Path(args.csv)
    csv.parent.mkdir(parents=True, exist_ok=True)
    write_csv(str(csv), r)

    t, v = r["time"], np.interp(r["time"], table["time"], table["v"])
    vcr = r["critical_velocity"][0]
    t_cr = np.interp(vcr, table["v"], table["time"])
    print(f"simulated {args.stop} s ({args.stop / T0:.1f} tau, {len(t)} points, every output) in {wall:.2f} s ({cpu:.2f} s CPU); v_cr = {vcr:.3f} reached at t = {t_cr:.1f} s")
    print(f"wrote {csv}")

    plots = pathlib.Path(args.plots)
    plots.mkdir(parents=True, exist_ok=True)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, gridspec_kw={"height_ratios": [3, 1.4]})
    ax1.plot(t, 1e3 * r["tip_y"], lw=0.7, label="tip_y (transverse)")
    ax1.plot(t, 1e3 * (r["tip_x"] - L), lw=0.7, label="tip_x - L (along the axis)")
    ax1.axvline(t_cr, color="k", ls="--", lw=0.8)
    ax1.text(t_cr, ax1.get_ylim()[1] * 0.9, f"  v = v_cr = {vcr:.2f}", va="top")
    ax1.set_ylabel("tip displacement (mm)")
    ax1.set_title(f"MagPipe: P = {args.P:g} (Ba = {1e3 * Ba:.1f} mT), alpha = {math.degrees(args.alpha):.0f} deg, v ramped 0 to 10")
    ax1.legend(loc="lower left")
    ax1b = ax1.twinx()
    ax1b.plot(t, v, color="0.5", lw=1.0)
    ax1b.set_ylabel("v (grey)")
    ax2.plot(t, r["stability_margin"], color="C3", lw=1.0)
    ax2.axhline(0.0, color="k", lw=0.6)
    ax2.set_ylabel("stability margin\n(max Re, 1/tau)")
    ax2.set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(plots / "demo_tip.png", dpi=110)

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 5.5), sharey=True)
    xs = [f"shape_x[{k}]" for k in range(21)]
    ys = [f"shape_y[{k}]" for k in range(21)]
    for frac in np.linspace(0.0, 0.95, 6):
        i = int(round(frac * t_cr / dt))
        a.plot(1e3 * np.array([r[n][i] for n in ys]), 1e3 * np.array([r[n][i] for n in xs]), marker=".", ms=3, label=f"v = {v[i]:.1f}")
    a.set_title("static deflection (v < v_cr)")
    a.set_xlabel("transverse (mm)")
    a.set_ylabel("along the clamped axis, downwards (mm)")
    a.legend(fontsize=8)
    last = np.flatnonzero(t > args.stop - 0.6)
    for i in last[::6]:
        b.plot(1e3 * np.array([r[n][i] for n in ys]), 1e3 * np.array([r[n][i] for n in xs]), color="C0", alpha=0.35, lw=0.8)
    b.set_title(f"flutter at v = {v[-1]:.1f} (last 0.6 s)")
    b.set_xlabel("transverse (mm)")
    a.invert_yaxis()  # the y axis is shared: invert once, the clamp at the top
    for ax in (a, b):
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(plots / "demo_shapes.png", dpi=110)
    print(f"wrote {plots / 'demo_tip.png'} and {plots / 'demo_shapes.png'}")


if __name__ == "__main__":
    main()
