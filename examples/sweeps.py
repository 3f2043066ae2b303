"""Parameter sweeps of MagPipe.fmu, serial or on Dask distributed.

Each task loads the FMU on the worker that runs it (the FMU travels as bytes, scattered once to
every worker and written to the worker's temporary folder, so a remote cluster needs no shared
file system; on a remote cluster the modules travel with `Client.upload_file`). Tasks are deterministic, so a Dask
sweep returns exactly what the serial sweep returns.

    from sweeps import Sweep, vcr_task, bifurcation_task
    with Sweep(mode="dask") as sw:                        # LocalCluster, 2 workers
        curves = sw.map(vcr_task, [dict(S=1, alpha=0.0, P=[0, 5, 10])])
    Sweep(mode="dask", scheduler="tcp://host:8786")      # an existing cluster
    Sweep(mode="serial")                                  # no Dask

Command line (timings of one bifurcation sweep, serial against Dask):
    python examples/sweeps.py [--fmu PATH] [--scheduler ADDRESS] [--workers 2]
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from magpipe_fmu import Pipe, default_fmu, start_values  # noqa: E402


# ----- the FMU on the worker --------------------------------------------------------------

class FmuBlob:
    """An FMU's bytes with their hash (what a task receives in Dask mode)."""

    def __init__(self, path: str):
        self.data = pathlib.Path(path).read_bytes()
        self.sha = hashlib.sha256(self.data).hexdigest()[:16]


def local_fmu(fmu) -> str:
    """A path to the FMU on this machine: a path is used as it is, a blob is written once per
    machine to the temporary folder."""
    if isinstance(fmu, (str, os.PathLike)):
        return str(fmu)
    path = pathlib.Path(tempfile.gettempdir()) / f"magpipe-{fmu.sha}.fmu"
    if not path.is_file():
        tmp = path.with_suffix(f".{os.getpid()}.part")
        tmp.write_bytes(fmu.data)
        os.replace(tmp, path)
    return str(path)


# ----- tasks ------------------------------------------------------------------------------

def vcr_task(fmu, S: int, alpha: float, P, h: float = 0.01, **params) -> dict:
    """v_cr along P for one (S, alpha): one FMU instance, Ba stepped through P / P_per_Ba with
    one communication step of h at each value, critical_velocity read after each step."""
    pipe = Pipe(local_fmu(fmu), S=S, alpha=alpha, Ba=0.0, **params)
    out = []
    for p in P:
        pipe.set(Ba=p / pipe.P_per_Ba)
        pipe.step(h)
        out.append(pipe.get1("critical_velocity"))
    pipe.free()
    return dict(S=S, alpha=alpha, P=list(map(float, P)), v_cr=out)


def _extrema(t, y):
    """Local maxima and minima of a sampled signal, refined by a parabola through each
    extreme sample and its neighbours."""
    d = np.diff(y)
    idx = np.nonzero((np.sign(d[:-1]) * np.sign(d[1:])) < 0)[0] + 1
    vals = []
    for i in idx:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        den = y0 - 2 * y1 + y2
        vals.append(y1 - 0.125 * (y2 - y0) ** 2 / den if den != 0 else y1)
    return np.array(vals)


