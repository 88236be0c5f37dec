"""Python threads on one Context: the GIL is released during library calls; 4 threads calling
to_matrix and slerp give the same results as one thread, bit for bit."""
import threading

import numpy as np

import quatvk
from qdata import random_quats


def test_four_threads_one_context(gpu):
    q0, q1 = random_quats(200000, seed=1), random_quats(200000, seed=2)
    t = np.random.default_rng(3).uniform(0, 1, size=len(q0)).astype(np.float32)
    ref_m = quatvk.to_matrix(q0, ctx=gpu)
    ref_s = quatvk.slerp(q0, q1, t, ctx=gpu)
    results, errors = {}, []

    def work(k):
        try:
            for r in range(3):
                results[(k, r, "m")] = quatvk.to_matrix(q0, ctx=gpu)
                results[(k, r, "s")] = quatvk.slerp(q0, q1, t, ctx=gpu)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert len(results) == 24
    for (k, r, kind), v in results.items():
        assert np.array_equal(v, ref_m if kind == "m" else ref_s), (k, r, kind)


def test_gil_is_released_during_a_call(gpu):
    """While one thread is inside a long library call, another thread keeps running Python."""
    q = random_quats(2_000_000)
    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.001)

    th = threading.Thread(target=ticker)
    quatvk.to_matrix(q[:10], ctx=gpu)
    th.start()
    try:
        before = len(ticks)
        quatvk.to_matrix(q, ctx=gpu)
        quatvk.slerp(q, q, 0.5, ctx=gpu)
        during = len(ticks) - before
    finally:
        done.set()
        th.join()
    assert during >= 3, during


def test_default_context_from_threads():
    q = random_quats(1000)
    ref = quatvk.to_matrix(q)
    out = [None] * 4

    def work(k):
        out[k] = quatvk.to_matrix(q)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(np.array_equal(o, ref) for o in out)
