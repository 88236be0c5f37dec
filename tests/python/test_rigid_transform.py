"""quatvk.RigidTransform (scipy 1.16's RigidTransform on the pose functions), on the default device and
on Context("cpu"): closed forms, round trips (matrix, components, exponential coordinates, dual
quaternions), a float64 numpy reference written here (compose, apply, inverse, powers through
scipy.linalg.expm / logm, the mean), transforms3d's matrices where installed, the broadcasting of apply,
empty batches, indexing and item assignment, scipy's errors, and scipy 1.16 documentation snippets
run unchanged (the machine's scipy, 1.10, has no RigidTransform)."""
import copy
import pickle

import numpy as np
import pytest
from scipy.linalg import expm, logm

import quatvk
from quatvk import RigidTransform, Rotation

TOL = 2e-6      # kPoseTol / kPointRelTol (relative to max(1, |x|) for translations and points)
EXP_TOL = 4e-6  # kExpCoordsTol


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


# ---- the float64 reference ---------------------------------------------------------------------------

def rmat(q):
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def hom(R, t):
    m = np.zeros(R.shape[:-2] + (4, 4))
    m[..., :3, :3] = R
    m[..., :3, 3] = t
    m[..., 3, 3] = 1
    return m


def random_matrices(n, seed, scale=5.0, max_angle=None):
    """Homogeneous matrices (n, 4, 4) of random rotations (angles below max_angle if given) and
    translations in [-scale, scale]."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1
    if max_angle is not None:
        angle = 2 * np.arccos(np.clip(q[:, 3], -1, 1))
        shrink = np.minimum(1, max_angle / np.maximum(angle, 1e-300))
        axis = q[:, :3] / np.maximum(np.linalg.norm(q[:, :3], axis=1, keepdims=True), 1e-300)
        half = angle * shrink / 2
        q = np.concatenate([axis * np.sin(half)[:, None], np.cos(half)[:, None]], 1)
    return hom(rmat(q), rng.uniform(-scale, scale, (n, 3)))


def hat(xi):
    """The 4x4 se(3) matrix of exponential coordinates (rx, ry, rz, vx, vy, vz)."""
    m = np.zeros(xi.shape[:-1] + (4, 4))
    r, v = xi[..., :3], xi[..., 3:]
    m[..., 0, 1], m[..., 0, 2], m[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    m[..., 1, 0], m[..., 2, 0], m[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    m[..., :3, 3] = v
    return m


def vee(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0], m[0, 3], m[1, 3], m[2, 3]])


def mat_err(got, want):
    """Rotation entries absolute, translations relative to max(1, |t|)."""
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    r = np.max(np.abs(got[..., :3, :3] - want[..., :3, :3]), initial=0)
    t = np.max(np.abs(got[..., :3, 3] - want[..., :3, 3]) /
               np.maximum(1, np.linalg.norm(want[..., :3, 3], axis=-1, keepdims=True)), initial=0)
    assert np.array_equal(got[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], got[..., 3, :].shape))
    return max(r, t)


def rel_err(got, want):
    return np.max(np.abs(got - want) / np.maximum(1, np.linalg.norm(want, axis=-1, keepdims=True)), initial=0)


def markley(q, w):
    M = np.einsum("n,ni,nj->ij", w, q, q)
    vals, vecs = np.linalg.eigh(M)
    m = vecs[:, -1]
    return m if m[3] >= 0 else -m


# ---- closed forms ------------------------------------------------------------------------------------

def test_closed_forms(ctx):
    tf = RigidTransform.from_translation([1, 2, 3], ctx=ctx)
    assert tf.single and tf.apply([1, 0, 0]).tolist() == [2, 2, 3]
    assert tf.apply([1, 0, 0], inverse=True).tolist() == [0, -2, -3]
    assert np.array_equal(tf.as_matrix(), [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]])
    assert np.allclose(tf.as_exp_coords(), [0, 0, 0, 1, 2, 3], atol=EXP_TOL)
    assert np.allclose((tf ** 2).translation, [2, 4, 6], atol=TOL * 4)
    assert np.allclose((tf ** -2).translation, [-2, -4, -6], atol=TOL * 4)
    assert np.allclose((tf ** 0.5).translation, [0.5, 1, 1.5], atol=TOL * 4)
    r = Rotation.from_euler("z", 90, degrees=True)
    rz = RigidTransform.from_rotation(r)
    assert np.allclose(rz.as_matrix(), [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], atol=TOL)
    assert np.allclose(rz.apply([1, 0, 0]), [0, 1, 0], atol=TOL)
    # A quarter turn about z, then (1, 2, 3): the exponential coordinates' translation is J_l^-1 t.
    both = RigidTransform.from_components([1, 2, 3], r, ctx=ctx)
    assert np.allclose(both.apply([1, 0, 0]), [1, 3, 3], atol=TOL * 4)
    th = np.pi / 2
    K = hat(np.array([0, 0, 1.0, 0, 0, 0]))[:3, :3]  # [z]x
    jl = np.eye(3) + (1 - np.cos(th)) / th * K + (th - np.sin(th)) / th * (K @ K)
    want_v = np.linalg.solve(jl, [1, 2, 3])
    assert np.allclose(both.as_exp_coords(), np.r_[0, 0, th, want_v], atol=EXP_TOL * 4)
    ident = RigidTransform.identity(ctx=ctx)
    assert ident.single and np.array_equal(ident.as_matrix(), np.eye(4))
    assert np.array_equal(ident.as_exp_coords(), np.zeros(6))
    assert np.array_equal(ident.as_dual_quat(), [0, 0, 0, 1, 0, 0, 0, 0])
    assert np.array_equal(ident.as_dual_quat(scalar_first=True), [1, 0, 0, 0, 0, 0, 0, 0])
    # Dual quaternion of a pure translation: (0, 0, 0, 1), (t / 2, 0).
    assert np.allclose(tf.as_dual_quat(), [0, 0, 0, 1, 0.5, 1, 1.5, 0], atol=TOL)
    assert np.allclose(tf.as_dual_quat(scalar_first=True), [1, 0, 0, 0, 0, 0.5, 1, 1.5], atol=TOL)
    # scipy's from_matrix example: a scaled rotation part is made a rotation.
    assert np.allclose(RigidTransform.from_matrix(np.diag([2, 2, 2, 1])).as_matrix(), np.eye(4), atol=TOL)


# ---- round trips ----------------------------------------------------------------------------------

def test_round_trips(ctx):
    m = random_matrices(200, 1)
    tf = RigidTransform.from_matrix(m, ctx=ctx)
    assert not tf.single and len(tf) == 200
    got = tf.as_matrix()
    assert got.dtype == np.float32 and got.shape == (200, 4, 4)
    assert mat_err(got, m) <= TOL
    t, r = tf.as_components()
    assert isinstance(r, Rotation) and len(r) == 200 and np.all(r.as_quat()[:, 3] >= 0)
    assert rel_err(t, m[:, :3, 3]) <= TOL
    assert np.max(np.abs(r.as_matrix() - m[:, :3, :3])) <= TOL
    assert mat_err(RigidTransform.from_components(t, r).as_matrix(), m) <= TOL
    assert np.array_equal(tf.translation, t) and np.array_equal(tf.rotation.as_quat(), r.as_quat())
    # exponential coordinates: the principal logarithm (scipy.linalg.logm) for angles below pi
    m_log = random_matrices(50, 2, max_angle=np.pi - 1e-3)
    e = RigidTransform.from_matrix(m_log, ctx=ctx).as_exp_coords()
    want = np.array([vee(np.real(logm(x))) for x in m_log])
    assert rel_err(e, want) <= 20 * EXP_TOL
    assert mat_err(RigidTransform.from_exp_coords(e, ctx=ctx).as_matrix(), m_log) <= 4 * TOL
    assert mat_err(RigidTransform.from_exp_coords(want, ctx=ctx).as_matrix(), [expm(hat(x)) for x in want]) <= 4 * TOL
    # dual quaternions, both layouts; any scale and either sign give the same transform
    for sf in (False, True):
        dq = tf.as_dual_quat(scalar_first=sf)
        assert dq.shape == (200, 8)
        real = dq[:, :4]
        assert np.allclose(np.linalg.norm(real, axis=1), 1, atol=TOL)
        assert np.allclose(np.sum(real * dq[:, 4:], axis=1), 0, atol=4 * TOL)  # unit: dual part orthogonal
        for k in (1.0, -1.0, 3.5):
            back = RigidTransform.from_dual_quat(k * dq.astype(np.float64), scalar_first=sf, ctx=ctx)
            assert mat_err(back.as_matrix(), m) <= 4 * TOL
    # the dual part's component along the real part is dropped (scipy's normalisation)
    dq = tf.as_dual_quat().astype(np.float64)
    dq[:, 4:] += 0.3 * dq[:, :4]
    assert mat_err(RigidTransform.from_dual_quat(dq, ctx=ctx).as_matrix(), m) <= 4 * TOL
    # single items stay single
    one = RigidTransform.from_matrix(m[5], ctx=ctx)
    assert one.single and one.as_matrix().shape == (4, 4) and one.as_exp_coords().shape == (6,)
    assert one.as_dual_quat().shape == (8,) and one.translation.shape == (3,) and one.rotation.single
    assert RigidTransform.from_exp_coords(one.as_exp_coords()).single
    assert RigidTransform.from_dual_quat(one.as_dual_quat()).single


def test_quaternions_have_the_canonical_sign(ctx):
    r = Rotation.from_quat([[0, 0, -0.6, -0.8], [0.6, 0, 0, -0.8]], ctx=ctx)
    tf = RigidTransform.from_components([1, 2, 3], r)
    want = np.array([[0, 0, 0.6, 0.8], [-0.6, 0, 0, 0.8]])
    assert np.allclose(tf.rotation.as_quat(), want, atol=TOL)
    assert np.allclose(tf.as_components()[1].as_quat(), want, atol=TOL)
    assert np.allclose(tf.as_dual_quat()[:, :4], want, atol=TOL)
    assert np.all((tf * tf).rotation.as_quat()[:, 3] >= 0) and np.all(tf.inv().rotation.as_quat()[:, 3] >= 0)
    assert np.allclose(tf.as_matrix()[:, :3, :3], r.as_matrix(), atol=TOL)


def test_zero_real_part_is_the_identity_rotation_as_scipy():
    tf = RigidTransform.from_dual_quat([0, 0, 0, 0, 1, 2, 3, 4])
    assert np.allclose(tf.as_matrix(), hom(np.eye(3), [2, 4, 6]), atol=TOL)
    tf = RigidTransform.from_dual_quat([[0, 0, 0, 0, 1, 2, 3, 4], [0, 0, 0, 1, 0, 0, 0, 0]], scalar_first=True)
    assert np.allclose(tf.as_matrix()[0], hom(np.eye(3), [4, 6, 8]), atol=TOL)
    assert np.allclose(tf.as_matrix()[1], hom(rmat(np.array([0, 0, 1.0, 0])), [0, 0, 0]), atol=TOL)


# ---- against the float64 reference ---------------------------------------------------------------

def test_compose_apply_inverse_against_numpy(ctx):
    a, b = random_matrices(300, 3), random_matrices(300, 4)
    ta, tb = RigidTransform.from_matrix(a, ctx=ctx), RigidTransform.from_matrix(b, ctx=ctx)
    assert mat_err((ta * tb).as_matrix(), a @ b) <= 4 * TOL
    assert mat_err((ta[7] * tb).as_matrix(), a[7] @ b) <= 4 * TOL
    assert mat_err((ta * tb[7]).as_matrix(), a @ b[7]) <= 4 * TOL
    c = ta[7] * tb[9]
    assert c.single and mat_err(c.as_matrix(), a[7] @ b[9]) <= 4 * TOL
    assert mat_err(ta.inv().as_matrix(), np.linalg.inv(a)) <= 4 * TOL
    pts = np.random.default_rng(5).uniform(-20, 20, (300, 3))
    want = (a[:, :3, :3] @ pts[:, :, None])[:, :, 0] + a[:, :3, 3]
    assert rel_err(ta.apply(pts), want) <= 4 * TOL
    inv = (np.linalg.inv(a) @ np.c_[pts, np.ones(300)][:, :, None])[:, :3, 0]
    assert rel_err(ta.apply(pts, inverse=True), inv) <= 4 * TOL
    # long chains stay rigid: the composed quaternions are normalised (without, |q| drifts by 2e-6 here)
    acc = ta
    for _ in range(50):
        acc = acc * ta
    assert np.max(np.abs(np.linalg.norm(acc.rotation.as_quat().astype(np.float64), axis=1) - 1)) < 4e-7
    step = RigidTransform.from_exp_coords([0.01, -0.02, 0.03, 0.1, 0.0, -0.1], ctx=ctx)
    acc = RigidTransform.identity(ctx=ctx)
    for _ in range(200):
        acc = acc * step
    assert mat_err(acc.as_matrix(), np.linalg.matrix_power(step.as_matrix().astype(np.float64), 200)) <= 2e-4


def test_powers_against_expm(ctx):
    m = random_matrices(40, 6, max_angle=np.pi - 1e-2)
    tf = RigidTransform.from_matrix(m, ctx=ctx)
    logs = np.array([np.real(logm(x)) for x in m])
    for p in (0.5, -0.5, 0.25, 1.7, 2, 3, -2, -3):
        want = np.array([expm(p * x) for x in logs])
        assert mat_err((tf ** p).as_matrix(), want) <= 40 * TOL, p
    for p in (2, 3):  # integer powers: the repeated composition
        rep = tf
        for _ in range(p - 1):
            rep = rep * tf
        assert mat_err((tf ** p).as_matrix(), rep.as_matrix()) <= 40 * TOL
        assert mat_err((tf ** -p).as_matrix(), rep.inv().as_matrix()) <= 40 * TOL
    assert mat_err(((tf ** 0.5) ** 2).as_matrix(), m) <= 40 * TOL
    assert np.array_equal((tf ** 0).as_matrix(), np.tile(np.eye(4), (40, 1, 1)))
    assert np.array_equal((tf ** 1).as_matrix(), tf.as_matrix())
    assert np.array_equal((tf ** -1).as_matrix(), tf.inv().as_matrix())
    assert (tf[3] ** 0.5).single and (tf[3] ** 0).single and not (tf[3:4] ** 2.5).single
    assert np.array_equal((tf ** np.float32(1)).as_matrix(), tf.as_matrix())
    with pytest.raises(TypeError):
        tf ** "2"
    with pytest.raises(ValueError, match="finite"):
        tf ** np.nan


def test_mean_against_markley(ctx):
    m = random_matrices(30, 7, max_angle=1.0)
    tf = RigidTransform.from_matrix(m, ctx=ctx)
    q = tf.rotation.as_quat().astype(np.float64)
    w = np.random.default_rng(8).uniform(0, 2, 30)
    for weights in (None, w):
        mean = tf.mean(weights)
        ww = np.ones(30) if weights is None else w
        assert mean.single
        want_q = markley(q, ww)
        got_q = mean.rotation.as_quat()
        assert np.max(np.abs(got_q - want_q)) <= 4 * TOL
        assert rel_err(mean.translation, ww @ m[:, :3, 3] / ww.sum()) <= TOL
    one = tf[4].mean()
    assert one.single and mat_err(one.as_matrix(), m[4]) <= 4 * TOL
    with pytest.raises(ValueError, match="weights"):
        tf.mean(np.ones(29))
    with pytest.raises(ValueError, match="non-negative"):
        tf.mean(-w)
    with pytest.raises(ValueError, match="positive sum"):
        tf.mean(np.zeros(30))
    with pytest.raises(ValueError, match="empty"):
        RigidTransform.identity(0).mean()


def test_matrices_against_transforms3d():
    t3d = pytest.importorskip("transforms3d")  # Debian's python3-transforms3d; skipped (visibly) without it
    m = random_matrices(20, 9)
    tf = RigidTransform.from_matrix(m)
    got = tf.as_matrix()
    for i in range(20):
        want = t3d.affines.compose(m[i, :3, 3], m[i, :3, :3], [1, 1, 1])
        assert mat_err(got[i], want) <= TOL
        t, R, _, _ = t3d.affines.decompose(got[i].astype(np.float64))
        assert rel_err(tf[i].translation, t) <= TOL and np.max(np.abs(tf[i].rotation.as_matrix() - R)) <= 2 * TOL


# ---- broadcasting, empty batches -------------------------------------------------------------------

def test_apply_broadcasting(ctx):
    m = random_matrices(5, 10)
    many = RigidTransform.from_matrix(m, ctx=ctx)
    one = many[2]
    batch1 = many[2:3]
    v1 = np.array([1.0, -2.0, 0.5])
    vn = np.random.default_rng(11).normal(size=(5, 3))
    ref = lambda M, v: (M[..., :3, :3] @ v[..., None])[..., 0] + M[..., :3, 3]  # noqa: E731
    cases = [(one, v1, (3,), ref(m[2], v1)), (one, vn, (5, 3), ref(m[2], vn)),
             (one, v1[None], (1, 3), ref(m[2], v1)[None]), (batch1, v1, (1, 3), ref(m[2], v1)[None]),
             (batch1, vn, (5, 3), ref(m[2], vn)), (many, v1, (5, 3), ref(m, v1)), (many, vn, (5, 3), ref(m, vn)),
             (many, v1[None], (5, 3), ref(m, v1))]
    for tf, v, shape, want in cases:
        got = tf.apply(v)
        assert got.shape == shape and got.dtype == np.float32
        assert rel_err(got, want) <= 4 * TOL
        back = tf.apply(got, inverse=True)
        assert rel_err(back, np.broadcast_to(v, shape)) <= 8 * TOL
    assert rel_err(many.apply(vn.astype(np.float32)), ref(m, vn)) <= 4 * TOL
    assert rel_err(many.apply(vn.astype(int)), ref(m, vn.astype(int))) <= 4 * TOL
    with pytest.raises(ValueError, match="5 transforms and 4 vectors"):
        many.apply(np.ones((4, 3)))
    for bad in (np.ones(4), np.ones((2, 2, 3)), np.ones((3, 2))):
        with pytest.raises(ValueError, match=r"Expected vector to have shape \(N, 3\), or \(3,\)"):
            many.apply(bad)


def test_empty_batches(ctx):
    e = RigidTransform.identity(0, ctx=ctx)
    assert not e.single and len(e) == 0
    assert e.as_matrix().shape == (0, 4, 4) and e.as_exp_coords().shape == (0, 6)
    assert e.as_dual_quat().shape == (0, 8) and e.translation.shape == (0, 3) and len(e.rotation) == 0
    assert e.apply([1, 2, 3]).shape == (0, 3) and e.inv().as_matrix().shape == (0, 4, 4)
    assert len(e * RigidTransform.identity()) == 0 and len(RigidTransform.identity() * e) == 0
    assert len(e ** 0.5) == 0 and len(e[:]) == 0
    assert len(RigidTransform.from_matrix(np.zeros((0, 4, 4)))) == 0
    assert len(RigidTransform.concatenate([e, RigidTransform.identity(2)])) == 2
    ident = RigidTransform.identity(3, ctx=ctx)
    assert np.array_equal(ident.as_matrix(), np.tile(np.eye(4), (3, 1, 1)))


# ---- container ------------------------------------------------------------------------------------------

def test_indexing_and_item_assignment():
    m = random_matrices(6, 12)
    tf = RigidTransform.from_matrix(m)
    got = tf.as_matrix()
    assert tf[2].single and np.array_equal(tf[2].as_matrix(), got[2])
    assert np.array_equal(tf[-1].as_matrix(), got[5]) and tf[np.int64(1)].single
    assert not tf[1:3].single and np.array_equal(tf[1:3].as_matrix(), got[1:3])
    mask = np.array([True, False, True, False, False, True])
    assert np.array_equal(tf[mask].as_matrix(), got[mask])
    assert np.array_equal(tf[[4, 0, 4]].as_matrix(), got[[4, 0, 4]])
    assert np.array_equal(tf[np.array([3], np.int32)].as_matrix(), got[[3]])
    with pytest.raises(IndexError):
        tf[6]
    with pytest.raises(IndexError):
        tf[mask[:5]]
    with pytest.raises(ValueError, match=r"shape \(4, 4\), or \(N, 4, 4\), got \(1, 6, 4, 4\)"):
        tf[None]
    with pytest.raises(TypeError, match="Single transform is not subscriptable."):
        tf[0][0]
    with pytest.raises(TypeError, match="Single transform has no len"):
        len(tf[0])
    keep = copy.copy(tf)
    tf[0] = RigidTransform.from_translation([9, 9, 9])
    assert np.array_equal(tf[0].as_matrix(), hom(np.eye(3), [9, 9, 9]))
    assert np.array_equal(keep[0].as_matrix(), got[0])  # the copy keeps its poses
    tf[1:3] = RigidTransform.from_matrix(m[4:6])
    assert mat_err(tf[1:3].as_matrix(), m[4:6]) <= TOL
    tf[mask] = RigidTransform.identity()
    assert np.array_equal(tf[mask].as_matrix(), np.tile(np.eye(4), (3, 1, 1)))
    assert np.array_equal(tf[3].as_matrix(), got[3])
    with pytest.raises(TypeError, match="value must be a RigidTransform object"):
        tf[0] = Rotation.identity()
    with pytest.raises(TypeError, match="Single transform is not subscriptable."):
        one = tf[0]
        one[0] = tf[1]


def test_concatenate_copy_pickle_repr():
    m = random_matrices(4, 13)
    tf = RigidTransform.from_matrix(m)
    c = RigidTransform.concatenate([tf[0], tf[1:3], tf[3]])
    assert not c.single and np.array_equal(c.as_matrix(), tf.as_matrix())
    same = RigidTransform.concatenate(tf[2])
    assert same.single and np.array_equal(same.as_matrix(), tf[2].as_matrix())
    with pytest.raises(TypeError, match="input must contain RigidTransform objects only"):
        RigidTransform.concatenate([tf, Rotation.identity()])
    for other in (pickle.loads(pickle.dumps(tf)), copy.deepcopy(tf), copy.copy(tf)):
        assert np.array_equal(other.as_matrix(), tf.as_matrix()) and not other.single
    assert pickle.loads(pickle.dumps(tf[1])).single
    assert not any(line.endswith(" ") for line in repr(tf).splitlines())
    text = repr(tf[1])
    assert text.startswith("quatvk.RigidTransform.from_matrix(array(")
    back = eval(text, {"quatvk": quatvk, "array": np.array, "float32": np.float32})  # noqa: S307
    assert back.single and mat_err(back.as_matrix(), tf[1].as_matrix()) <= TOL
    assert eval(repr(tf), {"quatvk": quatvk, "array": np.array, "float32": np.float32}).as_matrix().shape == (4, 4, 4)


def test_approx_equal():
    m = random_matrices(5, 14)
    tf = RigidTransform.from_matrix(m)
    assert tf[0].approx_equal(tf[0]) is True
    assert np.array_equal(tf.approx_equal(tf), [True] * 5)
    moved = tf * RigidTransform.from_translation([1e-3, 0, 0])
    assert not np.any(tf.approx_equal(moved))
    assert np.all(tf.approx_equal(moved, atol=2e-3))
    assert np.array_equal(tf.approx_equal(tf[2]), [False, False, True, False, False])
    other = RigidTransform.from_matrix(m.astype(np.float32)) * RigidTransform.identity()
    assert np.all(tf.approx_equal(other, atol=1e-6))
    with pytest.raises(TypeError, match="RigidTransform"):
        tf.approx_equal(Rotation.identity())
    with pytest.raises(ValueError, match="non-negative"):
        tf.approx_equal(tf, atol=-1)
    with pytest.raises(ValueError, match="Expected equal number of transforms"):
        tf.approx_equal(tf[:2])


def test_context_is_kept(cpu):
    tf = RigidTransform.from_matrix(random_matrices(3, 15), ctx=cpu)
    for derived in (tf.inv(), tf * tf, tf ** 0.5, tf[0:2], tf.mean()):
        assert derived._ctx is cpu
    assert tf.rotation._ctx is cpu
    assert RigidTransform.from_rotation(Rotation.identity(ctx=cpu))._ctx is cpu


# ---- errors -----------------------------------------------------------------------------------------------

def test_bad_matrices_are_refused_as_scipy():
    m = random_matrices(4, 16)
    bad = m.copy()
    bad[2, 3] = [0, 0, 1e-9, 1]
    with pytest.raises(ValueError, match=r"Expected last row of transformation matrix 2 to be exactly \[0, 0, 0, 1\]"):
        RigidTransform.from_matrix(bad)
    with pytest.raises(ValueError, match="last row of transformation matrix 0"):
        RigidTransform(np.diag([1, 1, 1, 2.0]), normalize=False)
    bad = m.copy()
    bad[3, 3, 0] = 1e-50  # 0 in float32: refused before the conversion
    with pytest.raises(ValueError, match="last row of transformation matrix 3"):
        RigidTransform.from_matrix(bad)
    bad[3, 3, 0] = 1e-20
    with pytest.raises(ValueError, match="last row of transformation matrix 3"):
        RigidTransform.from_matrix(bad.astype(np.float32))
    bad = m.copy()
    bad[1, :3, 0] *= -1  # a reflection
    with pytest.raises(ValueError, match=r"Non-positive determinant \(left-handed or null coordinate frame\) in "
                                         r"rotation matrix 1"):
        RigidTransform.from_matrix(bad)
    with pytest.raises(ValueError, match="Non-positive determinant.*rotation matrix 1"):
        RigidTransform.from_matrix(bad.astype(np.float32))
    with pytest.raises(ValueError, match="Non-positive determinant"):
        RigidTransform(np.diag([0, 0, 0, 1.0]), normalize=False)
    for value in (np.nan, np.inf):
        bad = m.copy()
        bad[3, 1, 3] = value
        with pytest.raises(ValueError, match="finite.*transformation matrix 3"):
            RigidTransform.from_matrix(bad)
        bad = m.copy()
        bad[0, 0, 0] = value
        with pytest.raises(ValueError, match="finite.*transformation matrix 0"):
            RigidTransform.from_matrix(bad)
    for shape in ((3, 3), (4,), (2, 3, 4), (2, 2, 4, 4)):
        with pytest.raises(ValueError, match=r"Expected `matrix` to have shape \(4, 4\), or \(N, 4, 4\)"):
            RigidTransform.from_matrix(np.zeros(shape))
    with pytest.raises(ValueError, match="complex"):
        RigidTransform.from_matrix(np.eye(4) * (1 + 1j))
    with pytest.raises(TypeError):
        RigidTransform.from_matrix([["a"] * 4] * 4)


def test_bad_components_are_refused_as_scipy():
    r = Rotation.identity(3)
    with pytest.raises(ValueError, match=r"Expected `translation` to have shape \(3,\), or \(N, 3\), got \(2,\)"):
        RigidTransform.from_translation([1, 2])
    with pytest.raises(ValueError, match=r"Expected `translation` to have shape"):
        RigidTransform.from_components(np.ones((3, 4)), r)
    with pytest.raises(ValueError, match="finite.*translation 1"):
        RigidTransform.from_translation([[0, 0, 0], [0, np.nan, 0]])
    with pytest.raises(TypeError, match="`rotation` must be a Rotation instance."):
        RigidTransform.from_components([1, 2, 3], np.eye(3))
    with pytest.raises(ValueError, match="Expected `rotation` to be a `Rotation` instance"):
        RigidTransform.from_rotation(np.eye(3))
    with pytest.raises(ValueError, match="Expected equal number of transforms in both"):
        RigidTransform.from_components(np.ones((2, 3)), r)
    assert len(RigidTransform.from_components(np.ones((3, 3)), r)) == 3
    assert len(RigidTransform.from_components([1, 2, 3], r)) == 3
    assert len(RigidTransform.from_components(np.ones((3, 3)), r[0])) == 3
    assert not RigidTransform.from_components(np.ones((1, 3)), r[0]).single
    with pytest.raises(ValueError, match=r"Expected `exp_coords` to have shape \(6,\), or \(N, 6\), got \(2, 5\)"):
        RigidTransform.from_exp_coords(np.ones((2, 5)))
    with pytest.raises(ValueError, match="finite"):
        RigidTransform.from_exp_coords([0, 0, np.inf, 0, 0, 0])
    with pytest.raises(ValueError, match=r"Expected `dual_quat` to have shape \(8,\), or \(N, 8\), got \(7,\)"):
        RigidTransform.from_dual_quat(np.ones(7))
    with pytest.raises(ValueError, match="finite.*dual quaternion 1"):
        RigidTransform.from_dual_quat([[0, 0, 0, 1, 0, 0, 0, 0], [0, 0, 0, np.nan, 0, 0, 0, 0]])
    tf = RigidTransform.identity(3)
    with pytest.raises(ValueError, match="got 3 transforms in first and 2 transforms in second object"):
        tf * RigidTransform.identity(2)
    with pytest.raises(TypeError):
        tf * Rotation.identity()
    with pytest.raises(TypeError, match="Single transform has no len"):
        len(RigidTransform.identity())


# ---- scipy 1.16's documentation, as a user writes it ---------------------------------------------------

def test_scipy_documentation_snippets():
    from quatvk import RigidTransform as Tf
    from quatvk import Rotation as R

    tf_A = Tf.identity()
    t_A_B = np.array([-2, 0, 0])
    r_A_B = R.from_euler('xyz', [90, 0, 0], degrees=True)
    tf_A_B = Tf.from_components(t_A_B, r_A_B)
    t_B_C = np.array([0, 0, 2])
    r_B_C = R.from_euler('xyz', [0, 0, 30], degrees=True)
    tf_B_C = Tf.from_components(t_B_C, r_B_C)
    tf_A_C = tf_A_B * tf_B_C
    tf_B_A = tf_A_B.inv()
    tf_C_A = tf_A_C.inv()
    p1_A = np.array([1, 0, 0])
    assert np.allclose(tf_B_A.apply(p1_A), [3., 0., 0.], atol=1e-5)
    assert np.allclose(tf_C_A.apply(p1_A), [2.59807621, -1.5, -2.], atol=1e-5)
    p2_C = np.array([0, 1, 0])
    assert np.allclose(tf_A_C.apply(p2_C), [-2.5, -2., 0.8660254], atol=1e-5)
    assert np.allclose((tf_A * tf_A_C).as_matrix(), tf_A_C.as_matrix(), atol=1e-6)

    tf = Tf.from_exp_coords([-2.01041204, -0.52983629, 0.65773501, 0.10386614, 0.05855009, 0.54959179])
    assert np.allclose(tf.as_matrix(), [[0.76406621, 0.10504613, -0.63652819, -0.10209961],
                                        [0.59956454, -0.47987325, 0.64050295, 0.40158789],
                                        [-0.2381705, -0.87102639, -0.42963687, 0.19637636],
                                        [0., 0., 0., 1.]], atol=1e-5)
    tf_trans = Tf.from_exp_coords([0, 0, 0, 4.3, -2, 3.4])
    assert np.allclose(tf_trans.translation, [4.3, -2., 3.4], atol=1e-6)
    tf_rot = Tf.from_exp_coords([0.5, 0.3, 0.1, 0, 0, 0])
    assert np.allclose(tf_rot.rotation.as_rotvec(), [0.5, 0.3, 0.1], atol=1e-6)
    assert np.allclose((tf_trans * tf_rot).as_exp_coords(), [0.5, 0.3, 0.1, 3.64305882, -1.25879559, 4.46109265],
                       atol=1e-5)
    tf = Tf.from_dual_quat([0.0617101, -0.06483886, 0.31432811, 0.94508498,
                            0.04985168, -0.26119618, 0.1691491, -0.07743254])
    assert np.allclose(tf.as_matrix(), [[0.79398752, -0.60213598, -0.08376202, 0.24605262],
                                        [0.58613113, 0.79477941, -0.15740392, -0.4932833],
                                        [0.16135089, 0.07588122, 0.98397557, 0.34262676],
                                        [0., 0., 0., 1.]], atol=1e-5)

    m = np.array([[0, 1, 0, 2], [0, 0, 1, 3], [1, 0, 0, 4], [0, 0, 0, 1]])
    tf = Tf.from_matrix(m)
    assert np.allclose(tf.as_matrix(), m) and tf.single
    tf = Tf.from_matrix(np.array([np.eye(4), np.eye(4)]))
    assert not tf.single and len(tf) == 2

    r = R.from_euler("ZYX", [[90, 30, 0], [45, 30, 60]], degrees=True)
    tf = Tf.from_rotation(r)
    assert np.allclose(tf.apply([1, 0, 0]), [[0., 0.8660254, -0.5], [0.61237244, 0.61237244, -0.5]], atol=1e-6)
    assert not tf.single and len(tf) == 2

    t = np.array([[2, 3, 4], [1, 0, 0]])
    tf = Tf.from_translation(t)
    assert np.allclose(tf.apply([1, 0, 0]), [[3., 3., 4.], [2., 0., 0.]])
    assert np.allclose(tf.as_matrix()[:, :3, 3], t)

    t = np.array([2, 3, 4])
    r = R.from_matrix([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    tf = Tf.from_components(t, r)
    tf_t, tf_r = tf.as_components()
    assert np.allclose(tf_t, [2., 3., 4.]) and np.allclose(tf_r.as_matrix(), r.as_matrix(), atol=1e-6)
    assert np.allclose(tf.apply([1, 0, 0]), [2., 4., 4.], atol=1e-6)

    tf1 = Tf.from_translation([1, 0, 0])
    tf2 = Tf.from_translation([[2, 0, 0], [3, 0, 0]])
    assert np.allclose(Tf.concatenate([tf1, tf2]).translation, [[1., 0., 0.], [2., 0., 0.], [3., 0., 0.]])

    t1, r1 = [1, 2, 3], R.from_euler('z', 60, degrees=True)
    t2, r2 = [0, 1, 0], R.from_euler('x', 30, degrees=True)
    tf = Tf.from_components(t1, r1) * Tf.from_components(t2, r2)
    assert np.allclose(tf.apply([1, 0, 0]), [0.6339746, 3.3660254, 3.], atol=1e-5)

    tf = Tf.from_translation([1, 2, 3])
    assert np.allclose((tf ** -2).as_matrix(), (tf.inv() ** 2).as_matrix(), atol=1e-5)
    assert np.allclose(((tf ** 0.5) ** 2).as_matrix(), tf.as_matrix(), atol=1e-5)

    rng = np.random.default_rng(seed=123)
    t = rng.random(3)
    r = R.random(rng=rng)
    tf = Tf.from_components(t, r)
    assert np.allclose((tf.inv() * tf).as_matrix(), np.eye(4), atol=1e-6)
    t, r = tf.as_components()
    assert np.allclose((Tf.from_rotation(r.inv()) * Tf.from_translation(-t)).as_matrix(), tf.inv().as_matrix(),
                       atol=1e-6)

    t = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
    tf = Tf.from_translation(t)
    assert np.allclose(tf[1:3].translation, [[1., 0., 0.], [2., 0., 0.]])
    assert np.allclose(tf[[0, 2]].translation, [[0., 0., 0.], [2., 0., 0.]])
    tf[0] = Tf.from_translation([9, 9, 9])
    assert np.allclose(tf.translation, [[9., 9., 9.], [1., 0., 0.], [2., 0., 0.]])


# ---- the arithmetic runs in the library ---------------------------------------------------------------

def test_exported_and_every_method_dispatches_on_the_device(gpu):
    assert quatvk.RigidTransform is RigidTransform and "RigidTransform" in quatvk.__all__
    tf = RigidTransform.from_matrix(random_matrices(8, 17), ctx=gpu)
    assert gpu.last_path == "device" and gpu.last_dispatches >= 1  # pose_from_matrix4
    calls = [lambda: tf.apply([1, 2, 3]), lambda: tf.apply(np.ones((8, 3)), inverse=True), lambda: tf * tf,
             lambda: tf.inv(), lambda: tf ** 0.3, lambda: tf.as_matrix(), lambda: tf.as_exp_coords(),
             lambda: tf.as_dual_quat(), lambda: RigidTransform.from_exp_coords(np.ones(6), ctx=gpu),
             lambda: RigidTransform.from_dual_quat(np.ones(8), ctx=gpu), lambda: tf.mean(),
             lambda: tf.approx_equal(tf)]
    for i, call in enumerate(calls):
        quatvk.normalize(np.zeros((0, 4), np.float32), ctx=gpu)  # an empty call: no dispatch
        assert gpu.last_dispatches == 0
        call()
        assert gpu.last_path == "device" and gpu.last_dispatches >= 1, i
