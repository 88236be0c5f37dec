"""scipy 1.16's additions to quatvk.Rotation: from_quat / as_quat (scalar_first, canonical), r ** p,
approx_equal, random(rng=), from_davenport and as_davenport, on the default device and on
Context("cpu"). The machine's scipy is older (1.10), so the references are closed forms, round trips,
scipy 1.16's documented examples and float64 numpy implementations written here."""
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as SR

import quatvk
from quatvk import Rotation
from qdata import SEQS, mixed_quats, rot_angle_err, unit64

EX, EY, EZ = [1, 0, 0], [0, 1, 0], [0, 0, 1]


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


# ---- float64 references ---------------------------------------------------------------------------------

def mul(p, q):
    p, q = np.broadcast_arrays(np.reshape(p, (-1, 4)), np.reshape(q, (-1, 4)))
    pv, pw, qv, qw = p[:, :3], p[:, 3:], q[:, :3], q[:, 3:]
    return np.concatenate([pw * qv + qw * pv + np.cross(pv, qv), pw * qw - np.sum(pv * qv, 1, keepdims=True)], 1)


def about(axis, angle):
    """Quaternions (N, 4) of the rotations by angle (N,) about axis (3,) (any length)."""
    n = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    angle = np.atleast_1d(np.asarray(angle, np.float64))
    return np.concatenate([np.sin(angle / 2)[:, None] * n, np.cos(angle / 2)[:, None]], 1)


def ref_from_davenport(axes, order, angles):
    axes = np.atleast_2d(np.asarray(axes, np.float64))
    angles = np.asarray(angles, np.float64).reshape(-1, len(axes))
    q = np.tile([0.0, 0, 0, 1], (len(angles), 1))
    for i in range(len(axes)):
        qi = about(axes[i], angles[:, i])
        q = mul(qi, q) if order[0] == "e" else mul(q, qi)
    return q


def ref_pow(q, p):
    """scipy's r ** p on quaternions (N, 4): the principal angle (w < 0 turned round; at w == 0 the
    stored axis), scaled."""
    q = unit64(np.reshape(q, (-1, 4)))
    q = np.where(q[:, 3:] < 0, -q, q)
    s = np.linalg.norm(q[:, :3], axis=1)
    angle = 2 * np.arctan2(s, q[:, 3])
    axis = np.where(s[:, None] > 0, q[:, :3] / np.where(s > 0, s, 1)[:, None], [[1.0, 0, 0]])
    return np.concatenate([np.sin(p * angle / 2)[:, None] * axis, np.cos(p * angle / 2)[:, None]], 1)


def ref_as_davenport(q, axes, order):
    """Shuster & Markley's general Davenport angles (the formulation of scipy 1.16), in float64."""
    q = unit64(np.reshape(q, (-1, 4)))
    n1, n2, n3 = (np.asarray(a, np.float64) / np.linalg.norm(a) for a in axes)
    extrinsic = order[0] == "e"
    if not extrinsic:
        n1, n3 = n3, n1
    nc = np.cross(n1, n2)
    lam = np.arctan2(n3 @ nc, n3 @ n1)
    flip = lam < 0
    if flip:
        n2, nc, lam = -n2, -nc, -lam
    t = mul(np.concatenate([np.sin(lam / 2) * n2, [np.cos(lam / 2)]]), q)
    a, b, c, d = t[:, 3], t[:, :3] @ n1, t[:, :3] @ n2, t[:, :3] @ nc
    out = np.empty((len(q), 3))
    out[:, 1] = 2 * np.arctan2(np.hypot(c, d), np.hypot(a, b))
    case = np.where(np.abs(out[:, 1]) <= 1e-6, 1, np.where(np.abs(out[:, 1] - np.pi) <= 1e-6, 2, 0))
    hs, hd = np.arctan2(b, a), np.arctan2(d, c)
    first, third = (0, 2) if extrinsic else (2, 0)
    out[:, first], out[:, third] = hs - hd, hs + hd
    lock = case != 0
    out[lock, 2] = 0
    out[lock, 0] = np.where(case[lock] == 1, 2 * hs[lock], 2 * hd[lock] * (-1 if extrinsic else 1))
    out[:, 1] -= lam
    out = np.where(out < -np.pi, out + 2 * np.pi, np.where(out > np.pi, out - 2 * np.pi, out))
    if flip:
        out[:, 1] = -out[:, 1]
    return out, lock


