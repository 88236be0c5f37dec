#!/usr/bin/env python3
"""Python call overhead and throughput of the quatvk module.

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--quick] [--device D]

Measures, in one process, medians of interleaved repetitions:
  1. a one-element to_matrix from Python vs the same library call in a C++ loop (the binding's
     _time_cpp hook: no Python between calls), and scipy's Rotation.from_quat(q).as_matrix() of
     one rotation; the same call on Context("auto") (the host path);
  2. slerp of 4,194,304 pairs from numpy vs the same call from C++;
  3. to_matrix of 2,000,000 quaternions from a numpy array vs scipy's
     Rotation.from_quat(q).as_matrix().
Writes bench_python.json into the current folder. Run it on a quiet machine: timings taken
while other work runs on the same cores mean nothing.
"""
import argparse
import json
import statistics
import time

import numpy as np

import quatvk


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run, not for figures)")
    ap.add_argument("--device", default=None)
    args = ap.parse_args()
    ctx = quatvk.Context(args.device)
    rng = np.random.default_rng(1)
    results = {"device": ctx.device["name"], "quick": args.quick}

    # 1. one element
    q1 = quatvk.normalize(rng.normal(size=(1, 4)).astype(np.float32), ctx=ctx)
    reps = 200 if args.quick else 5000
    rounds = 3 if args.quick else 7
    py, cpp = [], []
    for _ in range(rounds):  # interleaved
        py.append(median_time(lambda: quatvk.to_matrix(q1, ctx=ctx), reps))
        cpp.append(statistics.median(quatvk._quatvk._time_cpp("to_matrix", q1, repeats=reps, ctx=ctx)))
    one = {"python_us": 1e6 * statistics.median(py), "cpp_us": 1e6 * statistics.median(cpp)}
    one["overhead_us"] = one["python_us"] - one["cpp_us"]
    try:
        from scipy.spatial.transform import Rotation as R
        q64 = q1[0].astype(np.float64)
        one["scipy_us"] = 1e6 * median_time(lambda: R.from_quat(q64).as_matrix(), reps)
    except ImportError:
        R = None
    # the same call with the auto policy (Context("auto")): a one-element call stays on the host
    auto = quatvk.Context("auto" if args.device is None else args.device)
    if auto.policy == "auto":
        quatvk.to_matrix(q1, ctx=auto)
        one["auto_us"] = 1e6 * median_time(lambda: quatvk.to_matrix(q1, ctx=auto), reps)
        one["auto_path"] = auto.last_path
        if "scipy_us" in one:
            one["auto_over_scipy"] = one["auto_us"] / one["scipy_us"]
    results["one_element_to_matrix"] = one

    # 2. slerp of 4,194,304 pairs
    n = 1 << 16 if args.quick else 4_194_304
    a = quatvk.normalize(rng.normal(size=(n, 4)).astype(np.float32), ctx=ctx)
    b = quatvk.normalize(rng.normal(size=(n, 4)).astype(np.float32), ctx=ctx)
    t = rng.uniform(size=n).astype(np.float32)
    quatvk.slerp(a, b, t, ctx=ctx)
    py, cpp = [], []
    for _ in range(rounds):
        py.append(median_time(lambda: quatvk.slerp(a, b, t, ctx=ctx), 3))
        cpp.append(statistics.median(quatvk._quatvk._time_cpp("slerp", a, b, t, repeats=3, ctx=ctx)))
    quatvk.slerp(a, b, t, ctx=ctx)
    checks = quatvk._quatvk._debug_last_call().get("value_checks", "before")
    s = {"n": n, "python_ms": 1e3 * statistics.median(py), "cpp_ms": 1e3 * statistics.median(cpp),
         "value_checks": checks}  # "skipped": the kernel's input flag replaced the host scan
    s["python_over_cpp"] = s["python_ms"] / s["cpp_ms"]
    results["slerp_pairs"] = s

    # 3. to_matrix of 2,000,000 vs scipy
    n = 1 << 16 if args.quick else 2_000_000
    q = quatvk.normalize(rng.normal(size=(n, 4)).astype(np.float32), ctx=ctx)
    quatvk.to_matrix(q, ctx=ctx)
    ours, theirs = [], []
    q64 = q.astype(np.float64)
    for _ in range(rounds):
        ours.append(median_time(lambda: quatvk.to_matrix(q, ctx=ctx), 3))
        if R is not None:
            theirs.append(median_time(lambda: R.from_quat(q64).as_matrix(), 3))
    m = {"n": n, "quatvk_ms": 1e3 * statistics.median(ours)}
    if theirs:
        m["scipy_ms"] = 1e3 * statistics.median(theirs)
        m["speedup"] = m["scipy_ms"] / m["quatvk_ms"]
    results["to_matrix_vs_scipy"] = m

    print(json.dumps(results, indent=2))
    with open("bench_python.json", "w") as f:
        json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
