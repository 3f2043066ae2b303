"""Plot the fidelity studies written by `cargo run --release --example fidelity_study`.

Writes docs/quadrature.png (error and cost of the quadrature rule) and docs/taylor.png
(amplitude of eta1 versus v, exact versus cubic-Taylor model, P = 0, mu = 0: paper Fig. 9).
"""
import csv
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

root = pathlib.Path(__file__).resolve().parents[1]
study = root / "target" / "study"
docs = root / "docs"


def read(name):
    with open(study / name) as f:
        return list(csv.DictReader(f))


rows = read("quadrature.csv")
fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
for ax, n in zip(axes, ["3", "6", "12"]):
    sub = [r for r in rows if r["modes"] == n]
    for panels in sorted({r["panels"] for r in sub}, key=int):
        pts = sorted((r for r in sub if r["panels"] == panels and r["is_default"] == "0"), key=lambda r: int(r["nodes_per_panel"]))
        ax.loglog([float(r["ns_per_rhs"]) for r in pts], [max(float(r["rel_error"]), 1e-16) for r in pts], "o-", label=f"{panels} panel(s)")
    for r in sub:
        if r["is_default"] == "1":
            ax.loglog([float(r["ns_per_rhs"])], [max(float(r["rel_error"]), 1e-16)], "k*", ms=14, label="default")
    ax.axhline(1e-8, color="grey", ls=":")
    ax.set_title(f"N = {n}")
    ax.set_xlabel("time per right-hand side (ns)")
    ax.grid(True, which="both", alpha=0.3)
axes[0].set_ylabel("relative error of q_tt (severe state)")
axes[0].legend(fontsize=8)
fig.suptitle("Quadrature: error versus cost (Gauss-Legendre panels; labels = panels, points = 6..24 nodes per panel)")
fig.tight_layout()
fig.savefig(docs / "quadrature.png", dpi=110)

rows = read("taylor.csv")
v = [float(r["v"]) for r in rows]
fig, ax = plt.subplots(figsize=(6.5, 4.2))
ax.plot(v, [float(r["exact_max"]) for r in rows], "o-", label="geometrically exact")
ax.plot(v, [float(r["cubic_max"]) for r in rows], "s--", label="cubic-Taylor in theta")
ax.set_xlabel("v")
ax.set_ylabel("amplitude of eta1")
ax.set_title("P = 0, mu = 0, N = 3 (paper Fig. 9)")
ax.grid(True, alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(docs / "taylor.png", dpi=110)
print("wrote docs/quadrature.png, docs/taylor.png")