def wrap_err(a, b):
    return float(np.max(np.abs(np.remainder(np.asarray(a, np.float64) - b + np.pi, 2 * np.pi) - np.pi),
                        initial=0))


def random_axes(rng, lengths=(2.5, 1.0, 0.5)):
    """Non-basis axes: n2 random, n1 and n3 random and orthogonal to n2 (any angle between them)."""
    n2 = rng.normal(size=3)
    n2 /= np.linalg.norm(n2)
    out = []
    for _ in range(2):
        v = rng.normal(size=3)
        v -= (v @ n2) * n2
        out.append(v / np.linalg.norm(v))
    return np.array([out[0] * lengths[0], n2 * lengths[1], out[1] * lengths[2]])


def rnd(n, seed):
    return Rotation.random(n, random_state=seed).as_quat()


# ---- from_quat / as_quat ------------------------------------------------------------------------------------

def test_scalar_first_round_trip(ctx, tol):
    q = mixed_quats(n=300, seed=5)
    r = Rotation.from_quat(np.roll(q, 1, axis=1), scalar_first=True, ctx=ctx)
    assert np.abs(r.as_quat() - unit64(q)).max() <= tol["kQuatTol"]
    assert np.abs(r.as_quat(scalar_first=True) - np.roll(unit64(q), 1, axis=1)).max() <= tol["kQuatTol"]
    one = Rotation.from_quat([1.0, 0, 0, 0], scalar_first=True, ctx=ctx)  # w, x, y, z: the identity
    assert one.single and np.array_equal(one.as_quat(), [0, 0, 0, 1])
    assert np.array_equal(one.as_quat(scalar_first=True), [1, 0, 0, 0])
    with pytest.raises(ValueError, match="quat"):
        Rotation.from_quat(np.ones((2, 3)), scalar_first=True, ctx=ctx)
    with pytest.raises(ValueError):
        Rotation.from_quat([0.0, 0, 0, 0], scalar_first=True, ctx=ctx)


def test_as_quat_canonical(ctx):
    cases = np.array([[0.0, 0, 0.6, -0.8], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0], [0.6, 0, 0, 0.8],
                      [0, 0.6, -0.8, 0], [-0.5, 0.5, 0.5, 0.5]])
    r = Rotation.from_quat(cases, ctx=ctx)
    c = r.as_quat(canonical=True)
    want = np.array([[0.0, 0, -0.6, 0.8], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.6, 0, 0, 0.8],
                     [0, 0.6, -0.8, 0], [-0.5, 0.5, 0.5, 0.5]])
    assert np.allclose(c, want, atol=1e-7, rtol=0)
    assert np.array_equal(r.as_quat(), r.as_quat(canonical=False))  # the stored signs otherwise
    q = mixed_quats(n=500, seed=8)
    rr = Rotation.from_quat(q, ctx=ctx)
    c = rr.as_quat(canonical=True)
    assert np.all(c[:, 3] >= 0)
    assert float(rot_angle_err(c, q).max()) <= 1e-6
    assert np.array_equal(rr.as_quat(True, scalar_first=True), np.roll(c, 1, axis=1))
    assert Rotation.from_quat(cases[1], ctx=ctx).as_quat(canonical=True).shape == (4,)


# ---- powers ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("p", [0.5, 2.0, -0.5, 3.0, 1 / 3, -2.5, 10.0])
def test_pow_closed_form(ctx, tol, p):
    theta = np.linspace(0.05, np.pi - 0.05, 40)
    axis = np.array([1.0, -2.0, 0.5])
    r = Rotation.from_quat(about(axis, theta), ctx=ctx)
    got = (r ** p).as_quat()
    want = about(axis, p * theta)
    assert float(rot_angle_err(got, want).max()) <= abs(p) * tol["kAngleTol"] + 1e-6


