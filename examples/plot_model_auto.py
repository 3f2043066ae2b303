"""docs/model_auto.png from out/mixed_scene.csv (written by `cargo run --release --example
mixed_scene`): the mixed scene's inputs, eta1 of model = auto against the exact model at rtol
1e-10 with the rung auto ran shaded, and their difference.

Run: `python examples/plot_model_auto.py [out/mixed_scene.csv] [docs/model_auto.png]`."""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

RUNGS = {0: ("exact", "#f4c7c3"), 2: ("linear", "#fce8b2"), 3: ("quasistatic", "#b7e1cd")}


def shade(ax, tau, rung):
    """Background bands where auto ran each rung."""
    start = 0
    for i in range(1, len(rung) + 1):
        if i == len(rung) or rung[i] != rung[start]:
            ax.axvspan(tau[start] - 0.1, tau[i - 1], color=RUNGS[int(rung[start])][1], lw=0)
            start = i


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "out/mixed_scene.csv"
    dst = sys.argv[2] if len(sys.argv) > 2 else "docs/model_auto.png"
    d = np.genfromtxt(src, delimiter=",", names=True)
    tau, rung = d["tau"], d["active_model"].astype(int)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True, gridspec_kw={"height_ratios": [1, 2, 1.4]})
    ax = axes[0]
    ax.plot(tau, d["v"], label="v")
    ax.plot(tau, d["P"], label="P")
    ax.plot(tau, d["alpha"], label="alpha (rad)")
    ax.set_ylabel("inputs")
    ax.legend(loc="upper left", ncol=3, fontsize=8)
    ax.set_title("mixed scene: field sweep at v = 3, v ramp 3 -> 10 through v_cr = 5.59, flutter at v = 10")
    ax = axes[1]
    shade(ax, tau, rung)
    ax.plot(tau, d["eta1_reference"], color="k", lw=1.0, label="exact model, rtol 1e-10")
    ax.plot(tau, d["eta1_auto"], color="C3", lw=0.8, ls="--", label="model = auto (default model_tolerance 1e-3)")
    for code, (name, colour) in RUNGS.items():
        ax.fill_between([], [], color=colour, label=f"auto on the {name} rung")
    ax.set_ylabel("eta1")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[2]
    shade(ax, tau, rung)
    onset = 300 + (5.5925 - 3.0) / 0.14
    m = tau <= onset
    ax.semilogy(tau[m], np.maximum(np.abs(d["eta1_auto"] - d["eta1_reference"])[m], 1e-12), color="C3", lw=0.8)
    ax.axhline(1e-3, color="k", ls=":", lw=0.8)
    ax.axvline(onset, color="k", lw=0.8)
    ax.text(onset + 2, 2e-10, "flutter onset:\nranges compared after it", fontsize=8)
    ax.set_ylabel("|d eta1| (to the onset)")
    ax.set_xlabel("tau")
    ax.set_ylim(1e-10, 1e-2)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print(f"wrote {dst}")


if __name__ == "__main__":
    main()
