"""The covariance of quatvk.align / quatvk.align_groups: shapes, dtype, agreement of the GPU and the
CPU reference, a closed form, and NaN with a flag for degenerate problems."""
import numpy as np

import quatvk

NO_COVARIANCE = 16  # kAlignNoCovariance; the other flags also mean "all NaN"


def _problem(n=200, seed=3, noise=0.02):
    rng = np.random.default_rng(seed)
    src = rng.normal(size=(n, 3)) * [2.0, 1.4, 0.8] + [1.0, 0.5, -1.0]
    c, s = np.cos(0.7), np.sin(0.7)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    dst = src @ rot.T + [3.0, -2.0, 5.0] + rng.normal(scale=noise, size=(n, 3))
    return src.astype(np.float32), dst.astype(np.float32)


def test_align_covariance_shape_and_gpu_vs_cpu(gpu, cpu):
    src, dst = _problem()
    g = quatvk.align(src, dst, ctx=gpu)
    c = quatvk.align(src, dst, ctx=cpu)
    assert g.covariance.shape == (6, 6) and g.covariance.dtype == np.float64
    assert g.flags == 0 and c.flags == 0
    np.testing.assert_allclose(c.covariance, c.covariance.T, rtol=0, atol=1e-12 * np.abs(c.covariance).max())
    assert np.all(np.linalg.eigvalsh(c.covariance) > 0)
    scale = np.sqrt(np.outer(np.diag(c.covariance), np.diag(c.covariance)))
    assert np.all(np.abs(g.covariance - c.covariance) <= 1e-3 * scale)


def test_align_groups_covariance_shape(gpu, cpu):
    src, dst = _problem()
    line = np.array([[k, 0, 0] for k in range(4)], np.float32)
    src2 = np.concatenate([src, line, src[:2]])
    dst2 = np.concatenate([dst, line[:, [1, 0, 2]], dst[:2]])
    off = np.array([0, 200, 204, 206])
    for ctx in (gpu, cpu):
        out = quatvk.align_groups(src2, dst2, off, ctx=ctx)
        cov = out["covariance"]
        assert cov.shape == (3, 6, 6) and cov.dtype == np.float64
        one = quatvk.align(src, dst, ctx=ctx)
        scale = np.sqrt(np.outer(np.diag(one.covariance), np.diag(one.covariance)))
        assert np.all(np.abs(cov[0] - one.covariance) <= 1e-3 * scale)
        assert out["flags"][1] & 2 and np.all(np.isnan(cov[1]))  # collinear: degenerate
        assert out["flags"][2] & 1 and np.all(np.isnan(cov[2]))  # two points: too few
    empty = quatvk.align_groups(src[:0], dst[:0], np.array([0, 0]), ctx=cpu)
    assert empty["covariance"].shape == (1, 6, 6) and np.all(np.isnan(empty["covariance"]))


def test_align_covariance_closed_form(cpu):
    L, eps = 2.0, 0.01
    src = np.concatenate([np.eye(3), -np.eye(3)]) * L
    r = quatvk.align(src.astype(np.float32), ((1 + eps) * src).astype(np.float32), ctx=cpu)
    s2 = 6 * (eps * L) ** 2 / 12  # sum |r|^2 / (3N - 6)
    want = np.diag([s2 / (4 * (1 + eps) * L * L)] * 3 + [s2 / 6] * 3)
    np.testing.assert_allclose(r.covariance, want, rtol=1e-4, atol=1e-12)
    assert r.flags & NO_COVARIANCE == 0