def test_pow_special_exponents(ctx):
    q = mixed_quats(n=50, seed=2)
    r = Rotation.from_quat(q, ctx=ctx)
    ident = r ** 0
    assert len(ident) == len(q) and np.array_equal(ident.as_quat(), np.tile([0, 0, 0, 1], (len(q), 1)))
    assert (r[0] ** 0).single
    assert np.array_equal((r ** -1).as_quat(), r.inv().as_quat())  # scipy's inv, sign included
    one = r ** 1
    assert one is not r and np.array_equal(one.as_quat(), r.as_quat())
    assert np.array_equal((r ** np.float32(1.0)).as_quat(), r.as_quat())
    assert np.array_equal((r ** np.array([0])).as_quat(), ident.as_quat())
    assert (r[3] ** 2.5).single and (r[3] ** 2.5).as_quat().shape == (4,)


def test_pow_integer_equals_products(ctx, tol):
    r = Rotation.from_quat(rnd(300, 4), ctx=ctx)
    for k in (2, 3, 5, -2, -3):
        prod = r if k > 0 else r.inv()
        for _ in range(abs(k) - 1):
            prod = prod * (r if k > 0 else r.inv())
        err = rot_angle_err((r ** k).as_quat(), prod.as_quat())
        assert float(err.max()) <= abs(k) * tol["kAngleTol"] + 4e-6, k


def test_pow_half_twice_is_the_rotation(ctx, tol):
    q = mixed_quats(n=400, seed=6)
    r = Rotation.from_quat(q, ctx=ctx)
    h = r ** 0.5
    assert float(rot_angle_err((h * h).as_quat(), q).max()) <= 2 * tol["kAngleTol"]
    # the principal root: half of the angle in [0, pi], so |angle of h| <= pi / 2
    assert float(np.max(h.magnitude())) <= np.pi / 2 + 1e-6


@pytest.mark.parametrize("p", [0.5, -0.25, 1.5, 7.0, 100.0, -33.3])
def test_pow_reference(ctx, tol, p):
    q = mixed_quats(n=600, seed=9)
    got = (Rotation.from_quat(q, ctx=ctx) ** p).as_quat()
    assert float(rot_angle_err(got, ref_pow(q, p)).max()) <= abs(p) * tol["kAngleTol"] + 2e-6


def test_pow_half_turn_keeps_the_stored_axis(ctx):
    # scipy: at w == 0 the rotation vector is pi times the stored (x, y, z), so r ** 0.5 of
    # (-1, 0, 0, 0) turns by -90 degrees about x, of (1, 0, 0, 0) by +90
    for sign in (-1.0, 1.0):
        for axis in np.eye(3):
            got = (Rotation.from_quat(np.r_[sign * axis, 0.0], ctx=ctx) ** 0.5).as_quat()
            want = about(axis, sign * np.pi / 2)[0]
            assert np.abs(got - want).max() <= 1e-6, (sign, axis)


def test_pow_bad_exponents(ctx):
    r = Rotation.from_quat(rnd(3, 1), ctx=ctx)
    with pytest.raises(TypeError):
        r ** "2"
    with pytest.raises(TypeError):
        r ** None
    with pytest.raises(ValueError, match="Array exponent must be a scalar"):
        r ** np.array([1.0, 2.0])
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="finite"):
            r ** bad
    with pytest.raises(NotImplementedError, match="modulus not supported"):
        pow(r, 2, 3)


# ---- approx_equal ------------------------------------------------------------------------------------------------

