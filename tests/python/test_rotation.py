"""quatvk.Rotation and quatvk.Slerp against scipy.spatial.transform's (same shapes, exceptions
and sign conventions where scipy fixes them), on the default device and on Context("cpu")."""
import pickle
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as SR
from scipy.spatial.transform import Slerp as SSlerp

import quatvk
from quatvk import Rotation, Slerp
from qdata import SEQS, mixed_quats, quat_err, rot_angle_err


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def pair(q, ctx):
    return Rotation.from_quat(q, ctx=ctx), SR.from_quat(np.asarray(q, dtype=np.float64))


def test_from_quat_as_quat(ctx, tol):
    q = mixed_quats(n=500, seed=31)
    r, s = pair(q, ctx)
    assert len(r) == len(s) and not r.single
    a = r.as_quat()
    assert a.shape == (len(q), 4) and a.dtype == np.float32
    assert np.abs(a - s.as_quat()).max() <= tol["kQuatTol"]  # from_quat keeps the sign, as scipy
    one, sone = pair(q[3], ctx)
    assert one.single and one.as_quat().shape == (4,)
    assert np.abs(one.as_quat() - sone.as_quat()).max() <= tol["kQuatTol"]
    nn = Rotation(q[:4] / np.linalg.norm(q[:4], axis=1, keepdims=True), normalize=False, ctx=ctx)
    assert nn.as_quat().dtype == np.float32
    with pytest.raises(ValueError):
        Rotation.from_quat(np.zeros(4), ctx=ctx)
    with pytest.raises(ValueError):
        SR.from_quat(np.zeros(4))
    with pytest.raises(ValueError):
        Rotation.from_quat(np.ones((3, 3)), ctx=ctx)


def test_matrix(ctx, tol):
    q = mixed_quats(n=500, seed=32)
    r, s = pair(q, ctx)
    assert np.abs(r.as_matrix() - s.as_matrix()).max() <= tol["kMatrixTol"]
    m = s.as_matrix()
    r2 = Rotation.from_matrix(m, ctx=ctx)
    assert quat_err(r2.as_quat(), SR.from_matrix(m).as_quat()) <= tol["kQuatTol"]
    assert np.all(r2.as_quat()[:, 3] >= 0)
    assert Rotation.from_matrix(m[0], ctx=ctx).single and r[0].as_matrix().shape == (3, 3)
    with pytest.raises(ValueError):
        Rotation.from_matrix(np.ones((2, 3)), ctx=ctx)
    flip = np.diag([1.0, 1.0, -1.0])  # a reflection: scipy's rotation of it, as scipy
    assert quat_err(Rotation.from_matrix(flip, ctx=ctx).as_quat(), SR.from_matrix(flip).as_quat()) <= tol["kQuatTol"]
    with pytest.raises(ValueError, match="NaN or infinity"):
        Rotation.from_matrix(np.full((3, 3), np.nan), ctx=ctx)


def test_rotvec(ctx, tol):
    q = mixed_quats(n=500, seed=33)
    r, s = pair(q, ctx)
    v, sv = r.as_rotvec(), s.as_rotvec()
    err = np.abs(v - sv).max(axis=1)
    at_pi = np.abs(np.linalg.norm(sv, axis=1) - np.pi) < 1e-5
    err[at_pi] = np.minimum(err[at_pi], np.abs(v + sv).max(axis=1)[at_pi])
    assert err.max() <= tol["kAngleTol"]
    d = r.as_rotvec(degrees=True)
    assert np.abs(np.radians(d.astype(float)) - v).max() <= 2 * tol["kAngleTol"]
    rv = np.random.default_rng(34).normal(size=(300, 3)) * 2
    assert quat_err(Rotation.from_rotvec(rv, ctx=ctx).as_quat(), SR.from_rotvec(rv).as_quat()) <= tol["kQuatTol"]
    assert quat_err(Rotation.from_rotvec(np.degrees(rv), degrees=True, ctx=ctx).as_quat(),
                    SR.from_rotvec(rv).as_quat()) <= tol["kQuatTol"]
    assert Rotation.from_rotvec(rv[0], ctx=ctx).single
    with pytest.raises(ValueError):
        Rotation.from_rotvec(np.ones((2, 4)), ctx=ctx)


