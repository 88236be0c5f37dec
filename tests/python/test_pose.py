"""quatvk.pose_*: rigid transforms (x, y, z, w, tx, ty, tz) on the default device and on
Context("cpu"), against a float64 numpy reference written here (the machine's scipy, 1.10, has no
RigidTransform), closed forms, round trips at 0, 1e-7, pi - 1e-6 and pi, q and -q, broadcasting,
shapes and dtypes, and the ValueErrors naming the row. transforms3d (Debian's python3-transforms3d)
checks the 4x4 matrices where it is installed."""
import numpy as np
import pytest

import quatvk

TOL = 2e-6      # kPoseTol / kPointRelTol (relative to max(1, |x|) for translations and points)
EXP_TOL = 4e-6  # kExpCoordsTol


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


# ---- the float64 reference ---------------------------------------------------------------------------

def qmul(a, b):
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + bw * ax + ay * bz - az * by,
                     aw * by + bw * ay + az * bx - ax * bz,
                     aw * bz + bw * az + ax * by - ay * bx,
                     aw * bw - ax * bx - ay * by - az * bz], -1)


def qconj(q):
    return q * np.array([-1, -1, -1, 1.0])


def rmat(q):
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def canon(q):
    return np.where(q[..., 3:4] < 0, -q, q)