def test_approx_equal(ctx):
    q = rnd(20, 3)
    r = Rotation.from_quat(q, ctx=ctx)
    same = r.approx_equal(Rotation.from_quat(-q, ctx=ctx))  # q and -q: the same rotations
    assert same.shape == (20,) and same.dtype == bool and same.all()
    tiny = Rotation.from_quat(mul(about([0, 0, 1], 1e-6), q), ctx=ctx)  # 1e-6 rad apart
    assert not r.approx_equal(tiny).any()  # scipy's default atol: 1e-8 rad
    assert r.approx_equal(tiny, atol=1e-5).all()
    half = Rotation.from_quat(mul(about([1, 1, 0], np.deg2rad(0.5)), q), ctx=ctx)
    assert r.approx_equal(half, atol=1, degrees=True).all()
    assert not r.approx_equal(half, atol=0.1, degrees=True).any()
    s = r[4].approx_equal(r[4])
    assert isinstance(s, (bool, np.bool_)) and s
    assert r[4].approx_equal(r).shape == (20,) and r[4].approx_equal(r)[4]
    assert r.approx_equal(r[4]).sum() == 1
    assert r[:1].approx_equal(r[:1]).shape == (1,)
    with pytest.warns(UserWarning, match="atol must be set to use the degrees flag"):
        assert r.approx_equal(r, degrees=True).all()
    with pytest.raises(ValueError, match="Expected equal number of rotations"):
        r.approx_equal(r[:3])
    with pytest.raises(TypeError, match="other"):
        r.approx_equal(q)
    with pytest.raises(TypeError, match="atol"):
        r.approx_equal(r, atol="1")
    with pytest.raises(ValueError, match="atol"):
        r.approx_equal(r, atol=np.nan)


# ---- random --------------------------------------------------------------------------------------------------------

def test_random_rng_draws_as_scipy():
    sample = np.random.default_rng(12).normal(size=(7, 4))
    want = sample / np.linalg.norm(sample, axis=1, keepdims=True)
    got = Rotation.random(7, rng=np.random.default_rng(12)).as_quat()
    assert np.abs(got - want).max() <= 1e-7
    assert np.array_equal(Rotation.random(7, rng=12).as_quat(), got)  # a seed goes to default_rng
    one = Rotation.random(rng=np.random.default_rng(5))
    s1 = np.random.default_rng(5).normal(size=4)
    assert one.single and np.abs(one.as_quat() - s1 / np.linalg.norm(s1)).max() <= 1e-7
    # random_state keeps scipy 1.10's meaning (RandomState), positionally or by name
    assert np.abs(Rotation.random(6, 3).as_quat() - SR.random(6, 3).as_quat()).max() <= 1e-7
    assert np.abs(Rotation.random(6, random_state=3).as_quat() - SR.random(6, random_state=3).as_quat()).max() <= 1e-7
    gen = np.random.default_rng(1)
    a, b = Rotation.random(3, rng=gen), Rotation.random(3, rng=gen)  # the Generator's state moves on
    assert not np.array_equal(a.as_quat(), b.as_quat())
    assert len(Rotation.random(0, rng=1)) == 0
    with pytest.raises(TypeError, match="rng"):
        Rotation.random(3, random_state=1, rng=1)


# ---- Davenport angles ------------------------------------------------------------------------------------------------

def test_from_davenport_scipy_examples(ctx):
    # scipy 1.16's documented example: non-canonical axes, not normalised
    r = Rotation.from_davenport([[2, 0, 0], [0, 1, 0], [1, 0, 1]], "extrinsic", [90, 45, 30], degrees=True,
                                ctx=ctx)
    want = np.array([0.701057, 0.430459, -0.092296, 0.560986])
    assert r.single and min(np.abs(r.as_quat() - want).max(), np.abs(r.as_quat() + want).max()) <= 2e-6
    r = Rotation.from_davenport([EZ, EY, EX], "extrinsic", [90, 0, 0], degrees=True, ctx=ctx)
    assert np.abs(r.as_euler("zyx", degrees=True) - [90, 0, 0]).max() <= 1e-4
    assert Rotation.from_davenport([EZ, EY, EX], "e", [[90, 45, 30], [35, 45, 90]], degrees=True,
                                   ctx=ctx).as_quat().shape == (2, 4)
    assert Rotation.from_davenport([EZ, EX], "extrinsic", [[90, 45], [35, 45]], degrees=True,
                                   ctx=ctx).as_quat().shape == (2, 4)