@pytest.mark.parametrize("seq", SEQS)
def test_euler(seq, ctx, tol):
    q = mixed_quats(n=200, seed=35)
    r, s = pair(q, ctx)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = r.as_euler(seq)
    assert rot_angle_err(SR.from_euler(seq, e.astype(float)).as_quat(), q).max() <= 2 * tol["kAngleTol"]
    a = np.random.default_rng(36).uniform(-3, 3, size=(100, 3))
    assert quat_err(Rotation.from_euler(seq, a, ctx=ctx).as_quat(), SR.from_euler(seq, a).as_quat()) <= tol["kQuatTol"]
    ad = np.degrees(a)
    assert quat_err(Rotation.from_euler(seq, ad, degrees=True, ctx=ctx).as_quat(),
                    SR.from_euler(seq, ad, degrees=True).as_quat()) <= tol["kQuatTol"]
    one = Rotation.from_euler(seq, a[0], ctx=ctx)
    assert one.single and one.as_euler(seq).shape == (3,)
    # gimbal lock: scipy's warning and rule
    mid = 0.0 if seq[0].lower() == seq[2].lower() else np.pi / 2
    lock = Rotation.from_euler(seq, [0.4, mid, 0.3], ctx=ctx)
    with pytest.warns(UserWarning, match="Gimbal lock"):
        le = lock.as_euler(seq)
    assert le[2] == 0


@pytest.mark.parametrize("seq,angles", [("z", 0.5), ("X", [0.1, 0.2, 0.3]), ("xy", [0.3, -0.2]), ("YZ", [[0.1, 0.2], [0.3, 0.4]]),
                                        ("z", [[0.5], [0.25]])])
def test_euler_fewer_axes(seq, angles, ctx, tol):
    r, s = Rotation.from_euler(seq, angles, ctx=ctx), SR.from_euler(seq, angles)
    assert r.single == s.single
    assert quat_err(r.as_quat(), s.as_quat()) <= tol["kQuatTol"]


def test_euler_bad_sequences(ctx):
    for bad in ("", "xyzx", "xYz", "xxy", "abc"):
        with pytest.raises(ValueError):
            SR.from_euler(bad, [0, 0, 0][:max(1, min(3, len(bad)))])
        with pytest.raises(ValueError):
            Rotation.from_euler(bad, [0, 0, 0][:max(1, min(3, len(bad)))], ctx=ctx)
    with pytest.raises(ValueError):
        Rotation.identity(ctx=ctx).as_euler("xy")
    with pytest.raises(ValueError):
        Rotation.from_euler("xyz", [[1, 2]], ctx=ctx)


def test_identity_random(ctx, tol):
    assert np.array_equal(Rotation.identity(ctx=ctx).as_quat(), [0, 0, 0, 1])
    assert Rotation.identity(5, ctx=ctx).as_quat().shape == (5, 4)
    r, s = Rotation.random(100, random_state=7, ctx=ctx), SR.random(100, random_state=7)
    assert np.abs(r.as_quat() - s.as_quat()).max() <= tol["kQuatTol"]  # the same draws as scipy
    g = np.random.default_rng(3)
    assert Rotation.random(random_state=g, ctx=ctx).single


def test_apply(ctx, tol):
    q = mixed_quats(n=300, seed=37)
    r, s = pair(q, ctx)
    v = np.random.default_rng(38).normal(size=(len(q), 3)) * 10
    bound = tol["kPointRelTol"] * 10 * 5
    assert np.abs(r.apply(v) - s.apply(v)).max() <= bound
    assert np.abs(r.apply(v, inverse=True) - s.apply(v, inverse=True)).max() <= bound
    assert np.abs(r.apply(v[0]) - s.apply(v[0])).max() <= bound  # N rotations, one vector
    assert r.apply(v[0]).shape == (len(q), 3)
    assert np.abs(r[4].apply(v) - s[4].apply(v)).max() <= bound  # one rotation, N vectors
    assert r[4].apply(v[1]).shape == (3,) == s[4].apply(v[1]).shape
    assert r[4].apply(v[1:2]).shape == (1, 3) == s[4].apply(v[1:2]).shape
    with pytest.raises(ValueError):
        r.apply(v[:7])
    with pytest.raises(ValueError):
        s.apply(v[:7])
    with pytest.raises(ValueError):
        r.apply(np.ones((3, 4)))


