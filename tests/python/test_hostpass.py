"""The value scans skipped where the input is a Rotation's own checked quaternions: results bitwise
those of the checked call, and every quaternion the library's functions rejected before (zero, NaN,
infinite; in the first, a later and the last block of the scan) still rejected with the same
ValueError naming the same row, whichever way the Rotation was made from it."""
import copy
import pickle

import numpy as np
import pytest

import quatvk
from quatvk import Rotation, Slerp

BLOCK = 1024  # the value scan's block (python/src/arrays.cpp, kCheckBlock)
N = 3 * BLOCK + 5
BAD_ROWS = [0, BLOCK + 7, N - 1]  # the first row, a later block, the tail
BAD_VALUES = [[0, 0, 0, 0], [0, np.nan, 0, 1], [np.inf, 0, 0, 1]]


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request):
    return request.getfixturevalue(request.param)


def good(n=N, seed=5):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).astype(np.float32)


def message(fn, *args, **kw):
    with pytest.raises(ValueError) as e:
        fn(*args, **kw)
    return str(e.value)


def test_checked_rotations_skip_the_scan_same_bits(ctx):
    r = Rotation.from_quat(good(), ctx=ctx)
    assert r._checked
    q = r.as_quat()
    assert np.array_equal(r.as_mrp(), quatvk.to_mrp(q, scipy_sign=True, ctx=ctx))
    axes = np.eye(3)
    a, g = quatvk.to_davenport(q, axes, "extrinsic", ctx=ctx)
    assert np.array_equal(r.as_davenport(axes, "e"), a)
    m = r.mean()
    assert np.array_equal(m.as_quat(), quatvk.mean(q, ctx=ctx).quat.astype(np.float32))
    left = Rotation.create_group("O", ctx=ctx)
    red = quatvk.reduce_rotations(q, left.as_quat(), np.array([0, 0, 0, 1.0]), ctx=ctx)[0]
    assert np.array_equal(r.reduce(left).as_quat(), red)
    times = np.arange(N, dtype=np.float64)
    t = np.linspace(0, N - 1, 777)
    s = quatvk.sample_tracks(np.array([0, N]), times, q, np.array([0, len(t)]), t, ctx=ctx)
    assert np.array_equal(Slerp(times, r)(t).as_quat(), s)
    # the flag is what skips the scan: a zero quaternion passed with it is not looked at
    quatvk.to_mrp(np.zeros((3, 4), np.float32), _checked=True, ctx=ctx)
    for made in (r[1:], r.inv(), r * r, copy.copy(r), copy.deepcopy(r), Rotation.concatenate([r, r]), r ** 1,
                 Rotation.from_matrix(r.as_matrix()), Rotation.identity(3), r.mean()):
        assert made._checked


@pytest.mark.parametrize("row", BAD_ROWS)
@pytest.mark.parametrize("value", range(len(BAD_VALUES)))
def test_unchecked_rotations_raise_as_before(ctx, row, value):
    q = good()
    q[row] = BAD_VALUES[value]
    want = message(quatvk.to_mrp, q, scipy_sign=True, ctx=ctx)
    assert f"to_mrp: q[{row}] = " in want and "zero or non-finite norm" in want
    raw = Rotation(q, normalize=False, ctx=ctx)
    assert not raw._checked
    fine = Rotation.from_quat(good(), ctx=ctx)
    mixed = Rotation.from_quat(good(), ctx=ctx)
    mixed[:] = raw
    pickled = pickle.loads(pickle.dumps(Rotation.from_quat(good(), ctx=ctx)))
    pickled._quat[row] = BAD_VALUES[value]  # a pickle is never trusted
    for r in (raw, copy.copy(raw), copy.deepcopy(raw), raw[:], raw ** 1, mixed, pickled):
        assert not r._checked
        assert message(r.as_mrp) == want
    cat = Rotation.concatenate([fine, raw])
    assert message(cat.as_mrp) == want.replace(f"q[{row}]", f"q[{N + row}]")
    axes = np.eye(3)
    assert message(raw.as_davenport, axes, "e") == message(quatvk.to_davenport, q, axes, "extrinsic", ctx=ctx)
    assert message(raw.mean) == message(quatvk.mean, q, ctx=ctx)
    ident = np.array([0, 0, 0, 1.0])
    assert message(raw.reduce, fine[:2]) == message(quatvk.reduce_rotations, q, fine[:2].as_quat(), ident, ctx=ctx)
    times = np.arange(N, dtype=np.float64)
    t = np.array([0.5, N - 1.5])
    want_t = message(quatvk.sample_tracks, np.array([0, N]), times, q, np.array([0, 2]), t, ctx=ctx)
    assert f"keys[{row}]" in want_t
    assert message(Slerp(times, raw), t) == want_t


@pytest.mark.parametrize("row", BAD_ROWS)
@pytest.mark.parametrize("bad", [1e9, -7e4, np.nan, -np.inf])
@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
def test_slerp_times_checked_by_the_kernel_raise_as_before(gpu, cpu, row, bad, fn):
    """The range check of t (now reported by the kernel, the host naming the first bad t only then)
    gives the CPU reference's error (whose checks all run first; its op named without cpu::); good
    times give the bits of the host-checked path."""
    f = getattr(quatvk, fn)
    a, b = good(seed=1), good(seed=2)
    t = (np.arange(N) % 101 / 100.0).astype(np.float32)
    t[[3, BLOCK + 1, N - 2]] = [-0.5, 1.75, 4.0]  # extrapolated, in several chunks
    out = f(a, b, t, ctx=gpu)
    each = np.stack([f(a[i], b[i], t[i], ctx=gpu) for i in (3, BLOCK + 1, N - 2, 0, N - 1)])
    # one item each (t broadcast: scanned on the host, as before): the same bits
    assert np.array_equal(out[[3, BLOCK + 1, N - 2, 0, N - 1]], each)
    t[row] = bad
    if row == 0:
        t[2000] = 1e9  # a second bad time: the first is named
    want = message(f, a, b, t, ctx=cpu).replace("quatvk::cpu::", "quatvk::")  # the device's op name
    assert f"t[{row}]" in want
    assert message(f, a, b, t, ctx=gpu) == want