@pytest.mark.parametrize("order", ["extrinsic", "intrinsic", "e", "i"])
def test_from_davenport_reference(ctx, tol, order):
    rng = np.random.default_rng(21)
    angles = rng.uniform(-4, 4, size=(500, 3))
    for _ in range(3):
        axes = random_axes(rng)
        got = Rotation.from_davenport(axes, order, angles, ctx=ctx).as_quat()
        assert np.all(got[:, 3] >= 0)
        assert float(rot_angle_err(got, ref_from_davenport(axes, order, angles)).max()) <= 3 * tol["kAngleTol"]
    # basis axes: from_euler of the matching sequence
    seq = "zxz" if order[0] == "e" else "ZXZ"
    e = Rotation.from_euler(seq, angles, ctx=ctx).as_quat()
    d = Rotation.from_davenport([EZ, EX, EZ], order, angles, ctx=ctx).as_quat()
    assert float(rot_angle_err(d, e).max()) <= 3 * tol["kAngleTol"]
    # one and two axes, scipy's angle shapes
    one = Rotation.from_davenport([0, 0, 2], order, 0.5, ctx=ctx)
    assert one.single and float(rot_angle_err(one.as_quat(), about(EZ, 0.5))[0]) <= 1e-6
    many = Rotation.from_davenport([0, 0, 2], order, angles[:, 0], ctx=ctx)
    assert len(many) == 500 and float(rot_angle_err(many.as_quat(), about(EZ, angles[:, 0])).max()) <= 2e-6
    assert len(Rotation.from_davenport([EZ], order, angles[:, :1], ctx=ctx)) == 500
    two = Rotation.from_davenport(axes[:2], order, angles[:, :2], ctx=ctx)
    assert float(rot_angle_err(two.as_quat(), ref_from_davenport(axes[:2], order, angles[:, :2])).max()) <= 2e-5
    assert len(Rotation.from_davenport(axes, order, np.zeros((0, 3)), ctx=ctx)) == 0
    big = Rotation.from_davenport(axes, order, [1000.0, -2e4, 77777.7], degrees=True, ctx=ctx)
    ref = ref_from_davenport(axes, order, np.deg2rad([[1000.0, -2e4, 77777.7]]))
    assert float(rot_angle_err(big.as_quat(), ref)[0]) <= 1e-5


def test_as_davenport_basis_axes_are_euler(ctx, tol):
    q = mixed_quats(n=300, seed=13)
    r = Rotation.from_quat(q, ctx=ctx)
    basis = {"x": EX, "y": EY, "z": EZ}
    for seq in SEQS:
        axes = [basis[c] for c in seq.lower()]
        order = "intrinsic" if seq.isupper() else "extrinsic"
        with warnings.catch_warnings(record=True) as we:
            warnings.simplefilter("always")
            e = r.as_euler(seq)
        with warnings.catch_warnings(record=True) as wd:
            warnings.simplefilter("always")
            d = r.as_davenport(axes, order)
        assert d.shape == (len(q), 3) and d.dtype == np.float32
        assert len(we) == len(wd), seq
        # where the Euler angles are not at (or next to) gimbal lock, the angles agree; everywhere
        # the angles give back the rotation
        _, lock_e = quatvk._quatvk.to_euler(q, seq)
        free = ~lock_e
        assert wrap_err(d[free], e[free]) <= 2 * tol["kAngleTol"], seq
        back = Rotation.from_davenport(axes, order, d).as_quat()
        assert float(rot_angle_err(back, q).max()) <= 4 * tol["kAngleTol"], seq