def test_inv_mul_magnitude(ctx, tol):
    q1, q2 = mixed_quats(n=300, seed=39), mixed_quats(n=300, seed=40)
    (r1, s1), (r2, s2) = pair(q1, ctx), pair(q2, ctx)
    assert np.abs(r1.inv().as_quat() - s1.inv().as_quat()).max() <= tol["kQuatTol"]
    assert np.abs((r1 * r2).as_quat() - (s1 * s2).as_quat()).max() <= 2 * tol["kQuatTol"]  # sign as scipy
    assert np.abs((r1[3] * r2).as_quat() - (s1[3] * s2).as_quat()).max() <= 2 * tol["kQuatTol"]
    assert (r1[3] * r2[4]).single
    with pytest.raises(ValueError):
        r1 * r2[:5]
    m, sm = r1.magnitude(), s1.magnitude()
    assert m.shape == sm.shape and np.abs(m - sm).max() <= tol["kAngleTol"]
    assert np.ndim(r1[0].magnitude()) == 0 and np.isscalar(r1[0].magnitude())  # a scalar, as scipy's


def test_mean(ctx, tol):
    base = SR.from_rotvec([0.3, -0.2, 0.9])
    s = base * SR.from_rotvec(np.random.default_rng(41).normal(scale=0.4, size=(2000, 3)))
    r = Rotation.from_quat(s.as_quat(), ctx=ctx)
    assert rot_angle_err(r.mean().as_quat(), s.mean().as_quat())[0] <= tol["kAlignRotationTol"]
    w = np.random.default_rng(42).uniform(0, 2, size=2000)
    assert rot_angle_err(r.mean(w).as_quat(), s.mean(w).as_quat())[0] <= tol["kAlignRotationTol"]
    assert r.mean().single
    with pytest.raises(ValueError):
        r.mean(np.ones(3))
    with pytest.raises(ValueError):
        r.mean(-w)


def test_align_vectors(ctx, tol):
    rng = np.random.default_rng(43)
    b = rng.normal(size=(50, 3))
    truth = SR.random(random_state=44)
    a = truth.apply(b) + rng.normal(scale=0.01, size=b.shape)
    w = rng.uniform(0.5, 1, size=50)
    for weights in (None, w):
        r, rmsd = Rotation.align_vectors(a, b, weights, ctx=ctx)
        s, srmsd = SR.align_vectors(a, b, weights)
        assert r.single
        assert rot_angle_err(r.as_quat(), s.as_quat())[0] <= 1e-5  # float32 data
        assert abs(rmsd - srmsd) <= 1e-4 * max(1, srmsd)
    with pytest.warns(UserWarning):
        Rotation.align_vectors([[1, 0, 0]], [[0, 1, 0]], ctx=ctx)
    with pytest.raises(ValueError):
        Rotation.align_vectors(a, b[:3], ctx=ctx)
    with pytest.raises(ValueError):
        Rotation.align_vectors(a[:, :2], b[:, :2], ctx=ctx)


def test_container(ctx):
    q = mixed_quats(n=20, seed=45)
    r, s = pair(q, ctx)
    assert len(r) == len(s)
    assert r[3].single and len(r[2:7]) == 5 and len(r[[1, 4, 5]]) == 3
    assert np.array_equal(r[-1].as_quat(), r.as_quat()[-1])
    with pytest.raises(TypeError):
        len(r[0])
    with pytest.raises(TypeError):
        r[0][0]
    c = Rotation.concatenate([r[:3], r[5], r[10:]])
    assert len(c) == 3 + 1 + len(q) - 10
    assert np.array_equal(c.as_quat(), np.concatenate([r.as_quat()[:3], r.as_quat()[5:6], r.as_quat()[10:]]))
    with pytest.raises(TypeError):
        Rotation.concatenate([r, 5])
    assert [x.single for x in r[:3]] == [True] * 3
    back = pickle.loads(pickle.dumps(r))
    assert np.array_equal(back.as_quat(), r.as_quat())


def test_slerp_vs_scipy(ctx, tol):
    rng = np.random.default_rng(46)
    times = np.cumsum(rng.uniform(0.1, 1, size=12))
    keys = SR.random(12, random_state=47)
    r = Slerp(times, Rotation.from_quat(keys.as_quat(), ctx=ctx))
    s = SSlerp(times, keys)
    t = np.concatenate([[times[0], times[-1]], times[3:5], rng.uniform(times[0], times[-1], size=500)])
    got, ref = r(t), s(t)
    assert len(got) == len(t)
    assert quat_err(got.as_quat(), ref.as_quat()) <= tol["kSlerpTol"]
    one = r(float(t[7]))
    assert one.single and quat_err(one.as_quat(), s(float(t[7])).as_quat()) <= tol["kSlerpTol"]
    for bad in (times[0] - 1, [times[-1] + 0.5]):
        with pytest.raises(ValueError, match="within the range"):
            r(bad)
    with pytest.raises(ValueError):
        Slerp(times[:3], Rotation.from_quat(keys.as_quat()[:4], ctx=ctx))
    with pytest.raises(ValueError):
        Slerp(times[::-1], Rotation.from_quat(keys.as_quat(), ctx=ctx))
    with pytest.raises(ValueError):
        Slerp([0.0], Rotation.from_quat(keys.as_quat()[:1], ctx=ctx))
    with pytest.raises(ValueError):
        Slerp([0.0, 1.0], Rotation.from_quat(keys.as_quat()[0], ctx=ctx))


