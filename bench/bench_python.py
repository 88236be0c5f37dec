#!/usr/bin/env python3
"""quatvk's Rotation, Slerp and RotationSpline against scipy's, method by method; and the call overhead.

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--n N] [--passes P] [--json FILE]
        [--device D] [--float32] [--only REGEX] [--table-only] [--quick]

1. The table: every Rotation method a user calls in bulk, on N rotations (default 1,000,000) —
   from/as quat, matrix, rotvec, euler ("xyz"), mrp, davenport (the x, y, z axes, extrinsic);
   apply, `*`, inv, magnitude, mean, reduce (left = the octahedral group), Slerp and RotationSpline
   (N keys of a smooth motion, one a second, fitted and sampled at N random times, in one timed step). Both libraries get the same float64
   inputs (--float32: quatvk gets float32 copies, its in-place input type). Each pass times scipy
   and quatvk once each, back to back (the order alternating from pass to pass); the table gives
   the median over the passes of each time and of the per-pass ratio scipy ms / quatvk ms (> 1:
   quatvk is faster). A method either library lacks is reported as "missing" (never left out,
   never estimated; the other library's time is still measured, without a ratio); a method that
   raises, as "error" with the message in the JSON. Before the
   timed passes both results are compared on their first 1,000 items ("max diff": rotations by
   their matrices, quaternions up to sign, arrays as they are) to show that both did the same work.
   Then RigidTransform ** 0.37 and mean(weights) of N transforms against a float64 numpy reference
   written here (its time in the "scipy ms" column: scipy 1.10 has no RigidTransform).
2. The call overhead (unless --table-only): a one-element to_matrix from Python against the same
   library call in a C++ loop (the binding's _time_cpp hook) and against scipy; slerp of 4,194,304
   pairs from numpy against C++; to_matrix of 2,000,000 quaternions against scipy (--quick: 65,536).

Writes the table to stdout and everything to --json FILE (default bench_python.json; written to a
temporary file next to it, then renamed: never half-written). Run it on a quiet machine: timings
taken while other work runs on the same cores mean nothing; a small --n only checks that it works.
"""
import argparse
import inspect
import json
import os
import re
import statistics
import sys
import tempfile
import time

import numpy as np

import quatvk

CHECK_ITEMS = 1000


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# ---- 1. the Rotation table -------------------------------------------------------------------------

class Lib:
    """One library's classes, its rotations and its inputs (the same data for both libraries)."""

    def __init__(self, name, rotation, slerp, spline, data, ctx=None, float32=False):
        self.name, self.Rotation, self.Slerp, self.RotationSpline = name, rotation, slerp, spline
        self.ctx = ctx
        cast = (lambda a: np.ascontiguousarray(a, np.float32)) if float32 else (lambda a: a)
        self.d = {k: (cast(v) if k not in ("times", "sample_times") else v) for k, v in data.items()}
        self.r = self.call("from_quat", self.d["quat"])
        self.r2 = self.call("from_quat", self.d["quat2"])
        self.track = self.call("from_quat", self.d["track"])

    def has(self, attr):
        owner, _, name = attr.rpartition(".")
        obj = getattr(self, owner or "Rotation", None) if owner else self.Rotation
        return obj is not None and hasattr(obj, name)

    def call(self, method, *args, **kwargs):
        """Rotation.<method>(*args) with ctx= where the method takes it (quatvk's classmethods)."""
        fn = getattr(self.Rotation, method)
        if self.ctx is not None:
            try:
                if "ctx" in inspect.signature(fn).parameters:
                    kwargs["ctx"] = self.ctx
            except (TypeError, ValueError):
                pass
        return fn(*args, **kwargs)

    def group(self, name):
        if hasattr(self.Rotation, "create_group"):
            return self.call("create_group", name)
        from scipy.spatial.transform import Rotation as SR  # quatvk without create_group: scipy's group
        return self.call("from_quat", SR.create_group(name).as_quat())


