"""Modified Rodrigues parameters: quatvk.to_mrp / from_mrp and Rotation.as_mrp / from_mrp against
scipy (float64) and Context("cpu"): closed forms, q and -q, round trips, 180 degrees, |p| > 1,
shapes and errors."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

import quatvk
from qdata import random_quats


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def canonical(q):
    q = np.array(q, np.float64).reshape(-1, 4)
    return np.where((q[:, 3] < 0)[:, None], -q, q)


def quat_err(a, b):
    """Max component difference, either sign."""
    a, b = np.asarray(a, np.float64).reshape(-1, 4), np.asarray(b, np.float64).reshape(-1, 4)
    return np.max(np.minimum(np.abs(a - b).max(axis=1), np.abs(a + b).max(axis=1)), initial=0)


def test_closed_forms(ctx, tol):
    t8 = np.tan(np.pi / 8)
    q = np.array([[0, 0, 0, 1], [np.sin(5e-8), 0, 0, np.cos(5e-8)], [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)],
                  [0, 1, 0, 0], [0, 0, 0, -1]], np.float32)
    p = quatvk.to_mrp(q, ctx=ctx)
    assert p.dtype == np.float32 and p.shape == (5, 3)
    want = np.array([[0, 0, 0], [np.tan(2.5e-8), 0, 0], [0, 0, t8], [0, 1, 0], [0, 0, 0]])
    assert np.abs(p - want).max() <= tol["kMrpTol"]
    assert p[1, 0] == pytest.approx(2.5e-8, rel=1e-5)  # tiny angles keep their relative accuracy
    back = quatvk.from_mrp(want, ctx=ctx)
    assert np.abs(back - canonical(q)).max() <= tol["kQuatTol"]
    # |p| = 1: 180 degrees
    assert np.abs(quatvk.from_mrp([0, 0, 1.0], ctx=ctx) - [0, 0, 1, 0]).max() <= tol["kQuatTol"]


def test_against_scipy_and_sign(ctx, tol):
    q = random_quats(2000, seed=11).astype(np.float64)
    q[::3] *= -1
    q[5] = [0, 0, 1, 1e-7]
    q[6] = [0.6, 0, -0.8, 0]
    q /= np.linalg.norm(q, axis=1)[:, None]
    q32 = q.astype(np.float32)
    p = quatvk.to_mrp(q32, ctx=ctx)
    ref = R.from_quat(q32.astype(np.float64)).as_mrp()
    # at w == 0 exactly p and -p are the same rotation (scipy keeps xyz, quatvk the canonical sign)
    d = np.minimum(np.abs(p - ref).max(axis=1), np.abs(p + ref).max(axis=1) + (q32[:, 3] != 0) * 1.0)
    assert d.max() <= tol["kMrpTol"]
    assert np.array_equal(p, quatvk.to_mrp(-q32, ctx=ctx))  # q and -q: the same bits
    assert np.linalg.norm(p.astype(np.float64), axis=1).max() <= 1 + 1e-6
    # from_mrp, |p| up to 100 (angles beyond 180 degrees), the canonical sign
    rng = np.random.default_rng(3)
    v = rng.normal(size=(1001, 3)) * np.exp(rng.uniform(-8, 4.6, size=(1001, 1)))
    out = quatvk.from_mrp(v, ctx=ctx)
    assert out.shape == (1001, 4) and (out[:, 3] >= 0).all()
    assert quat_err(out, R.from_mrp(v.astype(np.float32).astype(np.float64)).as_quat()) <= tol["kQuatTol"]
    # round trip
    assert quat_err(quatvk.from_mrp(p, ctx=ctx), q32) <= 2 * tol["kQuatTol"]


def test_gpu_matches_cpu(gpu, cpu, tol):
    for n in (0, 1, 3, 255, 257, 1000):
        q = random_quats(n, seed=n + 1)
        a, b = quatvk.to_mrp(q, ctx=gpu), quatvk.to_mrp(q, ctx=cpu)
        assert a.shape == b.shape == (n, 3)
        assert np.abs(a - b).max(initial=0) <= tol["kMrpTol"]
        v = np.random.default_rng(n).normal(size=(n, 3)).astype(np.float32) * 3
        assert quat_err(quatvk.from_mrp(v, ctx=gpu), quatvk.from_mrp(v, ctx=cpu)) <= tol["kQuatTol"]


def test_shapes_and_errors(ctx):
    assert quatvk.to_mrp([0, 0, 0, 1.0], ctx=ctx).shape == (3,)
    assert quatvk.from_mrp([0, 0, 0.0], ctx=ctx).shape == (4,)
    assert quatvk.from_mrp(np.zeros((0, 3)), ctx=ctx).shape == (0, 4)
    assert quatvk.to_mrp(np.zeros((0, 4)), ctx=ctx).shape == (0, 3)
    with pytest.raises(ValueError, match=r"from_mrp: mrp\[1\] = .*NaN or infinity"):
        quatvk.from_mrp([[0, 0, 0], [0, np.nan, 0]], ctx=ctx)
    with pytest.raises(ValueError, match=r"from_mrp: mrp\[0\]"):
        quatvk.from_mrp([[np.inf, 0, 0]], ctx=ctx)
    with pytest.raises(ValueError, match="zero or non-finite norm"):
        quatvk.to_mrp([[0, 0, 0, 0]], ctx=ctx)
    with pytest.raises(ValueError):
        quatvk.from_mrp([[1, 2]], ctx=ctx)
    # |p| beyond float32's range of squares: the identity (360 degrees)
    assert quat_err(quatvk.from_mrp([[1e30, -3e38, 2e38]], ctx=ctx), [[0, 0, 0, 1]]) <= 1e-6


def test_rotation_from_mrp_as_mrp(ctx, tol):
    p = np.array([[1, 2, 2], [1, -1, 0.5], [0, 0, 0], [0, 0, 1], [0.1, -0.2, 0.3]])
    r = quatvk.Rotation.from_mrp(p, ctx=ctx)
    s = R.from_mrp(p)
    assert len(r) == 5
    assert np.abs(r.as_quat() - s.as_quat()).max() <= tol["kQuatTol"]  # scipy's sign, w < 0 beyond 180
    assert np.abs(r.as_mrp() - s.as_mrp()).max() <= tol["kMrpTol"]
    one = quatvk.Rotation.from_mrp([0, 0, 1.0], ctx=ctx)
    assert one.as_quat().shape == (4,) and one.as_mrp().shape == (3,)
    assert quatvk.Rotation.from_mrp([[0, 0, 1.0]], ctx=ctx).as_mrp().shape == (1, 3)
    # 180 degrees with a negative first component: scipy's as_mrp keeps xyz
    half = quatvk.Rotation.from_quat([-0.6, 0, 0.8, 0], ctx=ctx)
    assert np.abs(half.as_mrp() - R.from_quat([-0.6, 0, 0.8, 0]).as_mrp()).max() <= tol["kMrpTol"]
    for bad in ([1, 2], [[1, 2, 3, 4]], np.zeros((2, 2, 3))):
        with pytest.raises(ValueError, match="Expected `mrp` to have shape"):
            quatvk.Rotation.from_mrp(bad, ctx=ctx)
    with pytest.raises(ValueError, match="NaN or infinity"):
        quatvk.Rotation.from_mrp([0, np.nan, 0], ctx=ctx)