def test_rotation_uses_one_library_call_per_method(gpu):
    """Each method is one batched call: the zero-copy hook records the inputs of the last call."""
    r = Rotation.random(100000, random_state=1, ctx=gpu)
    r.as_matrix()
    rec = quatvk._quatvk._debug_last_call()
    assert rec["pointers"] == [r._quat.ctypes.data] and rec["converted"] == 0


def _norm_err(r):
    return np.abs(np.linalg.norm(r.as_quat().astype(np.float64), axis=-1) - 1).max()


def test_composition_stays_unit(ctx, tol):
    """`*` normalises as scipy's: a chain r = r * dr stays on the unit sphere (without: |q| - 1 grew
    by about 3e-8 per step, 6.4e-4 after 20,000), and scipy's own stability test stays finite."""
    steps = 20000 if ctx.is_cpu else 2000  # a device call costs ~1 ms on lavapipe
    r = Rotation.identity(ctx=ctx)
    dr = Rotation.from_rotvec([1e-3, 2e-3, -0.5e-3], ctx=ctx)
    for _ in range(steps):
        r = r * dr
    assert r.single and _norm_err(r) <= tol["kQuatTol"]
    # the same chain on 1,000 rotations at once (scipy's test_multiplication_stability)
    qs = Rotation.random(50, random_state=0, ctx=ctx)
    rs = Rotation.random(1000, random_state=1, ctx=ctx)
    worst = 0.0
    for q in qs:
        rs *= q * rs
        worst = max(worst, _norm_err(rs))
    assert np.all(np.isfinite(rs.as_quat())) and worst <= tol["kQuatTol"]
    # still scipy's product (rs -> rs q rs doubles any difference per step: compare one step)
    a, b = Rotation.random(300, random_state=2, ctx=ctx), Rotation.random(300, random_state=3, ctx=ctx)
    ref = SR.from_quat(a.as_quat().astype(np.float64)) * SR.from_quat(b.as_quat().astype(np.float64))
    assert quat_err((a * b).as_quat(), ref.as_quat()) <= tol["kQuatTol"]


def test_complex_inputs_are_refused(ctx):
    # numpy's cast to float would drop the imaginary parts with only a warning
    q = np.array([[0, 0, 0, 1], [0, 0, 1j, 1]])
    with pytest.raises(ValueError, match="`quat` is complex"):
        Rotation.from_quat(q, ctx=ctx)
    with pytest.raises(ValueError, match="`quat` is complex"):
        Rotation(q, normalize=False)
    with pytest.raises(ValueError, match="`angles` is complex"):
        Rotation.from_euler("xyz", np.array([0.1, 0.2, 0.3 + 1j]), ctx=ctx)
    v = np.eye(3) * (1 + 1j)
    with pytest.raises(ValueError, match="`a` is complex"):
        Rotation.align_vectors(v, np.eye(3))
    r = Rotation.from_quat(np.array([[0, 0, 0, 1.0], [0, 0, 1, 0]]), ctx=ctx)
    with pytest.raises(ValueError, match="`weights` is complex"):
        r.mean(np.array([1, 1j]))
    with pytest.raises(ValueError, match="`times` is complex"):
        Slerp(np.array([0, 1j]), r)
    with pytest.raises(ValueError, match="`times` is complex"):
        Slerp([0.0, 1.0], r)(np.array([0.5 + 0.5j]))
    with pytest.raises(ValueError, match="`times` is complex"):
        quatvk.RotationSpline(np.array([0, 1j]), r)
    with pytest.raises(ValueError, match="`times` is complex"):
        quatvk.RotationSpline([0.0, 1.0], r)(np.array([0.5j]))
    with pytest.raises(ValueError, match="is complex"):
        r.apply(np.array([1, 0, 1j]))
