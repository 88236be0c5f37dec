"""quatvk.pose_sclerp, pose_pow and pose_mean (screw motion and the rigid mean), on the default device
and on Context("cpu"): closed forms (pure translation: linear interpolation; pure rotation: slerp; a
screw with pitch), q and -q, t outside [0, 1], N = 0, 1 and sizes off the workgroup, the errors, and
RigidTransform's ** and mean on them against the exponential-coordinate path they replace."""
import numpy as np
import pytest

import quatvk
from quatvk import RigidTransform, Rotation

TOL = 2e-6  # kPoseTol


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def qmul(a, b):
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz], -1)


def axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([axis * np.sin(angle / 2), [np.cos(angle / 2)]])


def screw(axis, point, theta, pitch):
    """x -> R (x - c) + c + pitch theta u about the unit axis u through c."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    q = axis_angle(u, theta)
    rc = Rotation.from_quat(q).apply(point)
    return np.concatenate([q, np.asarray(point) - rc + pitch * theta * u])


def pose_err(got, want):
    got, want = np.atleast_2d(got).astype(np.float64), np.atleast_2d(want).astype(np.float64)
    s = np.where(np.sum(got[:, :4] * want[:, :4], axis=1) < 0, -1.0, 1.0)[:, None]
    eq = np.max(np.abs(got[:, :4] - s * want[:, :4]), axis=1)
    et = np.max(np.abs(got[:, 4:] - want[:, 4:]), axis=1) / np.maximum(1, np.linalg.norm(want[:, 4:], axis=1))
    return float(np.max(np.maximum(eq, et), initial=0))


def random_poses(n, seed):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.concatenate([q, rng.uniform(-5, 5, (n, 3))], 1)


def test_closed_forms(ctx):
    ident = [0, 0, 0, 1]
    for t in (-1.5, 0.0, 0.3, 1.0, 2.0):
        a, b = np.array(ident + [1, -2, 3.0]), np.array(ident + [-4, 6, 0.5])
        got = quatvk.pose_sclerp(a, b, t, ctx=ctx)
        assert got.shape == (7,) and got.dtype == np.float32
        assert pose_err(got, np.concatenate([ident, a[4:] + t * (b[4:] - a[4:])])) <= TOL * max(1, abs(t))
        qa, qb = axis_angle([1, 2, -1], 0.7), axis_angle([-2, 0.5, 1], 2.2)
        got = quatvk.pose_sclerp(np.r_[qa, 0, 0, 0], np.r_[qb, 0, 0, 0], t, ctx=ctx)
        want = quatvk.slerp(qa, qb, t).astype(np.float64)
        assert pose_err(got, np.r_[want, 0, 0, 0]) <= TOL * max(1, abs(t), abs(1 - t))
        T = screw([0.48, 0.6, 0.64], [1, -2, 0.5], 2.0, 0.3)
        want = screw([0.48, 0.6, 0.64], [1, -2, 0.5], 2.0 * t, 0.3)
        assert pose_err(quatvk.pose_pow(T, t, ctx=ctx), want) <= TOL * max(1, abs(t), abs(1 - t))
    # a half-turn: +90 degrees about x at t = 1/2 (the canonical sign's way round), exactly
    got = quatvk.pose_pow([1, 0, 0, 0, 1, 2, 3], 0.5, ctx=ctx)
    assert pose_err(got, np.r_[axis_angle([1, 0, 0], np.pi / 2), 0.5, 2.5, 0.5]) <= TOL


def test_ends_signs_broadcast_sizes(ctx):
    for n in (0, 1, 3, 65):
        a, b = random_poses(n, 1 + n), random_poses(n, 2 + n)
        t = np.random.default_rng(n).uniform(-1, 2, n)
        got = quatvk.pose_sclerp(a, b, t, ctx=ctx)
        assert got.shape == (n, 7)
        if n == 0:
            continue
        neg = np.concatenate([-a[:, :4], a[:, 4:]], 1)
        assert pose_err(quatvk.pose_sclerp(neg, b, t, ctx=ctx), got) <= 1e-6
        assert np.all(got[:, 3] >= 0)
        canon = np.where(a[:, 3:4] < 0, -1, 1) * a[:, :4]
        assert pose_err(quatvk.pose_sclerp(a, b, 0.0, ctx=ctx), np.concatenate([canon, a[:, 4:]], 1)) <= TOL
        assert pose_err(quatvk.pose_sclerp(a, b, 1.0, ctx=ctx), b) <= TOL
        # one a for all, one t for all: the same numbers as spelled out
        one_a = quatvk.pose_sclerp(a[0], b, t, ctx=ctx)
        assert pose_err(one_a, quatvk.pose_sclerp(np.repeat(a[:1], n, 0), b, t, ctx=ctx)) <= 1e-6
        one_t = quatvk.pose_sclerp(a, b, 0.25, ctx=ctx)
        assert pose_err(one_t, quatvk.pose_sclerp(a, b, np.full(n, 0.25), ctx=ctx)) <= 1e-6
        # a to b and on: sclerp(a, b, t) = a o pow(a^-1 b, t)
        rel = quatvk.pose_compose(quatvk.pose_inverse(a, ctx=ctx), b, ctx=ctx)
        via = quatvk.pose_compose(a, quatvk.pose_pow(rel, t, ctx=ctx), ctx=ctx)
        assert pose_err(got, via) <= 8 * TOL


def test_errors(ctx):
    a = random_poses(3, 5)
    with pytest.raises(ValueError, match=r"t\[1\]"):
        quatvk.pose_sclerp(a, a, [0.5, np.nan, 0.5], ctx=ctx)
    with pytest.raises(ValueError, match=r"t\[2\]"):
        quatvk.pose_sclerp(a, a, [0.5, 0.5, 1e6], ctx=ctx)
    with pytest.raises(ValueError, match="items"):
        quatvk.pose_sclerp(a, a[:2], 0.5, ctx=ctx)
    with pytest.raises(ValueError, match="shape"):
        quatvk.pose_pow(a[:, :6], 0.5, ctx=ctx)
    bad = a.copy()
    bad[1, 5] = np.inf
    with pytest.raises(ValueError, match=r"b\[1\]"):
        quatvk.pose_sclerp(a, bad, 0.5, ctx=ctx)
    bad[1] = [0, 0, 0, 0, 1, 2, 3]
    with pytest.raises(ValueError, match="zero"):
        quatvk.pose_pow(bad, 0.5, ctx=ctx)
    with pytest.raises(ValueError, match="weights"):
        quatvk.pose_mean(a, [1, 2], ctx=ctx)
    with pytest.raises(ValueError, match="weights"):
        quatvk.pose_mean(a, [1, np.nan, 2], ctx=ctx)


def test_pose_mean(ctx):
    p = random_poses(40, 9)
    w = np.random.default_rng(3).uniform(0, 2, 40)
    r = quatvk.pose_mean(p, w, ctx=ctx)
    m = quatvk.mean(p[:, :4], w, ctx=ctx)
    assert r["pose"].shape == (7,) and r["flags"] == m.flags
    assert np.max(np.abs(r["pose"][:4] - m.quat)) <= 4 * TOL
    t = w @ p[:, 4:].astype(np.float32).astype(np.float64) / w.sum()
    assert np.max(np.abs(r["pose"][4:] - t)) <= 1e-6
    z = quatvk.pose_mean(p, np.zeros(40), ctx=ctx)
    assert z["flags"] & 4 and np.array_equal(z["pose"], [0, 0, 0, 1, 0, 0, 0])


def test_rigid_transform_pow_and_mean_on_the_new_ops(ctx):
    m = quatvk.pose_to_matrix4(random_poses(33, 12).astype(np.float32))
    tf = RigidTransform.from_matrix(m, ctx=ctx)
    e = tf.as_exp_coords().astype(np.float64)
    for p in (0.3, -2.5, 2.0, 7.0):
        old = RigidTransform.from_exp_coords(e * p, ctx=ctx)  # the exponential-coordinate path
        got = tf ** p
        assert pose_err(got._pose, old._pose) <= 4 * TOL * max(1, abs(p)), p
    big = tf ** 1e5  # beyond pose_pow's t: the exponential coordinates as before
    assert pose_err(big._pose, RigidTransform.from_exp_coords(e * 1e5, ctx=ctx)._pose) == 0
    w = np.linspace(0.5, 2, 33)
    mean = tf.mean(w)
    q = tf.rotation.mean(w).as_quat()
    assert np.max(np.abs(mean.rotation.as_quat() - q)) <= 4 * TOL
    want_t = w @ tf.translation.astype(np.float64) / w.sum()
    assert np.max(np.abs(mean.translation - want_t)) <= TOL * max(1, np.linalg.norm(want_t))
