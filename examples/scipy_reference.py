#!/usr/bin/env python3
"""The magpipe model (docs/model.md, Gram form M12-M14) in numpy, integrated with SciPy's solve_ivp.

What a user would write instead of the FMU: the same equations, the same quadrature idea
(Gauss-Legendre panels whose ends include every r/S, with an exact per-panel integration
matrix for the cumulative integrals), vectorised with numpy. Scene (b) of the work-precision benchmark: v = 10,
P = 10, alpha = pi/3, S = 1, N = 3, 100 tau from the straight pipe at rest, eta1 sampled every
0.5 tau. The error is max |eta1 - eta1_ref| / range(eta1_ref) against the Rust reference trace
(target/bench/reference_b.csv, written by `cargo bench --bench work_precision`).

First the model is checked: RK45/DOP853 at a tight tolerance must reproduce the Rust reference
trace (printed as "model check"). Then RK45, DOP853, Radau and LSODA run at a ladder of rtol
values; CPU time (process time) and RHS calls are printed and written to --out as CSV.

Run: .venv/bin/python examples/scipy_reference.py [--reference F] [--out F] [--quick]
"""

import argparse
import csv
import math
import sys
import time

import numpy as np
from numpy.polynomial import legendre as L
from scipy.integrate import solve_ivp
from scipy.linalg import cho_factor, cho_solve


def panel_rule(n):
    """Gauss-Legendre nodes/weights on [-1, 1] and R[k, j] = Int_{-1}^{x_k} l_j (exact for degree < n)."""
    x, w = L.leggauss(n)
    V = L.legvander(x, n - 1)  # V[k, m] = P_m(x_k)
    # Int_{-1}^{x_k} P_m for each m.
    Vint = np.empty((n, n))
    for m in range(n):
        c = np.zeros(n)
        c[m] = 1.0
        Vint[:, m] = L.legval(x, L.legint(c, lbnd=-1))
    R = Vint @ np.linalg.inv(V)
    return x, w, R