AXES = np.eye(3)
# name, the attributes it needs (on Rotation unless "Slerp." / "RotationSpline."), the timed call,
# the kind of result (for the agreement check): rot (a Rotation), quat (up to sign), array.
CASES = [
    ("from_quat", ["from_quat"], lambda L: lambda: L.call("from_quat", L.d["quat"]), "rot"),
    ("as_quat", ["as_quat"], lambda L: lambda: L.r.as_quat(), "quat"),
    ("from_matrix", ["from_matrix"], lambda L: lambda: L.call("from_matrix", L.d["matrix"]), "rot"),
    ("as_matrix", ["as_matrix"], lambda L: lambda: L.r.as_matrix(), "array"),
    ("from_rotvec", ["from_rotvec"], lambda L: lambda: L.call("from_rotvec", L.d["rotvec"]), "rot"),
    ("as_rotvec", ["as_rotvec"], lambda L: lambda: L.r.as_rotvec(), "array"),
    ("from_euler xyz", ["from_euler"], lambda L: lambda: L.call("from_euler", "xyz", L.d["euler"]), "rot"),
    ("as_euler xyz", ["as_euler"], lambda L: lambda: L.r.as_euler("xyz"), "array"),
    ("from_mrp", ["from_mrp"], lambda L: lambda: L.call("from_mrp", L.d["mrp"]), "rot"),
    ("as_mrp", ["as_mrp"], lambda L: lambda: L.r.as_mrp(), "array"),
    ("from_davenport", ["from_davenport"],
     lambda L: lambda: L.call("from_davenport", AXES, "extrinsic", L.d["euler"]), "rot"),
    ("as_davenport", ["as_davenport"], lambda L: lambda: L.r.as_davenport(AXES, "extrinsic"), "array"),
    ("apply", ["apply"], lambda L: lambda: L.r.apply(L.d["vectors"]), "array"),
    ("* (compose)", ["__mul__"], lambda L: lambda: L.r * L.r2, "rot"),
    ("inv", ["inv"], lambda L: lambda: L.r.inv(), "rot"),
    ("magnitude", ["magnitude"], lambda L: lambda: L.r.magnitude(), "array"),
    ("mean", ["mean"], lambda L: lambda: L.r.mean(), "rot"),
    ("reduce (left=O)", ["reduce"], lambda L: (lambda g: lambda: L.r.reduce(left=g))(L.group("O")), "rot"),
    ("Slerp (fit + call)", ["Slerp.__call__"],
     lambda L: lambda: L.Slerp(L.d["times"], L.track)(L.d["sample_times"]), "rot"),
    ("RotationSpline (fit + call)", ["RotationSpline.__call__"],
     lambda L: lambda: L.RotationSpline(L.d["times"], L.track)(L.d["sample_times"]), "rot"),
]


def max_diff(a, b, kind):
    if kind == "rot":
        a, b = a.as_matrix(), b.as_matrix()
    a = np.asarray(a, np.float64)[:CHECK_ITEMS]
    b = np.asarray(b, np.float64)[:CHECK_ITEMS]
    if a.shape != b.shape:
        return f"shapes differ: {a.shape} and {b.shape}"
    if kind == "quat":
        return float(np.minimum(np.abs(a - b).max(axis=-1), np.abs(a + b).max(axis=-1)).max())
    return float(np.abs(a - b).max())


def prepare(lib, name, needs, build):
    """The timed call of lib for a case, or ("missing", what) / ("error", message)."""
    lacking = [a for a in needs if not lib.has(a)]
    if lacking:
        return "missing", f"{lib.name} has no {', '.join(lacking)}"
    try:
        fn = build(lib)
        return "ok", (fn, fn())  # the first, untimed call: warm-up, and the result to compare
    except Exception as e:  # noqa: BLE001  (reported, never timed)
        return "error", f"{type(e).__name__}: {e}"


