"""quatvk.reduce_rotations, Rotation.reduce and Rotation.create_group against a float64 numpy brute
force over every pair, on the GPU and on the CPU reference."""
import re

import numpy as np
import pytest

import quatvk
from quatvk import Rotation

from conftest import ROOT

TIE = float(re.search(r"kReduceTieTol = ([0-9.e+-]+);",
                      (ROOT / "host" / "include" / "quatvk" / "symmetry.hpp").read_text()).group(1))
NAMES = ["I", "O", "T", "C1", "C2", "C7", "D1", "D2", "D5"]
ORDERS = {"I": 60, "O": 24, "T": 12}


def _order(name):
    return ORDERS.get(name) or int(name[1:]) * (2 if name[0] == "D" else 1)


def _unit(q):
    q = np.asarray(q, np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _mul(a, b):
    """Hamilton products, broadcasting over leading axes (float64)."""
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), aw * bw - np.sum(av * bv, -1, keepdims=True)], -1)


def _pair_w(p, left, right):
    """|w| of l p r for every p, l, r: (N, |L| * |R|), l-major."""
    lp = _mul(_unit(left)[None, :, :], _unit(p)[:, None, :])  # (N, L, 4)
    w = _mul(lp[:, :, None, :], _unit(right)[None, None, :, :])[..., 3]  # (N, L, R)
    return np.abs(w).reshape(len(p), len(left) * len(right))


def _brute(p, left, right):
    """The documented rule in float64: the first pair within TIE of the largest |w|."""
    w = _pair_w(p, left, right)
    best = w.max(axis=1, keepdims=True) if len(p) else np.zeros((0, 1))
    pick = np.argmax(w >= best - TIE, axis=1)
    i, j = pick // len(right), pick % len(right)
    q = _mul(_mul(_unit(left)[i], _unit(p)), _unit(right)[j])
    q = _unit(q)
    q[q[:, 3] < 0] *= -1
    # rotations whose pairs all keep clear of the threshold (float32 rounding cannot change the pick)
    clear = np.all(np.abs(w - (best - TIE)) > 1e-6, axis=1)
    return q, i, j, clear


def _random(n, seed):
    return Rotation.random(n, random_state=seed).as_quat()


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


@pytest.mark.parametrize("n", [0, 1, 63, 65, 300])
def test_reduce_rotations_brute_force(ctx, n):
    p, left, right = _random(n, n + 1) if n else np.zeros((0, 4), np.float32), _random(6, 2), _random(4, 3)
    q, i, j = quatvk.reduce_rotations(p, left, right, ctx=ctx)
    assert q.shape == (n, 4) and q.dtype == np.float32 and i.shape == j.shape == (n,)
    wq, wi, wj, clear = _brute(p, left, right)
    assert clear.sum() >= 0.95 * n
    np.testing.assert_array_equal(i[clear], wi[clear])
    np.testing.assert_array_equal(j[clear], wj[clear])
    np.testing.assert_allclose(q[clear], wq[clear], atol=2e-6, rtol=0)
    assert np.all(q[:, 3] >= 0)
    # every rotation: the chosen pair's |w| is within the tie tolerance of the largest
    w = _pair_w(p, left, right)
    chosen = w[np.arange(n), i * len(right) + j]
    assert np.all(chosen >= np.max(w, axis=1, initial=0) - TIE - 1e-6)


def test_reduce_rotations_groups_both_sides(ctx):
    # |G| pairs give the same rotation for every p: the tie rule decides, the same on both paths
    g = Rotation.create_group("O").as_quat()
    p = _random(200, 7)
    q, i, j = quatvk.reduce_rotations(p, g, g, ctx=ctx)
    wq, wi, wj, clear = _brute(p, g, g)
    assert clear.sum() >= 190
    np.testing.assert_array_equal(i[clear], wi[clear])
    np.testing.assert_array_equal(j[clear], wj[clear])
    np.testing.assert_allclose(q[clear], wq[clear], atol=2e-6, rtol=0)


def test_reduce_rotations_sign_and_scale(ctx):
    p, left, right = _random(50, 11), _random(5, 12), _random(3, 13)
    q, i, j = quatvk.reduce_rotations(p, left, right, ctx=ctx)
    q2, i2, j2 = quatvk.reduce_rotations(-3.0 * p, -left * 1e-3, right * 1e6, ctx=ctx)
    np.testing.assert_array_equal(i, i2)
    np.testing.assert_array_equal(j, j2)
    np.testing.assert_allclose(q, q2, atol=2e-6, rtol=0)
    one = quatvk.reduce_rotations(p[4], left, right[0], ctx=ctx)
    batch = quatvk.reduce_rotations(p[4:5], left, right[:1], ctx=ctx)
    assert one[0].shape == (4,) and one[1].shape == () and one[2].shape == ()
    np.testing.assert_array_equal(one[0], batch[0][0])
    assert one[1] == batch[1][0] and one[2] == 0