def bifurcation_task(fmu, S: int, v: float, P: float, alpha: float, t_transient: float = 100.0, t_record: float = 30.0,
                     h: float = 0.02, perturbation: float = 0.3, N: int = 3, **params) -> dict:
    """One point of a bifurcation diagram (t_transient, t_record in units of tau).

    The FMU starts in the static equilibrium of (v, P, alpha) (initial_state = 1; the static
    outputs are the paper's dotted lines). If that equilibrium is stable (stability_margin <= 0)
    the response is the static point; otherwise q1 is perturbed by `perturbation`, the FMU is
    stepped through the transient and the local extrema of theta1, zeta1, eta1 over the
    recording window are returned."""
    path = local_fmu(fmu)
    ba = P / params.get("P_per_Ba", start_values(path)["P_per_Ba"])
    names = ("theta1", "zeta1", "eta1")
    static = Pipe(path, S=S, N=N, initial_state=1, v=v, Ba=ba, alpha=alpha, **params)
    y_static = static.get(*names)
    margin, vcr = static.get("stability_margin", "critical_velocity")
    static.free()
    res = dict(S=S, v=v, P=P, alpha=alpha, static=dict(zip(names, y_static)), stability_margin=margin, critical_velocity=vcr)
    if margin <= 0:
        res["stable"] = True
        res["extrema"] = {n: [y] for n, y in zip(names, y_static)}
        res["range"] = {n: [y, y] for n, y in zip(names, y_static)}
        return res
    pipe = Pipe(path, S=S, N=N, initial_state=1, initial_perturbation=perturbation, v=v, Ba=ba, alpha=alpha, **params)
    T0 = pipe.T0
    for _ in range(int(round(t_transient * T0 / h))):
        pipe.step(h)
    n_rec = int(round(t_record * T0 / h))
    rec = np.empty((n_rec + 1, 3))
    rec[0] = pipe.get(*names)
    for k in range(n_rec):
        pipe.step(h)
        rec[k + 1] = pipe.get(*names)
    pipe.free()
    t = np.arange(n_rec + 1) * h / T0
    res["stable"] = False
    res["extrema"] = {n: _extrema(t, rec[:, i]).tolist() for i, n in enumerate(names)}
    res["range"] = {n: [float(rec[:, i].min()), float(rec[:, i].max())] for i, n in enumerate(names)}
    return res


def trace_task(fmu, S: int, v: float, P: float, alpha: float, t_transient: float = 100.0, t_record: float = 20.0,
               h: float = 0.01, perturbation: float = 0.3, shape_every: int = 5, **params) -> dict:
    """Time traces of the tip (tau, zeta1, eta1, theta1) and centreline snapshots (every
    `shape_every` steps) over the recording window after a transient, plus the static shape."""
    path = local_fmu(fmu)
    ba = P / params.get("P_per_Ba", start_values(path)["P_per_Ba"])
    pipe = Pipe(path, S=S, initial_state=1, v=v, Ba=ba, alpha=alpha, **params)
    sx, sy = pipe.shape()
    static = dict(zip(("zeta1", "eta1", "theta1"), pipe.get("zeta1", "eta1", "theta1")))
    pipe.free()
    pipe = Pipe(path, S=S, initial_state=1, initial_perturbation=perturbation, v=v, Ba=ba, alpha=alpha, **params)
    T0 = pipe.T0
    for _ in range(int(round(t_transient * T0 / h))):
        pipe.step(h)
    n_rec = int(round(t_record * T0 / h))
    tip, shapes = [], []
    for k in range(n_rec + 1):
        if k:
            pipe.step(h)
        tip.append(pipe.get("zeta1", "eta1", "theta1"))
        if k % shape_every == 0:
            shapes.append(np.concatenate(pipe.shape()))
    pipe.free()
    tip = np.array(tip)
    return dict(S=S, v=v, P=P, alpha=alpha, tau=(np.arange(n_rec + 1) * h / T0).tolist(),
                zeta1=tip[:, 0].tolist(), eta1=tip[:, 1].tolist(), theta1=tip[:, 2].tolist(),
                shapes=np.array(shapes).tolist(), shape_tau=(np.arange(0, n_rec + 1, shape_every) * h / T0).tolist(), static_shape=[sx.tolist(), sy.tolist()], static=static)


def static_shape_task(fmu, S: int, v: float, P: float, alpha: float, **params) -> dict:
    """The static centreline (initial_state = 1) and its stability at (v, P, alpha)."""
    path = local_fmu(fmu)
    ba = P / params.get("P_per_Ba", start_values(path)["P_per_Ba"])
    pipe = Pipe(path, S=S, initial_state=1, v=v, Ba=ba, alpha=alpha, **params)
    x, y = pipe.shape()
    margin, vcr = pipe.get("stability_margin", "critical_velocity")
    pipe.free()
    return dict(S=S, v=v, P=P, alpha=alpha, x=x.tolist(), y=y.tolist(), stability_margin=margin, critical_velocity=vcr)


# ----- running a sweep --------------------------------------------------------------------

