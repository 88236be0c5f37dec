"""Robust alignment (quatvk.align / quatvk.align_groups with robust=): a quarter of gross outliers,
every loss on the GPU and the CPU reference, robust=None unchanged bit for bit, the per-point outputs,
the covariance of a Cauchy fit, bad input and flags, and the Dask helper passing the keywords on."""
import numpy as np
import pytest

import quatvk

LOSSES = ["huber", "cauchy", "geman_mcclure", "tls"]
ROBUST_FAILED = 32
THRESHOLD = 0.05  # 5 sigma of the noise


def _bound(loss):
    # Huber's influence stays bounded, not zero: with a quarter of outliers its bias is a few c over the spread.
    return 0.06 if loss == "huber" else 0.02


def _rot(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    m = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return q * np.sign(w), m


def _groups(G, n=16, bad=4, seed=3, noise=0.01):
    rng = np.random.default_rng(seed)
    src, dst, truth, out = [], [], [], []
    for _ in range(G):
        q, m = _rot(rng)
        a = rng.uniform(-1, 1, size=(n, 3))
        b = a @ m.T + rng.uniform(-5, 5, size=3) + rng.normal(scale=noise, size=(n, 3))
        o = np.zeros(n, bool)
        o[1::n // bad] = True
        d = rng.normal(size=(bad, 3))
        b[o] += d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(5, 10, size=(bad, 1))
        src.append(a), dst.append(b), truth.append(q), out.append(o)
    offsets = np.arange(G + 1) * n
    return (np.concatenate(src).astype(np.float32), np.concatenate(dst).astype(np.float32), offsets,
            np.array(truth), np.concatenate(out))


def _angle(q, r):
    return 2 * np.arccos(np.minimum(1.0, np.abs(np.sum(q * r, axis=-1))))


@pytest.mark.parametrize("loss", LOSSES)
def test_robust_groups_recover_the_truth(gpu, cpu, loss):
    src, dst, off, truth, out = _groups(133)  # not a multiple of the workgroup size
    plain = quatvk.align_groups(src, dst, off, ctx=cpu)
    assert _angle(plain["quat"], truth).max() > 0.1
    res = {}
    for name, ctx in (("gpu", gpu), ("cpu", cpu)):
        r = quatvk.align_groups(src, dst, off, robust=loss, threshold=THRESHOLD, ctx=ctx)
        assert np.all(r["flags"] == 0)
        assert _angle(r["quat"], truth).max() < _bound(loss)
        assert r["inliers"].shape == (len(src),) and r["inliers"].dtype == np.bool_
        assert r["weights"].shape == (len(src),) and r["weights"].dtype == np.float64
        assert np.array_equal(r["inliers"], ~out)
        res[name] = r
    assert _angle(res["gpu"]["quat"], res["cpu"]["quat"]).max() < 2e-5


@pytest.mark.parametrize("loss", LOSSES)
def test_robust_single_and_threshold(gpu, cpu, loss):
    src, dst, off, truth, out = _groups(1, seed=9)
    for ctx in (gpu, cpu):
        for thr in (None, THRESHOLD) if loss == "geman_mcclure" else (THRESHOLD,):
            r = quatvk.align(src, dst, robust=loss, threshold=thr, ctx=ctx)
            assert isinstance(r, quatvk.AlignResult) and isinstance(r, quatvk.RobustAlignResult)
            assert _angle(r.quat, truth[0]) < _bound(loss)
            assert r.flags == 0
            assert np.array_equal(r.inliers, ~out)
            assert np.all(r.weights[out] < 0.05) and np.all(r.weights[~out] > 0.2)
            assert r.weight == pytest.approx(r.weights.sum(), rel=1e-12)
            assert np.isnan(r.threshold) if thr is None else r.threshold == thr


def test_robust_none_is_the_plain_call(gpu, cpu):
    src, dst, off, _, _ = _groups(20)
    for ctx in (gpu, cpu):
        a = quatvk.align_groups(src, dst, off, ctx=ctx)
        b = quatvk.align_groups(src, dst, off, robust=None, ctx=ctx)
        assert a.keys() == b.keys() and "inliers" not in b
        for k in a:
            assert a[k].tobytes() == b[k].tobytes()
        p = quatvk.align(src[:16], dst[:16], ctx=ctx)
        r = quatvk.align(src[:16], dst[:16], robust=None, ctx=ctx)
        assert type(r) is quatvk.AlignResult
        assert p.quat.tobytes() == r.quat.tobytes() and p.covariance.tobytes() == r.covariance.tobytes()


def test_cauchy_covariance_near_the_inlier_only_fit(gpu, cpu):
    src, dst, off, _, out = _groups(20, seed=5)
    keep = ~out
    off_in = np.concatenate([[0], np.cumsum([keep[off[g]:off[g + 1]].sum() for g in range(20)])])
    for ctx in (gpu, cpu):
        ref = quatvk.align_groups(src[keep], dst[keep], off_in, ctx=ctx)["covariance"]
        r = quatvk.align_groups(src, dst, off, robust="cauchy", threshold=THRESHOLD, ctx=ctx)["covariance"]
        ratio = np.diagonal(r, axis1=1, axis2=2) / np.diagonal(ref, axis1=1, axis2=2)
        assert np.all(ratio < 2) and np.all(ratio > 0.5)


def test_bad_input(cpu, gpu):
    src, dst, off, _, _ = _groups(2)
    for ctx in (gpu, cpu):
        for kw in ({"robust": "bisquare"}, {"robust": "huber", "threshold": 0.0}, {"robust": "huber", "threshold": -1},
                   {"robust": "tls", "threshold": float("nan")}, {"robust": "cauchy", "threshold": float("inf")},
                   {"threshold": 0.1}, {"robust": 3}):
            with pytest.raises(ValueError):
                quatvk.align(src[:16], dst[:16], ctx=ctx, **kw)
            with pytest.raises(ValueError):
                quatvk.align_groups(src, dst, off, ctx=ctx, **kw)
        with pytest.raises(ValueError, match="fewer than 3"):
            quatvk.align(src[:2], dst[:2], robust="huber", ctx=ctx)
        with pytest.raises(ValueError, match="rejected"):
            quatvk.align(src[:16], dst[:16], robust="tls", threshold=1e-9, ctx=ctx)


def test_groups_flags_empty_and_two_points(gpu, cpu):
    src, dst, _, _, _ = _groups(1)
    s = np.concatenate([src[:2], src]).astype(np.float32)
    d = np.concatenate([dst[:2], dst]).astype(np.float32)
    off = [0, 0, 2, 18]
    for ctx in (gpu, cpu):
        r = quatvk.align_groups(s, d, off, robust="cauchy", ctx=ctx)
        assert r["flags"][0] & ROBUST_FAILED and r["flags"][1] & ROBUST_FAILED and r["flags"][2] == 0
        assert np.all(np.isfinite(r["quat"]))
        assert not r["inliers"][:2].any() and np.all(r["weights"][:2] == 0)
        e = quatvk.align_groups(s[:0], d[:0], [0], robust="huber", ctx=ctx)
        assert e["quat"].shape == (0, 4) and e["inliers"].shape == (0,)


def test_dask_passes_robust_on(gpu):
    qd = pytest.importorskip("quatvk.dask")
    pytest.importorskip("dask.array")
    src, dst, off, truth, _ = _groups(30)
    r = qd.align_groups(src, dst, off, robust="tls", threshold=THRESHOLD, points_per_chunk=100)
    q = np.asarray(r["quat"].compute())
    ref = quatvk.align_groups(src, dst, off, robust="tls", threshold=THRESHOLD)
    assert _angle(q, truth).max() < 0.02
    assert _angle(q, ref["quat"]).max() < 2e-5
