"""Several instances at once, stepped from different threads, are independent."""

import threading

import numpy as np

from conftest import ALPHA

SCENES = [dict(S=1, v=10.0), dict(S=2, v=10.0), dict(S=1, v=5.0), dict(S=3, v=8.0)]


def scene(s, Ba10, S, v, n=400):
    s.init(v=v, Ba=Ba10, alpha=ALPHA, S=S, initial_perturbation=1e-2)
    rows = []
    for _ in range(n):
        s.step(0.02)
        rows.append(s.get("eta1", "zeta1", "theta1", "shape_y[10]", "stability_margin"))
    return np.array(rows)


def test_threads_give_the_results_of_instances_alone(slave, Ba10):
    alone = [scene(slave(), Ba10, **kw) for kw in SCENES]
    instances = [slave(name=f"thread{i}") for i in range(len(SCENES))]
    results = [None] * len(SCENES)
    errors = []

    def work(i):
        try:
            results[i] = scene(instances[i], Ba10, **SCENES[i])
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(SCENES))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for i, (a, b) in enumerate(zip(alone, results)):
        assert a.tobytes() == b.tobytes(), SCENES[i]
    assert alone[0].tobytes() != alone[1].tobytes()


def test_interleaved_instances_do_not_share_state(slave, Ba10):
    # Two instances stepped alternately in one thread equal each one run alone.
    a, b = slave(name="a"), slave(name="b")
    a.init(v=10.0, Ba=Ba10, alpha=ALPHA, initial_perturbation=1e-2)
    b.init(v=3.0)
    ya, yb = [], []
    for _ in range(200):
        a.step(0.02)
        b.step(0.02)
        ya.append(a.get("eta1")[0])
        yb.append(b.get("eta1")[0])
    solo = slave(name="solo")
    solo.init(v=10.0, Ba=Ba10, alpha=ALPHA, initial_perturbation=1e-2)
    ys = []
    for _ in range(200):
        solo.step(0.02)
        ys.append(solo.get("eta1")[0])
    assert ya == ys
    assert max(abs(x) for x in yb) == 0.0, "no field and v below v_cr: the pipe stays straight"
