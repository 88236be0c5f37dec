"""Zero copy shown, not assumed: the address of a float32 C-contiguous input is the one handed to
the library (a debug hook in the binding records every data pointer of the last call); other
inputs are converted once and give the same result as their float32 cast."""
import numpy as np
import pytest

import quatvk
from qdata import random_quats


def last():
    return quatvk._quatvk._debug_last_call()


@pytest.mark.parametrize("device", [None, "cpu"])
def test_float32_inputs_reach_the_library_in_place(device):
    ctx = quatvk.Context(device) if device else None
    q = random_quats(100000)  # 1.6 MB: also large enough for the device's host-memory import
    p = np.random.default_rng(1).normal(size=(100000, 3)).astype(np.float32)
    t = np.linspace(0, 1, 100000, dtype=np.float32)
    w = np.ones(100000, np.float32)
    calls = [
        (lambda: quatvk.to_matrix(q, ctx=ctx), [q]),
        (lambda: quatvk.normalize(q, ctx=ctx), [q]),
        (lambda: quatvk.rotate(q, p, ctx=ctx), [q, p]),
        (lambda: quatvk.slerp(q, q[::-1].copy(), t, ctx=ctx), [q, None, t]),
        (lambda: quatvk.from_rotvec(p, ctx=ctx), [p]),
        (lambda: quatvk.to_euler(q, "ZYX", ctx=ctx), [q]),
        (lambda: quatvk.align(p, p, w, ctx=ctx), [p, p, w]),
        (lambda: quatvk.mean_groups(q, [0, 50000, 100000], w, ctx=ctx), [q, w]),
    ]
    for call, arrays in calls:
        call()
        rec = last()
        assert rec["converted"] == 0
        for a, ptr in zip(arrays, rec["pointers"]):
            if a is not None:
                assert ptr == a.ctypes.data
    # a C-contiguous slice starting inside a larger array is used in place too
    quatvk.to_matrix(q[10:20000], ctx=ctx)
    assert last()["pointers"] == [q[10:].ctypes.data] and last()["converted"] == 0


def test_other_inputs_are_converted_once_with_the_same_result(gpu):
    q32 = random_quats(5000)
    q64 = q32.astype(np.float64)
    a = quatvk.to_matrix(q64, ctx=gpu)
    rec = last()
    assert rec["converted"] == 1 and rec["pointers"][0] != q64.ctypes.data
    assert np.array_equal(a, quatvk.to_matrix(q32, ctx=gpu))
    # float64 that is not exactly a float32: the result is that of its float32 cast
    x = np.random.default_rng(2).normal(size=(5000, 4))
    assert np.array_equal(quatvk.to_rotvec(x, ctx=gpu), quatvk.to_rotvec(x.astype(np.float32), ctx=gpu))
    # non-contiguous (every other row), Fortran order, lists
    nc = q32[::2]
    assert np.array_equal(quatvk.normalize(nc, ctx=gpu), quatvk.normalize(np.ascontiguousarray(nc), ctx=gpu))
    assert last()["converted"] == 0
    quatvk.normalize(nc, ctx=gpu)
    assert last()["converted"] == 1
    f = np.asfortranarray(q32)
    assert np.array_equal(quatvk.to_matrix(f, ctx=gpu), quatvk.to_matrix(q32, ctx=gpu))
    assert np.array_equal(quatvk.to_matrix(q32[:3].tolist(), ctx=gpu), quatvk.to_matrix(q32[:3], ctx=gpu))
    # misaligned float32 data (offset by one byte inside a byte buffer) is copied, not misread
    buf = np.zeros(4 * 4 * 100 + 1, np.uint8)
    mis = buf[1:].view(np.float32).reshape(100, 4)
    mis[:] = q32[:100]
    assert not mis.flags.aligned
    got = quatvk.to_matrix(mis, ctx=gpu)
    assert last()["converted"] == 1
    assert np.array_equal(got, quatvk.to_matrix(q32[:100], ctx=gpu))


def test_outputs_are_fresh_float32_arrays(gpu):
    q = random_quats(100)
    m1, m2 = quatvk.to_matrix(q, ctx=gpu), quatvk.to_matrix(q, ctx=gpu)
    assert m1.dtype == np.float32 and m1.flags.c_contiguous and m1.flags.writeable and m1.flags.owndata
    assert m1.ctypes.data != m2.ctypes.data
    ro = q.copy()
    ro.flags.writeable = False  # read-only inputs are fine (the library only reads them)
    assert np.array_equal(quatvk.to_matrix(ro, ctx=gpu), m1)