def test_reduce_rotations_bad_input(ctx):
    p, left = _random(3, 1), _random(2, 2)
    with pytest.raises(ValueError, match="left is empty"):
        quatvk.reduce_rotations(p, np.zeros((0, 4)), left, ctx=ctx)
    with pytest.raises(ValueError, match="right is empty"):
        quatvk.reduce_rotations(p, left, np.zeros((0, 4)), ctx=ctx)
    for arg, idx in (("p", 1), ("left", 0)):
        bad = (p if arg == "p" else left).copy()
        bad[idx, 2] = np.nan
        args = (bad, left, left) if arg == "p" else (p, bad, left)
        with pytest.raises(ValueError, match=rf"{arg}\[{idx}\].*not a rotation"):
            quatvk.reduce_rotations(*args, ctx=ctx)
    zero = left.copy()
    zero[1] = 0
    with pytest.raises(ValueError, match=r"right\[1\].*zero"):
        quatvk.reduce_rotations(p, left, zero, ctx=ctx)
    with pytest.raises(ValueError, match="must have shape"):
        quatvk.reduce_rotations(p[:, :3], left, left, ctx=ctx)
    big = np.tile([0, 0, 0, 1.0], (1025, 1))
    with pytest.raises(ValueError, match="pairs"):
        quatvk.reduce_rotations(p, big, big, ctx=ctx)


# ---- Rotation.reduce --------------------------------------------------------------------------


def test_rotation_reduce_conventions(ctx):
    p = Rotation.from_quat(_random(8, 21), ctx=ctx)
    g = Rotation.create_group("T", ctx=ctx)
    same, li, ri = p.reduce(return_indices=True)
    assert li is None and ri is None
    np.testing.assert_array_equal(same.as_quat(), p.as_quat())
    assert same._quat is not p._quat
    r, li, ri = p.reduce(g, return_indices=True)  # right None: its indices are zeros (scipy 1.10)
    np.testing.assert_array_equal(ri, np.zeros(8))
    back = g[li] * p
    np.testing.assert_allclose(np.abs(np.sum(back.as_quat() * r.as_quat(), axis=1)), 1, atol=2e-6)
    r2, li2, ri2 = p.reduce(right=g, return_indices=True)
    np.testing.assert_array_equal(li2, np.zeros(8))
    assert isinstance(p.reduce(g, g), Rotation)
    # one rotation: a single result and scalar indices
    one, i, j = p[3].reduce(g, g[2], return_indices=True)
    assert one.single and one.as_quat().shape == (4,)
    assert np.ndim(i) == 0 and np.ndim(j) == 0 and j == 0
    # every element reduced by its own group is the identity
    for name in NAMES:
        grp = Rotation.create_group(name, ctx=ctx)
        np.testing.assert_allclose(grp.reduce(grp).magnitude(), 0, atol=1e-5)
        np.testing.assert_allclose(grp.reduce(grp).as_quat()[:, 3], 1, atol=1e-6)
    with pytest.raises(TypeError, match="`left` must be a Rotation"):
        p.reduce(g.as_quat())
    with pytest.raises(ValueError, match="holds no rotations"):
        p.reduce(g[:0])
    assert len(g[:0].reduce(g)) == 0


# ---- Rotation.create_group --------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("axis", "XYZ")
def test_create_group_is_a_group(name, axis):
    q = Rotation.create_group(name, axis).as_quat()
    assert q.dtype == np.float32 and q.shape == (_order(name), 4)
    assert np.all(q[:, 3] >= 0)
    np.testing.assert_allclose(np.linalg.norm(q.astype(np.float64), axis=1), 1, atol=1e-7)
    # distinct rotations, closed under products
    d = np.abs(q.astype(np.float64) @ q.T.astype(np.float64))
    np.fill_diagonal(d, 0)
    assert np.all(d < 1 - 1e-6)
    prod = _mul(q[:, None, :].astype(np.float64), q[None, :, :].astype(np.float64)).reshape(-1, 4)
    assert np.all(np.max(np.abs(prod @ q.T.astype(np.float64)), axis=1) > 1 - 1e-6)


@pytest.mark.parametrize("n", [1, 3, 6])
@pytest.mark.parametrize("axis", "XYZ")
def test_create_group_axes(n, axis):
    e = np.eye(3)["XYZ".index(axis)]
    c = Rotation.create_group(f"C{n}", axis)
    np.testing.assert_allclose(c.apply(e), np.tile(e, (n, 1)), atol=1e-6)  # the axis is fixed
    angles = np.sort(np.round(c.magnitude() * n / (2 * np.pi)).astype(int))
    np.testing.assert_array_equal(angles, np.sort(np.minimum(np.arange(n), n - np.arange(n))))
    d = Rotation.create_group(f"D{n}", axis)
    np.testing.assert_allclose(np.abs(d.apply(e)), np.tile(np.abs(e), (2 * n, 1)), atol=1e-6)
    assert np.sum(d.apply(e) @ e < 0) == n  # n half turns reverse the axis
    assert Rotation.create_group(f"C{n}", axis.lower()).as_quat().tolist() == c.as_quat().tolist()


def test_create_group_bad_names():
    for name in (3, None, b"C3", ["C3"]):
        with pytest.raises(ValueError, match="`group` argument must be a string"):
            Rotation.create_group(name)
    for name in ("Q", "", "C", "c3", "C-1", "C+3", "C 3", "C3 ", "D1.5", "I2", "C\u0663"):
        with pytest.raises(ValueError, match="must be one of 'I', 'O', 'T', 'Dn', 'Cn'"):
            Rotation.create_group(name)
    for name in ("C0", "D00"):
        with pytest.raises(ValueError, match="Group order must be positive"):
            Rotation.create_group(name)
    for axis in ("A", "XY", "", 0, None, True):
        with pytest.raises(ValueError, match="`axis` must be one of x, y, z, X, Y, Z"):
            Rotation.create_group("C2", axis)
    assert len(Rotation.create_group("C03")) == 3