def rotation_table(args, ctx):
    from scipy.spatial.transform import Rotation as SR, RotationSpline as SS, Slerp as SSl
    n = args.n
    rng = np.random.default_rng(1)
    q = rng.normal(size=(n, 4))
    q2 = rng.normal(size=(n, 4))
    sr = SR.from_quat(q)
    data = {"quat": q, "quat2": q2, "matrix": sr.as_matrix(), "rotvec": sr.as_rotvec(),
            "euler": sr.as_euler("xyz"), "mrp": sr.as_mrp() if hasattr(sr, "as_mrp") else None,
            "vectors": rng.normal(size=(n, 3)), "times": np.arange(n, dtype=np.float64),
            "sample_times": np.sort(rng.uniform(0, n - 1, size=n)),
            # Slerp's and RotationSpline's keys: a smooth motion (Euler angles as a random walk), one key per second
            "track": SR.from_euler("xyz", np.cumsum(rng.normal(scale=0.02, size=(n, 3)), axis=0)).as_quat()}
    if data["mrp"] is None:  # scipy without MRPs: tan(angle / 4) times the axis, from the rotation vector
        ang = np.linalg.norm(data["rotvec"], axis=1, keepdims=True)
        data["mrp"] = data["rotvec"] * np.divide(np.tan(ang / 4), ang, out=np.full_like(ang, 0.25), where=ang > 0)
    libs = [Lib("scipy", SR, SSl, SS, data),
            Lib("quatvk", quatvk.Rotation, getattr(quatvk, "Slerp", None), getattr(quatvk, "RotationSpline", None),
                data, ctx=ctx, float32=args.float32)]
    only = re.compile(args.only) if args.only else None
    rows = []
    for name, needs, build, kind in CASES:
        if only and not only.search(name):
            continue
        row = {"method": name}
        prepared = [prepare(lib, name, needs, build) for lib in libs]
        for lib, (status, what) in zip(libs, prepared):
            row[lib.name] = {"status": status}
            if status != "ok":
                row[lib.name]["reason"] = what
        ok = [i for i, (status, _) in enumerate(prepared) if status == "ok"]
        if len(ok) == 2:
            row["max_diff"] = max_diff(prepared[0][1][1], prepared[1][1][1], kind)
        times = [[], []]
        for p in range(args.passes):  # scipy and quatvk back to back, the order alternating
            for i in (ok if p % 2 == 0 else ok[::-1]):
                fn = prepared[i][1][0]
                t0 = time.perf_counter()
                fn()
                times[i].append(time.perf_counter() - t0)
        for i in ok:
            row[libs[i].name]["ms"] = 1e3 * statistics.median(times[i])
            row[libs[i].name]["passes_ms"] = [1e3 * x for x in times[i]]
        if len(ok) == 2:  # the median of the per-pass ratios (each pass pairs two neighbouring timings)
            ratios = [a / b for a, b in zip(times[0], times[1])]
            row["ratio"] = statistics.median(ratios)
            row["passes_ratio"] = ratios
        rows.append(row)
        print_row(row, libs)
        sys.stdout.flush()
    return rows


def cell(entry):
    if "ms" not in entry:
        return entry["status"]
    ms = entry["ms"]
    return f"{ms:.1f}" if ms >= 10 else f"{ms:.3g}"


def print_header():
    print(f"{'method':<28} {'scipy ms':>10} {'quatvk ms':>10} {'ratio':>8}  {'max diff':>9}")


def print_row(row, libs):
    ratio = f"{row['ratio']:.3g}x" if "ratio" in row else "-"
    diff = row.get("max_diff", "-")
    diff = f"{diff:.1e}" if isinstance(diff, float) else str(diff)
    print(f"{row['method']:<28} {cell(row['scipy']):>10} {cell(row['quatvk']):>10} {ratio:>8}  {diff:>9}")


# ---- 1b. RigidTransform against a float64 numpy reference (scipy 1.10 has no RigidTransform) -----------