@pytest.mark.parametrize("order", ["extrinsic", "intrinsic"])
def test_as_davenport_reference_and_round_trip(ctx, tol, order):
    rng = np.random.default_rng(17 if order[0] == "e" else 18)
    q = rnd(1001, 2)  # not a multiple of the workgroup size
    r = Rotation.from_quat(q, ctx=ctx)
    for k in range(4):
        axes = random_axes(rng)
        if k == 3:
            axes[2] = -axes[0]  # lambda = pi
        got = r.as_davenport(axes, order)
        want, lock = ref_as_davenport(q, axes, order)
        assert not lock.any()
        assert wrap_err(got, want) <= 2 * tol["kAngleTol"]
        back = Rotation.from_davenport(axes, order, got, ctx=ctx).as_quat()
        assert float(rot_angle_err(back, q).max()) <= 4 * tol["kAngleTol"]
        # scipy's ranges: first and third in [-pi, pi], second in [-lambda, pi - lambda] (or negated)
        n1, n3 = axes[0] / np.linalg.norm(axes[0]), axes[2] / np.linalg.norm(axes[2])
        lam = np.arccos(np.clip(n1 @ n3, -1, 1))
        assert np.all(np.abs(got[:, [0, 2]]) <= np.pi + 1e-6)
        b = got[:, 1]
        inside = lambda x: (x >= -lam - 1e-5) & (x <= np.pi - lam + 1e-5)  # noqa: E731
        assert np.all(inside(b)) or np.all(inside(-b))
        deg = r.as_davenport(axes, order, degrees=True)
        assert wrap_err(np.deg2rad(deg.astype(np.float64)), want) <= 2 * tol["kAngleTol"]


def test_as_davenport_gimbal_lock(ctx):
    rng = np.random.default_rng(4)
    for order in ("extrinsic", "intrinsic"):
        axes = random_axes(rng)
        n1, n3 = axes[0] / np.linalg.norm(axes[0]), axes[2] / np.linalg.norm(axes[2])
        lam = np.arccos(np.clip(n1 @ n3, -1, 1))
        angles = np.array([[a, b, 0.7] for b in (-lam, np.pi - lam, lam, lam - np.pi) for a in (-2.0, 0.4)])
        q = ref_from_davenport(axes, order, angles)
        r = Rotation.from_quat(q, ctx=ctx)
        with pytest.warns(UserWarning, match="Gimbal lock detected"):
            got = r.as_davenport(axes, order)
        _, lock = ref_as_davenport(q, axes, order)
        assert lock.sum() >= 4
        assert np.all(got[lock, 2] == 0)
        back = Rotation.from_davenport(axes, order, got, ctx=ctx).as_quat()
        assert float(rot_angle_err(back, q).max()) <= 2e-5
        with pytest.warns(UserWarning, match="Gimbal lock detected"):
            r[int(np.nonzero(lock)[0][0])].as_davenport(axes, order)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Rotation.from_quat(rnd(10, 1), ctx=ctx).as_davenport(random_axes(rng), "e")  # no lock, no warning


def test_as_davenport_shapes(ctx):
    axes = [EZ, EX, EY]
    r = Rotation.from_rotvec([0, 0, np.pi / 2], ctx=ctx)
    d = r.as_davenport(axes, "extrinsic", degrees=True)
    assert d.shape == (3,) and np.abs(d - [90, 0, 0]).max() <= 1e-4  # scipy 1.16's example
    assert Rotation.from_rotvec([[0, 0, np.pi / 2]], ctx=ctx).as_davenport(axes, "extrinsic").shape == (1, 3)
    two = Rotation.from_rotvec([[0, 0, 90], [45, 0, 0]], degrees=True, ctx=ctx).as_davenport(axes, "e", degrees=True)
    assert np.abs(two - [[90, 0, 0], [0, 45, 0]]).max() <= 1e-4
    empty = Rotation.from_quat(np.zeros((0, 4)), ctx=ctx)
    assert empty.as_davenport(axes, "e").shape == (0, 3)