def skew(v):
    z = np.zeros_like(v[..., 0])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1), np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def jl_inv(phi):
    """J_l(phi)^-1 = I - 1/2 [phi]x + (1/th^2 - (1 + cos th) / (2 th sin th)) [phi]x^2 (th in (0, pi])."""
    th = np.linalg.norm(phi, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = 1 / th ** 2 - (1 + np.cos(th)) / (2 * th * np.sin(th))
    c = np.where(th < 1e-3, 1 / 12 + th ** 2 / 720, c)
    c = np.where(np.abs(th - np.pi) < 1e-12, 1 / np.pi ** 2, c)
    P = skew(phi)
    return np.eye(3) - 0.5 * P + c[..., None, None] * (P @ P)


def rotvec(q):
    q = canon(q / np.linalg.norm(q, axis=-1, keepdims=True))
    s = np.linalg.norm(q[..., :3], axis=-1)
    th = 2 * np.arctan2(s, q[..., 3])
    k = np.where(s > 0, th / np.where(s > 0, s, 1), 2.0)
    return q[..., :3] * k[..., None]


def ref_to_exp(p):
    phi = rotvec(p[..., :4])
    v = (jl_inv(phi) @ p[..., 4:, None])[..., 0]
    return np.concatenate([phi, v], -1)


def random_poses(n, seed, scale=5.0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return np.concatenate([q, rng.uniform(-scale, scale, (n, 3))], 1)


def edge_poses():
    rows = []
    for th in (0.0, 1e-7, np.pi - 1e-6, np.pi):
        for ax in ([1, 0, 0], [0, 0, 1], [1, -2, 0.5]):
            ax = np.array(ax, float) / np.linalg.norm(ax)
            rows.append(np.r_[ax * np.sin(th / 2), np.cos(th / 2), 2.0, -1.0, 0.5])
    return np.array(rows)


def rel_err(got, ref, axis=-1):
    return np.max(np.abs(got - ref) / np.maximum(1, np.linalg.norm(ref, axis=axis, keepdims=True)))


def pose_err(got, ref):
    """Quaternion components (either sign of the whole pose's quaternion) and relative translation."""
    dq = np.minimum(np.max(np.abs(got[..., :4] - ref[..., :4]), -1), np.max(np.abs(got[..., :4] + ref[..., :4]), -1))
    return max(np.max(dq), rel_err(got[..., 4:], ref[..., 4:]))


# ---- apply, compose, inverse ----------------------------------------------------------------------------

def test_apply_and_inverse_against_numpy(ctx):
    p = np.vstack([random_poses(300, 1), edge_poses()])
    pts = np.random.default_rng(2).uniform(-20, 20, (len(p), 3))
    R, t = rmat(p[:, :4]), p[:, 4:]
    want = (R @ pts[:, :, None])[:, :, 0] + t
    got = quatvk.pose_apply(p.astype(np.float32), pts.astype(np.float32), ctx=ctx)
    assert got.dtype == np.float32 and got.shape == (len(p), 3)
    assert rel_err(got, want) <= TOL
    inv = (np.swapaxes(R, 1, 2) @ (pts - t)[:, :, None])[:, :, 0]
    assert rel_err(quatvk.pose_apply_inverse(p, pts, ctx=ctx), inv) <= TOL  # float64 input converted
    # One pose for all points, and one unbatched pose and point.
    one = quatvk.pose_apply(p[7], pts, ctx=ctx)
    assert rel_err(one, (R[7] @ pts.T).T + t[7]) <= TOL
    single = quatvk.pose_apply(p[7], pts[3], ctx=ctx)
    assert single.shape == (3,)
    assert rel_err(single, R[7] @ pts[3] + t[7]) <= TOL


def test_compose_and_inverse_against_numpy(ctx):
    a, b = random_poses(257, 3), random_poses(257, 4)
    got = quatvk.pose_compose(a, b, ctx=ctx)
    want = np.concatenate([qmul(a[:, :4], b[:, :4]), a[:, 4:] + (rmat(a[:, :4]) @ b[:, 4:, None])[:, :, 0]], 1)
    assert got.shape == (257, 7)
    assert pose_err(got, want) <= TOL
    assert pose_err(quatvk.pose_compose(a[0], b, ctx=ctx), np.concatenate(
        [qmul(a[0, :4], b[:, :4]), a[0, 4:] + (rmat(a[0, :4]) @ b[:, 4:, None])[:, :, 0]], 1)) <= TOL
    inv = quatvk.pose_inverse(a, ctx=ctx)
    want_inv = np.concatenate([qconj(a[:, :4]), -(np.swapaxes(rmat(a[:, :4]), 1, 2) @ a[:, 4:, None])[:, :, 0]], 1)
    assert pose_err(inv, want_inv) <= TOL
    # a o a^-1 is the identity.
    ident = quatvk.pose_compose(a, inv, ctx=ctx)
    assert np.max(np.abs(np.abs(ident[:, 3]) - 1)) < 1e-6
    assert np.max(np.abs(ident[:, 4:])) < 1e-5


def test_non_unit_quaternions_rotate_as_normalised(ctx):
    p = random_poses(20, 5)
    scaled = p.copy()
    scaled[:, :4] *= np.linspace(0.3, 3, 20)[:, None]
    pts = np.ones((20, 3))
    assert rel_err(quatvk.pose_apply(scaled, pts, ctx=ctx), quatvk.pose_apply(p, pts, ctx=ctx)) <= 2 * TOL
    m = quatvk.pose_to_matrix4(scaled, ctx=ctx)
    assert np.max(np.abs(m[:, :3, :3] - rmat(p[:, :4]))) <= TOL


# ---- 4x4 matrices ------------------------------------------------------------------------------------

def test_matrix4_against_numpy_and_round_trip(ctx):
    p = np.vstack([random_poses(65, 6), edge_poses()])
    m = quatvk.pose_to_matrix4(p, ctx=ctx)
    assert m.shape == (len(p), 4, 4)
    assert np.max(np.abs(m[:, :3, :3] - rmat(p[:, :4]))) <= TOL
    assert np.array_equal(m[:, :3, 3], p[:, 4:].astype(np.float32))
    assert np.array_equal(m[:, 3], np.tile([0, 0, 0, 1], (len(p), 1)))
    back = quatvk.pose_from_matrix4(m, ctx=ctx)
    assert np.all(back[:, 3] >= 0)
    assert pose_err(back, p) <= TOL
    # A scaled rotation (det > 0) gives scipy's rotation of the 3x3 part.
    from scipy.spatial.transform import Rotation as SR
    s = m.astype(np.float64).copy()
    s[:, :3, :3] *= 2.5
    q = canon(SR.from_matrix(s[:, :3, :3]).as_quat())
    assert pose_err(quatvk.pose_from_matrix4(s, ctx=ctx), np.concatenate([q, s[:, :3, 3]], 1)) <= TOL


def test_matrix4_against_transforms3d(ctx):
    t3d = pytest.importorskip("transforms3d")
    p = random_poses(30, 7)
    m = quatvk.pose_to_matrix4(p, ctx=ctx)
    for i in range(len(p)):
        x, y, z, w = p[i, :4]
        want = t3d.affines.compose(p[i, 4:], t3d.quaternions.quat2mat([w, x, y, z]), [1, 1, 1])
        assert np.max(np.abs(m[i] - want)) <= TOL * max(1, np.linalg.norm(p[i, 4:]))
        back = quatvk.pose_from_matrix4(want, ctx=ctx)
        t, R, _, _ = t3d.affines.decompose(want)
        q = t3d.quaternions.mat2quat(R)  # w, x, y, z
        assert pose_err(back, np.r_[q[1:], q[0], t]) <= TOL


def test_bad_matrices_are_refused_naming_the_row(ctx):
    m = quatvk.pose_to_matrix4(random_poses(5, 8), ctx=ctx).astype(np.float64)
    bad = m.copy()
    bad[3, 3] = [0, 0, 0.5, 1]
    with pytest.raises(ValueError, match=r"pose_from_matrix4: m\[3\].*last row"):
        quatvk.pose_from_matrix4(bad, ctx=ctx)
    bad = m.copy()
    bad[2, :3, 0] *= -1  # a reflection
    with pytest.raises(ValueError, match=r"m\[2\].*determinant"):
        quatvk.pose_from_matrix4(bad, ctx=ctx)
    bad = m.copy()
    bad[4, 1, 2] = np.nan
    with pytest.raises(ValueError, match=r"matrix\[4\].*non-finite"):
        quatvk.pose_from_matrix4(bad, ctx=ctx)
    with pytest.raises(ValueError, match=r"shape \(4, 4\) or \(N, 4, 4\)"):
        quatvk.pose_from_matrix4(np.eye(3), ctx=ctx)


# ---- exponential coordinates ----------------------------------------------------------------------------

def test_exp_coords_against_numpy_and_round_trip(ctx):
    p = np.vstack([random_poses(200, 9), edge_poses()])
    e = quatvk.pose_to_exp_coords(p, ctx=ctx)
    want = ref_to_exp(p)
    assert e.shape == (len(p), 6)
    # Near pi the rotation vector may take either sign; the reference of the sign taken is v + phi x t.
    flip = np.sum(e[:, :3] * want[:, :3], 1) < 0
    alt = np.concatenate([-want[:, :3], want[:, 3:] + np.cross(want[:, :3], p[:, 4:])], 1)
    ref = np.where(flip[:, None], alt, want)
    assert np.all(np.linalg.norm(want[flip, :3], axis=1) > np.pi - 1e-5)
    assert np.max(np.abs(e[:, :3] - ref[:, :3])) <= EXP_TOL
    assert rel_err(e[:, 3:], ref[:, 3:]) <= EXP_TOL
    back = quatvk.pose_from_exp_coords(e, ctx=ctx)
    assert np.all(back[:, 3] >= 0)
    assert pose_err(back, p) <= TOL
    # A pure translation: v = t; the identity rotation: phi = 0.
    e0 = quatvk.pose_to_exp_coords([0, 0, 0, 1, 1, -2, 3], ctx=ctx)
    assert np.array_equal(e0, np.array([0, 0, 0, 1, -2, 3], np.float32))


def test_from_exp_coords_long_rotation_vectors(ctx):
    rng = np.random.default_rng(10)
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    th = np.r_[np.linspace(3.2, 15.9, 25), np.linspace(16.1, 1000, 25)]
    phi = (d * th[:, None]).astype(np.float32).astype(np.float64)
    v = rng.uniform(-3, 3, (50, 3))
    got = quatvk.pose_from_exp_coords(np.concatenate([phi, v], 1), ctx=ctx)
    # t = J_l(phi) v with the unreduced angle: sin/th I + (1 - sin/th) u u^T + (1 - cos)/th [u]x.
    t_ = np.linalg.norm(phi, axis=1)
    u = phi / t_[:, None]
    J = (np.sin(t_) / t_)[:, None, None] * np.eye(3) + (1 - np.sin(t_) / t_)[:, None, None] * (
        u[:, :, None] * u[:, None, :]) + ((1 - np.cos(t_)) / t_)[:, None, None] * skew(u)
    want_t = (J @ v[:, :, None])[:, :, 0]
    half = t_ / 2
    want_q = canon(np.concatenate([u * np.sin(half)[:, None], np.cos(half)[:, None]], 1))
    assert pose_err(got, np.concatenate([want_q, want_t], 1)) <= TOL


# ---- dual quaternions ------------------------------------------------------------------------------------

def test_dual_quat_against_numpy_q_and_minus_q_and_scale(ctx):
    p = np.vstack([random_poses(100, 11), edge_poses()])
    d = quatvk.pose_to_dual_quat(p, ctx=ctx)
    r = canon(p[:, :4])
    want = np.concatenate([r, 0.5 * qmul(np.concatenate([p[:, 4:], np.zeros((len(p), 1))], 1), r)], 1)
    assert d.shape == (len(p), 8)
    assert np.all(d[:, 3] >= 0)
    assert np.max(np.abs(d[:, :4] - want[:, :4])) <= TOL
    assert rel_err(d[:, 4:], want[:, 4:]) <= TOL
    minus = p.copy()
    minus[:, :4] *= -1
    assert np.max(np.abs(quatvk.pose_to_dual_quat(minus, ctx=ctx) - d)) <= 1e-6
    assert pose_err(quatvk.pose_from_dual_quat(d, ctx=ctx), p) <= TOL
    assert pose_err(quatvk.pose_from_dual_quat(-3 * d.astype(np.float64), ctx=ctx), p) <= TOL
    sf = quatvk.pose_to_dual_quat(p, True, ctx=ctx)
    assert np.array_equal(sf, d[:, [3, 0, 1, 2, 7, 4, 5, 6]])
    assert pose_err(quatvk.pose_from_dual_quat(sf, scalar_first=True, ctx=ctx), p) <= TOL


def test_zero_real_part_and_bad_values_are_refused(ctx):
    d = np.zeros((3, 8), np.float32)
    d[:, 3] = 1
    d[1, :4] = 0
    with pytest.raises(ValueError, match=r"pose_from_dual_quat: d\[1\].*zero real part"):
        quatvk.pose_from_dual_quat(d, ctx=ctx)
    p = random_poses(4, 12)
    p[2, 5] = np.inf
    with pytest.raises(ValueError, match=r"pose_inverse: pose\[2\].*non-finite"):
        quatvk.pose_inverse(p, ctx=ctx)
    p = random_poses(4, 12)
    p[1, :4] = 0
    with pytest.raises(ValueError, match=r"pose_compose: b\[1\].*zero"):
        quatvk.pose_compose(random_poses(4, 13), p, ctx=ctx)
    with pytest.raises(ValueError, match=r"pose_apply: pose must have shape \(7,\)"):
        quatvk.pose_apply(np.zeros((2, 4)), np.zeros((2, 3)), ctx=ctx)
    with pytest.raises(ValueError, match="pose_compose: a has 3 items and b has 2"):
        quatvk.pose_compose(random_poses(3, 1), random_poses(2, 1), ctx=ctx)


def test_empty_inputs(ctx):
    assert quatvk.pose_apply(np.zeros((0, 7)), np.zeros((0, 3)), ctx=ctx).shape == (0, 3)
    assert quatvk.pose_to_matrix4(np.zeros((0, 7)), ctx=ctx).shape == (0, 4, 4)
    assert quatvk.pose_from_dual_quat(np.zeros((0, 8)), ctx=ctx).shape == (0, 7)