def _np_pow(pose, p):
    """T^p for poses (N, 7) in float64 numpy: exp(p log T) in scipy's exponential coordinates."""
    q = pose[:, :4] * np.where(pose[:, 3:4] < 0, -1.0, 1.0)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    t = pose[:, 4:]
    s = np.linalg.norm(q[:, :3], axis=1)
    h = np.arctan2(s, q[:, 3])
    th = 2 * h
    u = q[:, :3] / np.where(s > 0, s, 1)[:, None]
    phi = th[:, None] * u
    th2 = th * th
    c2 = np.where(th < 1e-2, 1 / 12 + th2 / 720, (1 - h * q[:, 3] / np.where(s > 0, s, 1)) / np.where(th > 0, th2, 1))
    v = t - 0.5 * np.cross(phi, t) + c2[:, None] * (phi * np.sum(phi * t, 1)[:, None] - th2[:, None] * t)
    thp = abs(p) * th
    a = np.where(thp < 1e-4, 0.5 * thp, (1 - np.cos(thp)) / np.where(thp > 0, thp, 1))
    b = np.where(thp < 1e-4, thp * thp / 6, 1 - np.sin(thp) / np.where(thp > 0, thp, 1))
    V, w = p * v, np.sign(p) * u
    tp = V + a[:, None] * np.cross(w, V) + b[:, None] * (w * np.sum(w * V, 1)[:, None] - V)
    return np.concatenate([np.sin(p * h)[:, None] * u, np.cos(p * h)[:, None], tp], 1)


def _np_mean(pose, w):
    """Markley's mean rotation and the weighted mean translation, float64 numpy."""
    q = pose[:, :4] / np.linalg.norm(pose[:, :4], axis=1, keepdims=True)
    vals, vecs = np.linalg.eigh((q * w[:, None]).T @ q)
    m = vecs[:, -1] * (1 if vecs[3, -1] >= 0 else -1)
    return np.concatenate([m, w @ pose[:, 4:] / w.sum()])


def rigid_rows(args, ctx):
    """RigidTransform ** 0.37 and mean(weights) of N transforms against the numpy reference
    (column "scipy ms" holds the reference's time; ratio = reference ms / quatvk ms)."""
    rng = np.random.default_rng(2)
    pose = np.concatenate([rng.normal(size=(args.n, 4)), rng.uniform(-5, 5, (args.n, 3))], 1)
    pose[:, :4] /= np.linalg.norm(pose[:, :4], axis=1, keepdims=True)
    w = rng.uniform(0, 2, args.n)
    tf = quatvk.RigidTransform.from_matrix(quatvk.pose_to_matrix4(pose, ctx=ctx), ctx=ctx)
    cases = [("RigidTransform ** 0.37", lambda: _np_pow(pose, 0.37), lambda: (tf ** 0.37)._pose),
             ("RigidTransform.mean", lambda: _np_mean(pose, w)[None], lambda: tf.mean(w)._pose)]
    only = re.compile(args.only) if args.only else None
    rows = []
    for name, ref, ours in cases:
        if only and not only.search(name):
            continue
        a, b = ref(), ours()
        sign = np.where(np.sum(a[:CHECK_ITEMS, :4] * b[:CHECK_ITEMS, :4], 1) < 0, -1.0, 1.0)[:, None]
        diff = np.abs(np.concatenate([a[:CHECK_ITEMS, :4] * sign, a[:CHECK_ITEMS, 4:]], 1) - b[:CHECK_ITEMS])
        row = {"method": name, "max_diff": float(diff.max()), "scipy": {"status": "ok", "reference": "numpy float64"},
               "quatvk": {"status": "ok"}}
        times = [[], []]
        for p in range(args.passes):
            for i in ((0, 1) if p % 2 == 0 else (1, 0)):
                t0 = time.perf_counter()
                (ref, ours)[i]()
                times[i].append(time.perf_counter() - t0)
        row["scipy"]["ms"], row["quatvk"]["ms"] = (1e3 * statistics.median(x) for x in times)
        row["ratio"] = statistics.median(a / b for a, b in zip(*times))
        rows.append(row)
        print_row(row, None)
    return rows


# ---- 2. the call overhead -------------------------------------------------------------------------