def test_davenport_bad_input(ctx):
    r = Rotation.from_quat(rnd(4, 1), ctx=ctx)
    axes = [EZ, EX, EY]
    for fn in (lambda o: r.as_davenport(axes, o), lambda o: Rotation.from_davenport(axes, o, [1, 2, 3], ctx=ctx)):
        for bad in ("x", "Extrinsic", 1, None):
            with pytest.raises(ValueError, match="order should be 'e'/'extrinsic'"):
                fn(bad)
    with pytest.raises(ValueError, match="Expected 3 axes"):
        r.as_davenport([EZ, EX], "e")
    with pytest.raises(ValueError, match="Axes must be vectors of length 3"):
        r.as_davenport([[1, 0], [0, 1], [1, 1]], "e")
    with pytest.raises(ValueError, match="Consecutive axes must be orthogonal"):
        r.as_davenport([EZ, [0.1, 0, 1], EY], "e")
    with pytest.raises(ValueError, match="Consecutive axes must be orthogonal"):
        r.as_davenport([EZ, EX, [-1, 0.2, 0]], "e")  # a negative dot product too
    with pytest.raises(ValueError, match="axes"):
        r.as_davenport([EZ, [0, 0, 0], EY], "e")
    with pytest.raises(ValueError, match="axes"):
        r.as_davenport([EZ, EX, [np.nan, 0, 1]], "e")
    with pytest.raises(TypeError, match="axes"):
        r.as_davenport([["a", "b", "c"]] * 3, "e")
    with pytest.raises(ValueError, match="Expected up to 3 axes"):
        Rotation.from_davenport([EX, EY, EZ, EX], "e", [1, 2, 3, 4], ctx=ctx)
    with pytest.raises(ValueError, match="Axes must be vectors of length 3"):
        Rotation.from_davenport([1, 2], "e", 1.0, ctx=ctx)
    with pytest.raises(ValueError, match="Consecutive axes must be orthogonal"):
        Rotation.from_davenport([EX, [1, 1, 0]], "e", [1, 2], ctx=ctx)
    with pytest.raises(ValueError, match="angles"):
        Rotation.from_davenport(axes, "e", [1, 2], ctx=ctx)
    with pytest.raises(ValueError, match="angles"):
        Rotation.from_davenport(axes, "e", np.ones((2, 2, 3)), ctx=ctx)
    with pytest.raises(ValueError, match="angles"):
        Rotation.from_davenport(axes, "e", [1, np.nan, 3], ctx=ctx)
    with pytest.raises(ValueError, match="angles"):
        Rotation.from_davenport(axes, "e", [1, 2j, 3], ctx=ctx)
    with pytest.raises(ValueError, match="axes"):
        Rotation.from_davenport([EZ, [0, 0, 0]], "e", [1, 2], ctx=ctx)


def test_to_davenport_function(gpu, cpu, tol):
    q = rnd(257, 7).astype(np.float32)
    axes = random_axes(np.random.default_rng(2))
    a, lock = quatvk.to_davenport(q, axes, "intrinsic", ctx=gpu)
    b, lock_c = quatvk.to_davenport(q, axes, "intrinsic", ctx=cpu)
    assert a.shape == (257, 3) and a.dtype == np.float32 and lock.shape == (257,) and lock.dtype == bool
    assert not lock.any() and not lock_c.any()
    assert wrap_err(a, b) <= tol["kAngleTol"]
    d, _ = quatvk.to_davenport(q[0], axes, "i", degrees=True)
    assert d.shape == (3,) and wrap_err(np.deg2rad(d.astype(np.float64)), b[0]) <= 2 * tol["kAngleTol"]
    assert quatvk.to_davenport(q[:0], axes, ctx=gpu)[0].shape == (0, 3)
    with pytest.raises(ValueError, match="shape"):
        quatvk.to_davenport(q, axes[:2])
    with pytest.raises(ValueError, match="orthogonal"):
        quatvk.to_davenport(q, [EX, [1, 1, 0], EZ])
    with pytest.raises(ValueError, match="order"):
        quatvk.to_davenport(q, axes, "sideways")
    with pytest.raises(ValueError):
        quatvk.to_davenport(np.full((2, 4), np.nan, np.float32), axes)
