"""quatvk.Rotation against scipy 1.10 where scipy's own tests found differences: item assignment,
len and bool, Slerp of one rotation, align_vectors' rmsd, sensitivity and messages, from_matrix of
any matrix (and quatvk.from_matrix's two modes), as_mrp. On the default device and Context("cpu")."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as SR

import quatvk
from quatvk import Rotation, Slerp
from qdata import quat_err


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def test_setitem_int_slice_and_index_arrays(ctx):
    rng = np.random.RandomState(3)
    q = rng.normal(size=(8, 4))
    r = Rotation.from_quat(q, ctx=ctx)
    s = SR.from_quat(q)
    view = r[2:5]  # shares nothing with r after assignments to r
    before = view.as_quat()
    v = rng.normal(size=(3, 4))
    for index, value in [(1, v[0]), (slice(2, 5), v), (np.array([0, 7]), v[:2]),
                         (np.array([True] + [False] * 6 + [True]), v[1:3]), (-1, v[2])]:
        r[index] = Rotation.from_quat(value, ctx=ctx)
        s[index] = SR.from_quat(value)
        assert quat_err(r.as_quat(), s.as_quat()) <= 2e-7
    assert np.array_equal(view.as_quat(), before)
    assert len(r) == 8 and not r.single
    with pytest.raises(TypeError, match="value must be a Rotation object"):
        r[0] = q[0]
    with pytest.raises(TypeError, match="Single rotation is not subscriptable"):
        one = Rotation.identity(ctx=ctx)
        one[0] = Rotation.identity()
    with pytest.raises(IndexError):
        r[8] = Rotation.identity()


def test_setitem_keeps_a_slerp_made_before():
    r = Rotation.from_quat([[0, 0, 0, 1], [0, 0, 1, 1]])
    sl = Slerp([0, 1], r)
    before = sl([0.5]).as_quat()
    r[1] = Rotation.from_quat([1, 0, 0, 1])
    assert np.array_equal(sl([0.5]).as_quat(), before)


def test_len_bool_and_slerp_of_one_rotation():
    assert len(Rotation(np.empty((0, 4)))) == 0 and bool(Rotation(np.empty((0, 4))))
    with pytest.raises(TypeError, match=r"^Single rotation has no len\(\)\.$"):
        len(Rotation([0, 0, 0, 1]))
    assert bool(Rotation([0, 0, 0, 1]))
    for r in (Rotation.from_quat([1, 2, 3, 4]), Rotation.from_quat([[1, 2, 3, 4]])):
        with pytest.raises(ValueError, match=r"^`rotations` must be a sequence of rotations\.$"):
            Slerp([1], r)


@pytest.mark.parametrize("n", [2, 5, 40])
def test_align_vectors_rmsd_and_sensitivity_as_scipy(ctx, n):
    rng = np.random.RandomState(n)
    b = rng.normal(size=(n, 3))
    a = SR.random(random_state=rng).apply(b) + 0.05 * rng.normal(size=(n, 3))
    for w in (None, rng.uniform(0.1, 3, size=n)):
        est, rmsd, sens = Rotation.align_vectors(a, b, w, True, ctx=ctx)
        ref, rmsd_ref, sens_ref = SR.align_vectors(a, b, w, True)
        assert quat_err(est.as_quat(), ref.as_quat()) <= 2e-6
        assert rmsd == pytest.approx(rmsd_ref, rel=1e-5)
        assert sens.shape == (3, 3) and sens.dtype == np.float64
        np.testing.assert_allclose(sens, sens_ref, rtol=1e-9, atol=1e-12)
        est2, rmsd2 = Rotation.align_vectors(a, b, w, ctx=ctx)
        assert rmsd2 == rmsd


def test_align_vectors_weight_messages():
    for weights, msg in [([[1]], "Expected `weights` to be 1 dimensional, got shape (1, 1)."),
                         ([1, 2], "Expected `weights` to have number of values equal to number of input vectors, "
                                  "got 2 values and 1 vectors."),
                         ([-1], "`weights` may not contain negative values")]:
        with pytest.raises(ValueError) as e:
            Rotation.align_vectors([[1, 2, 3]], [[1, 2, 3]], weights=weights)
        assert str(e.value) == msg
    with pytest.raises(ValueError, match=r"^Expected input `b` to have shape \(N, 3\), got \(3,\)\.$"):
        Rotation.align_vectors([[1, 2, 3]], [1, 2, 3])


def scipy_cases():
    rng = np.random.RandomState(0)
    return np.concatenate([
        rng.random_sample((200, 3, 3)),                 # no rotation at all
        rng.randint(-2, 3, size=(300, 3, 3)).astype(float),  # exact ties of diagonal and trace, the zero matrix
        np.zeros((1, 3, 3)), -np.eye(3)[None], np.diag([1.0, 1.0, -1.0])[None],
        SR.random(50, random_state=1).as_matrix() * np.array([1, 1, -1])[:, None],  # reflections
        SR.random(50, random_state=2).as_matrix() * 7.5,
    ])


def test_from_matrix_of_any_matrix_is_scipys(ctx, tol):
    m = scipy_cases().astype(np.float32)  # scipy on the same float32 values
    ref = SR.from_matrix(m.astype(np.float64)).as_quat()
    r = Rotation.from_matrix(m, ctx=ctx)
    assert quat_err(r.as_quat(), ref) <= tol["kQuatTol"]
    assert np.all(r.as_quat()[:, 3] >= 0)
    got = quatvk.from_matrix(m, any_matrix=True, ctx=ctx)
    assert np.array_equal(got, r.as_quat())
    ortho = r.as_matrix()
    assert np.abs(ortho @ ortho.transpose(0, 2, 1) - np.eye(3)).max() <= 4e-6
    with pytest.raises(ValueError, match=r"matrix\[3\].*NaN or infinity"):
        bad = m[:5].copy()
        bad[3, 1, 1] = np.inf
        Rotation.from_matrix(bad, ctx=ctx)


def test_from_matrix_plain_mode_still_refuses_what_is_not_a_rotation(ctx):
    with pytest.raises(ValueError, match=r"matrix\[0\] is not a rotation"):
        quatvk.from_matrix(2 * np.eye(3, dtype=np.float32)[None], ctx=ctx)
    with pytest.raises(ValueError, match=r"matrix has determinant -1"):
        quatvk.from_matrix(np.diag([1.0, 1.0, -1.0]), ctx=ctx)


def test_as_mrp_as_scipy(ctx):
    q = np.random.RandomState(4).normal(size=(100, 4))
    q[:3] = [[1, 0, 0, 0], [0, 0, 0, -1], [0, 0.6, 0, -0.8]]  # 180 degrees, identity with w < 0, w < 0
    r = Rotation.from_quat(q, ctx=ctx)
    mrp = r.as_mrp()
    assert mrp.shape == (100, 3) and mrp.dtype == np.float32  # float32 as the other as_* (kMrpTol)
    np.testing.assert_allclose(mrp, SR.from_quat(q).as_mrp(), atol=2e-6)
    assert np.all(np.linalg.norm(mrp, axis=1) <= 1 + 2e-6)
    assert r[5].as_mrp().shape == (3,)