def call_overhead(args, ctx):
    rng = np.random.default_rng(1)
    results = {}
    # one element
    q1 = quatvk.normalize(rng.normal(size=(1, 4)).astype(np.float32), ctx=ctx)
    reps = 200 if args.quick else 5000
    rounds = 3 if args.quick else 7
    py, cpp = [], []
    for _ in range(rounds):  # interleaved
        py.append(median_time(lambda: quatvk.to_matrix(q1, ctx=ctx), reps))
        cpp.append(statistics.median(quatvk._quatvk._time_cpp("to_matrix", q1, repeats=reps, ctx=ctx)))
    one = {"python_us": 1e6 * statistics.median(py), "cpp_us": 1e6 * statistics.median(cpp)}
    one["overhead_us"] = one["python_us"] - one["cpp_us"]
    from scipy.spatial.transform import Rotation as R
    q64 = q1[0].astype(np.float64)
    one["scipy_us"] = 1e6 * median_time(lambda: R.from_quat(q64).as_matrix(), reps)
    # the same call with the auto policy (Context("auto")): a one-element call stays on the host
    auto = quatvk.Context("auto" if args.device is None else args.device)
    if auto.policy == "auto":
        quatvk.to_matrix(q1, ctx=auto)
        one["auto_us"] = 1e6 * median_time(lambda: quatvk.to_matrix(q1, ctx=auto), reps)
        one["auto_path"] = auto.last_path
        one["auto_over_scipy"] = one["auto_us"] / one["scipy_us"]
    results["one_element_to_matrix"] = one

    # slerp of 4,194,304 pairs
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

    # to_matrix of 2,000,000 vs scipy
    n = 1 << 16 if args.quick else 2_000_000
    q = quatvk.normalize(rng.normal(size=(n, 4)).astype(np.float32), ctx=ctx)
    quatvk.to_matrix(q, ctx=ctx)
    ours, theirs = [], []
    q64 = q.astype(np.float64)
    for _ in range(rounds):
        ours.append(median_time(lambda: quatvk.to_matrix(q, ctx=ctx), 3))
        theirs.append(median_time(lambda: R.from_quat(q64).as_matrix(), 3))
    m = {"n": n, "quatvk_ms": 1e3 * statistics.median(ours), "scipy_ms": 1e3 * statistics.median(theirs)}
    m["speedup"] = m["scipy_ms"] / m["quatvk_ms"]
    results["to_matrix_vs_scipy"] = m
    return results


def write_json(path, results):
    """Writes results to path through a temporary file in the same folder, renamed when complete."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".part", dir=folder)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(results, f, indent=2)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=None, help="rotations per call in the table (default 1,000,000; "
                    "--quick: 65,536)")
    ap.add_argument("--passes", type=int, default=5, help="timed passes per method (default 5)")
    ap.add_argument("--json", default="bench_python.json", metavar="FILE", help="where to write the results "
                    "(default bench_python.json)")
    ap.add_argument("--device", default=None, help="quatvk's device (Context(D)); default: the default context")
    ap.add_argument("--float32", action="store_true", help="quatvk gets float32 copies of the inputs")
    ap.add_argument("--only", default=None, metavar="REGEX", help="only the table's methods matching REGEX")
    ap.add_argument("--table-only", action="store_true", help="skip the call-overhead measurements")
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke run, not for figures)")
    args = ap.parse_args()
    if args.n is None:
        args.n = 1 << 16 if args.quick else 1_000_000
    if args.n < 2 or args.passes < 1:
        ap.error("--n must be at least 2 and --passes at least 1")
    if not os.path.isdir(os.path.dirname(os.path.abspath(args.json))):
        ap.error(f"--json {args.json}: no such folder")
    import scipy
    ctx = quatvk.Context(args.device)
    results = {"device": ctx.device["name"], "quatvk": quatvk.__version__, "scipy": scipy.__version__,
               "numpy": np.__version__, "n": args.n, "passes": args.passes, "float32": args.float32,
               "quick": args.quick}
    print(f"quatvk {quatvk.__version__} on {ctx.device['name']} against scipy {scipy.__version__}: "
          f"{args.n} rotations, median of {args.passes} paired passes, ratio = scipy ms / quatvk ms")
    print_header()
    results["rotation"] = rotation_table(args, ctx)
    results["rigid"] = rigid_rows(args, ctx)  # the "scipy ms" column: a float64 numpy reference
    if not args.table_only:
        results.update(call_overhead(args, ctx))
        print(json.dumps({k: results[k] for k in ("one_element_to_matrix", "slerp_pairs", "to_matrix_vs_scipy")},
                         indent=2))
    write_json(args.json, results)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