class Sweep:
    """Runs tasks serially or on Dask (LocalCluster by default, or `scheduler` address)."""

    def __init__(self, mode: str = "dask", scheduler: str | None = None, workers: int = 2, fmu: str | None = None, progress: bool = True):
        self.mode = mode
        self.fmu_path = fmu or default_fmu()
        self.progress = progress
        self.client = None
        self.cluster = None
        if mode == "serial":
            self.fmu = self.fmu_path
            return
        if mode != "dask":
            raise ValueError(f"mode must be 'serial' or 'dask', not {mode!r}")
        from dask.distributed import Client, LocalCluster

        if scheduler:
            self.client = Client(scheduler)
            for module in ("magpipe_fmu.py", "sweeps.py"):
                self.client.upload_file(str(HERE / module))
        else:
            # Worker processes import these modules from examples/ (inherited environment). No
            # upload_file here: with a LocalCluster the scheduler lives in this process, and the
            # upload replaced this process's magpipe_fmu by a copy in Dask's scratch folder, so
            # magpipe_fmu.ROOT (and default_fmu()) pointed there for every later caller.
            os.environ["PYTHONPATH"] = os.pathsep.join([str(HERE)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        self.fmu = self.client.scatter(FmuBlob(self.fmu_path), broadcast=True)

    def map(self, func, tasks: list[dict], desc: str | None = None) -> list:
        """func(fmu, **task) for every task, results in task order, with a progress bar."""
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), desc=desc or func.__name__, disable=not self.progress, leave=False)
        try:
            if self.mode == "serial":
                out = []
                for t in tasks:
                    out.append(func(self.fmu, **t))
                    bar.update()
                return out
            from dask.distributed import as_completed

            futures = [self.client.submit(func, self.fmu, pure=False, **t) for t in tasks]
            for _ in as_completed(futures):
                bar.update()
            return self.client.gather(futures)
        finally:
            bar.close()

    def close(self):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def timed(fmu, task_name: str, **kw):
    """(result of the named task, its wall time in s, its process CPU time in s) (for timings)."""
    func = globals()[task_name]
    t0, c0 = time.perf_counter(), time.process_time()
    out = func(fmu, **kw)
    return out, time.perf_counter() - t0, time.process_time() - c0


def bifurcation_tasks(S, vs, P=10.0, alpha=math.pi / 3, **kw):
    return [dict(S=S, v=float(v), P=P, alpha=alpha, **kw) for v in vs]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default=default_fmu())
    ap.add_argument("--scheduler", default=None, help="address of a Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--serial-only", action="store_true")
    args = ap.parse_args(argv)
    bif = bifurcation_tasks(1, np.arange(5.0, 12.01, 0.25)) + bifurcation_tasks(2, np.arange(5.0, 12.01, 0.25))
    vcr = [dict(S=s, alpha=a, P=list(np.arange(0, 15.1, 0.5))) for s in (1, 2, 3, 4) for a in (0.0, math.pi / 3)]
    tasks = [dict(task_name="bifurcation_task", **t) for t in bif] + [dict(task_name="vcr_task", **t) for t in vcr]
    # Run as a script this file is __main__; the workers need the functions by module name.
    import sweeps as mod

    def report(name, wall, timed_results):
        busy = sum(r[1] for r in timed_results)
        cpu = sum(r[2] for r in timed_results)
        print(f"{name}: {wall:.1f} s wall; tasks {busy:.1f} s wall / {cpu:.1f} s CPU in total "
              f"(parallelism {busy / wall:.2f}, CPU share of the tasks' wall time {cpu / busy:.2f})")

    t0 = time.perf_counter()
    with mod.Sweep("serial", fmu=args.fmu) as sw:
        serial = sw.map(mod.timed, tasks)
    t_serial = time.perf_counter() - t0
    print(f"{len(bif)} bifurcation points (S = 1, 2; v = 5..12) + {len(vcr)} v_cr curves of 31 P values")
    report("serial", t_serial, serial)
    if args.serial_only:
        return
    t0 = time.perf_counter()
    with mod.Sweep("dask", scheduler=args.scheduler, workers=args.workers, fmu=args.fmu) as sw:
        t_up = time.perf_counter() - t0
        t1 = time.perf_counter()
        dask = sw.map(mod.timed, tasks)
        t_dask = time.perf_counter() - t1
    report(f"dask ({args.scheduler or f'LocalCluster, {args.workers} workers'}; start-up {t_up:.1f} s not included)", t_dask, dask)
    print(f"results equal: {[r[0] for r in serial] == [r[0] for r in dask]}")

if __name__ == "__main__":
    main()
