"""quatvk.align_ransac: recovery with gross outliers, the result objects, determinism, GPU against
the CPU reference, no consensus, bad arguments."""
import numpy as np
import pytest

import quatvk

NO_CONSENSUS = 64


def _rotation(rng):
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _problems(groups=1, n=100, outliers=0.7, seed=1, noise=0.005):
    rng = np.random.default_rng(seed)
    src, dst, truth, rots, ts = [], [], [], [], []
    for _ in range(groups):
        r, t = _rotation(rng), rng.uniform(-3, 3, size=3)
        a = rng.uniform(-1, 1, size=(n, 3))
        b = a @ r.T + t + rng.normal(scale=noise, size=(n, 3))
        bad = rng.permutation(n)[:round(outliers * n)]
        b[bad] = t + rng.uniform(-2, 2, size=(len(bad), 3))
        inl = np.ones(n, bool)
        inl[bad] = False
        src.append(a), dst.append(b), truth.append(inl), rots.append(r), ts.append(t)
    offsets = np.arange(groups + 1) * n
    return (np.concatenate(src).astype(np.float32), np.concatenate(dst).astype(np.float32), offsets,
            np.concatenate(truth), rots, ts)


def _angle(r1, r2):
    c = (np.trace(r1.T @ r2) - 1) / 2
    return np.arccos(np.clip(c, -1, 1))


@pytest.mark.parametrize("device", ["gpu", "cpu"])
def test_one_problem_recovers_the_motion(device, request):
    ctx = request.getfixturevalue(device)
    src, dst, _, truth, rots, ts = _problems()
    r = quatvk.align_ransac(src, dst, threshold=0.025, hypotheses=512, ctx=ctx)
    assert isinstance(r, quatvk.RansacResult) and isinstance(r, quatvk.AlignResult)
    assert r.inliers.dtype == np.bool_ and r.inliers.shape == (100,)
    assert r.flags == 0
    assert _angle(r.matrix, rots[0]) < 0.01
    assert np.linalg.norm(r.translation - ts[0]) < 0.01
    assert np.array_equal(r.inliers, truth)
    assert r.weight == truth.sum()
    # The Horn fit of the inliers alone: the same rotation (same data, same path).
    h = quatvk.align(src[r.inliers], dst[r.inliers], ctx=ctx)
    assert np.abs(h.quat - r.quat).max() < 1e-6
    assert abs(h.rmsd - r.rmsd) < 1e-6
    assert r.covariance.shape == (6, 6) and np.all(np.isfinite(r.covariance))


@pytest.mark.parametrize("device", ["gpu", "cpu"])
def test_groups_recover_and_are_deterministic(device, request):
    ctx = request.getfixturevalue(device)
    src, dst, off, truth, rots, ts = _problems(groups=60, seed=2)
    d = quatvk.align_ransac(src, dst, off, threshold=0.025, hypotheses=256, seed=5, ctx=ctx)
    assert set(d) >= {"quat", "translation", "scale", "rmsd", "flags", "covariance", "inliers"}
    assert d["inliers"].shape == (len(src),) and d["inliers"].dtype == np.bool_
    assert d["quat"].shape == (60, 4) and d["flags"].dtype == np.uint32
    ok = 0
    for g in range(60):
        x, y, z, w = d["quat"][g]
        m = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        ok += _angle(m, rots[g]) < 0.01 and np.linalg.norm(d["translation"][g] - ts[g]) < 0.01
    assert ok >= 57
    e = quatvk.align_ransac(src, dst, off, threshold=0.025, hypotheses=256, seed=5, ctx=ctx)
    for k in d:
        assert np.array_equal(d[k], e[k], equal_nan=True), k


def test_gpu_against_cpu(gpu, cpu):
    src, dst, off, *_ = _problems(groups=40, n=60, outliers=0.5, seed=3)
    g = quatvk.align_ransac(src, dst, off, threshold=0.025, ctx=gpu)
    c = quatvk.align_ransac(src, dst, off, threshold=0.025, ctx=cpu)
    same = 0
    for k in range(40):
        s = slice(off[k], off[k + 1])
        if np.array_equal(g["inliers"][s], c["inliers"][s]):
            same += 1
            assert np.abs(np.abs(np.dot(g["quat"][k], c["quat"][k])) - 1) < 1e-9
    assert same >= 38


def test_no_consensus(gpu):
    src = np.zeros((2, 3), np.float32)
    with pytest.raises(ValueError, match="no consensus"):
        quatvk.align_ransac(src, src, threshold=0.1, ctx=gpu)
    line = np.outer(np.arange(10), [1, 2, 3]).astype(np.float32)
    with pytest.raises(ValueError, match="no consensus"):
        quatvk.align_ransac(line, line, threshold=0.1, ctx=gpu)
    # In groups it is a flag: identity, zero translation, no inliers.
    a, b, _, _, _, _ = _problems(seed=4, outliers=0.2, n=20)
    src = np.concatenate([line, a])
    dst = np.concatenate([line, b])
    d = quatvk.align_ransac(src, dst, [0, 0, 10, 30], threshold=0.025, ctx=gpu)
    assert list(d["flags"][:2]) == [NO_CONSENSUS, NO_CONSENSUS]
    assert d["flags"][2] & NO_CONSENSUS == 0
    assert np.array_equal(d["quat"][:2], [[0, 0, 0, 1], [0, 0, 0, 1]])
    assert np.all(d["translation"][:2] == 0)
    assert not d["inliers"][:10].any() and d["inliers"][10:].sum() >= 15


def test_bad_arguments(gpu):
    src, dst, *_ = _problems(n=10, outliers=0)
    for thr in (0, -1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="threshold"):
            quatvk.align_ransac(src, dst, threshold=thr, ctx=gpu)
    with pytest.raises(ValueError, match="hypotheses"):
        quatvk.align_ransac(src, dst, threshold=0.1, hypotheses=0, ctx=gpu)
    with pytest.raises(ValueError, match="points"):
        quatvk.align_ransac(src, dst[:9], threshold=0.1, ctx=gpu)
    with pytest.raises(ValueError):
        quatvk.align_ransac(src, dst[:, :2], threshold=0.1, ctx=gpu)
    with pytest.raises(ValueError, match="offsets"):
        quatvk.align_ransac(src, dst, [0, 5], threshold=0.1, ctx=gpu)
    with pytest.raises(TypeError):
        quatvk.align_ransac(src, dst, ctx=gpu)  # threshold is required
    bad = src.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError):
        quatvk.align_ransac(bad, dst, threshold=0.1, ctx=gpu)


def test_result_class_is_not_constructible():
    with pytest.raises(TypeError, match="align_ransac"):
        quatvk.RansacResult()