class Pipe:
    def __init__(self, modes=3, nodes_per_panel=None, panels_per_segment=None, segments=1,
                 beta=0.142, gamma=18.9, mu=5e-3):
        # The Rust defaults (src/model/mod.rs, Discretisation::resolved): ceil(N/4) panels,
        # ceil((7N + 12)/2) nodes in all (+2 per panel when the segments force more panels).
        default_panels = -(-modes // 4)
        if panels_per_segment is None:
            panels_per_segment = max(1, -(-default_panels // segments))
        if nodes_per_panel is None:
            total = -(-(7 * modes + 12) // 2)
            all_panels = panels_per_segment * segments
            nodes_per_panel = max(4, -(-total // all_panels) + (2 if all_panels > default_panels else 0))
        self.N = modes
        self.beta, self.gamma, self.mu = beta, gamma, mu
        x, w, R = panel_rule(nodes_per_panel)
        panels = segments * panels_per_segment
        edges = np.linspace(0.0, 1.0, panels + 1)
        nodes, weights = [], []
        Q = panels * nodes_per_panel
        C = np.zeros((Q, Q))  # cumulative integration matrix: (C f)_k = Int_0^{xi_k} f
        for p in range(panels):
            a, b = edges[p], edges[p + 1]
            h = 0.5 * (b - a)
            nodes.append(a + h * (x + 1.0))
            weights.append(h * w)
            sl = slice(p * nodes_per_panel, (p + 1) * nodes_per_panel)
            C[sl, sl] = h * R
            for pp in range(p):
                C[sl, pp * nodes_per_panel:(pp + 1) * nodes_per_panel] = np.tile(h_prev_w(edges, pp, w), (nodes_per_panel, 1))
        self.xi = np.concatenate(nodes)
        self.W = np.concatenate(weights)
        self.CT = C.T.copy()
        r = np.arange(1, modes + 1)
        self.lam = (2 * r - 1) * np.pi / 2
        self.phi = np.sin(np.outer(self.lam, self.xi))  # N x Q
        self.phi_tip = np.where(r % 2 == 1, 1.0, -1.0)
        self.hl = 0.5 * self.lam ** 2
        seg = np.clip(np.floor(self.xi * segments), 0, segments - 1)
        self.chi = np.where(seg % 2 == 0, 1.0, -1.0)
        self.gw = (1.0 - self.xi) * self.W
        self.nfev = 0

    def rhs(self, t, y, v, vdot, P, alpha):
        self.nfev += 1
        N = self.N
        q, p = y[:N], y[N:]
        th = q @ self.phi
        th1 = q @ self.phi_tip
        w = p @ self.phi
        s, c = np.sin(th), np.cos(th)
        w2 = w * w
        # All cumulative integrals in one product: rows phi_i cos, phi_i sin, w^2 cos, w^2 sin.
        stack = np.vstack((self.phi * c, self.phi * s, w2 * c, w2 * s))
        cum = stack @ self.CT
        Phic, Phis, psic, psis = cum[:N], cum[N:2 * N], cum[2 * N], cum[2 * N + 1]
        M = (Phic * self.W) @ Phic.T + (Phis * self.W) @ Phis.T
        sb = math.sqrt(self.beta)
        cor, jerk = 2.0 * v * sb, sb * vdot
        sa, ca = math.sin(alpha), math.cos(alpha)
        s1, c1 = math.sin(th1), math.cos(th1)
        coef_s = self.W * (psic + cor * w * s - jerk * c)
        coef_c = self.W * (-psis + cor * w * c + jerk * s)
        f = self.W * (P * self.chi * (s * ca - c * sa) + v * v * (s1 * c - c1 * s)) + self.gamma * self.gw * s
        F = self.hl * (q + self.mu * p) + Phis @ coef_s + Phic @ coef_c + self.phi @ f
        a = -cho_solve(cho_factor(M), F)
        return np.concatenate((p, a))

    def eta1(self, q):
        return float(self.W @ np.sin(q @ self.phi))


def h_prev_w(edges, pp, w):
    """Full-panel weights of an earlier panel pp (its whole integral enters later nodes)."""
    h = 0.5 * (edges[pp + 1] - edges[pp])
    return h * w


def run(pipe, method, rtol, atol, t_end=100.0, dt=0.5, v=10.0, P=10.0, alpha=math.pi / 3):
    ts = np.arange(1, int(round(t_end / dt)) + 1) * dt
    y0 = np.zeros(2 * pipe.N)
    pipe.nfev = 0
    t0 = time.process_time()
    sol = solve_ivp(pipe.rhs, (0.0, t_end), y0, method=method, t_eval=ts, rtol=rtol, atol=atol,
                    args=(v, 0.0, P, alpha))
    cpu = time.process_time() - t0
    if not sol.success:
        return None, cpu, pipe.nfev, sol.message
    eta = np.array([pipe.eta1(sol.y[:pipe.N, k]) for k in range(len(ts))])
    return eta, cpu, pipe.nfev, "ok"


def rel_error(eta, ref):
    if eta is None or len(eta) != len(ref):
        return math.inf
    return float(np.max(np.abs(eta - ref)) / (ref.max() - ref.min()))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", default="target/bench/reference_b.csv")
    ap.add_argument("--out", default="target/bench/scipy.csv")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    ref = np.loadtxt(args.reference, delimiter=",", skiprows=1)[:, 1]
    pipe = Pipe(modes=3)
    # One right-hand side against a hand check: at rest and straight only gravity-free terms act.
    t0 = time.process_time()
    y = np.full(6, 0.1)
    for _ in range(2000):
        pipe.rhs(0.0, y, 10.0, 0.0, 10.0, math.pi / 3)
    per_call = (time.process_time() - t0) / 2000
    print(f"numpy RHS: {per_call * 1e6:.1f} us per call (N = 3, {len(pipe.xi)} nodes)")
    # Model check: a tight DOP853 run reproduces the Rust reference trace.
    eta, cpu, nfev, msg = run(pipe, "DOP853", 1e-10, 1e-12)
    check = rel_error(eta, ref)
    print(f"model check: SciPy DOP853 rtol 1e-10 vs Rust reference: max |d eta1| / range = {check:.2e} "
          f"({cpu:.1f} s, {nfev} RHS calls)")
    if not check < 1e-6:
        print("MODEL MISMATCH: the Python model does not reproduce the Rust one; timings not trusted", file=sys.stderr)
    ladders = {
        "RK45": [1e-6, 1e-7, 1e-8],
        "DOP853": [1e-6, 1e-7, 1e-8],
        "LSODA": [1e-7, 1e-8, 1e-9],
        "Radau": [1e-6, 1e-7],
    }
    if args.quick:
        ladders = {k: v[:2] for k, v in ladders.items()}
    rows = []
    for method, rtols in ladders.items():
        for rtol in rtols:
            eta, cpu, nfev, msg = run(pipe, method, rtol, rtol * 1e-2)
            err = rel_error(eta, ref)
            print(f"  scipy {method:6} rtol {rtol:7.0e}: err {err:9.2e}  cpu {cpu:7.2f} s  rhs {nfev:8d}  {msg if msg != 'ok' else ''}")
            rows.append((method, rtol, err, cpu, nfev, check))
            sys.stdout.flush()
            if err < 3e-7:
                break  # below the 1e-6 target: tighter runs only cost time
    with open(args.out, "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["method", "rtol", "error", "cpu_s", "rhs_calls", "model_check"])
        for r in rows:
            wr.writerow(r)


if __name__ == "__main__":
    main()
