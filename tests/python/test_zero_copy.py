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


def test_large_outputs_reuse_freed_memory_never_live_memory(gpu):
    # Outputs of 1 MiB and more come from quatvk's pool of huge-page blocks (module.cpp
    # OutputPool): a freed result's block serves the next result of similar size, paged in; a
    # live result's block never does.
    q1, q2 = random_quats(200_000), random_quats(200_000)  # 7.2 MB of matrices each
    want1, want2 = quatvk.to_matrix(q1, ctx=gpu).copy(), quatvk.to_matrix(q2, ctx=gpu).copy()
    m1 = quatvk.to_matrix(q1, ctx=gpu)
    assert m1.dtype == np.float32 and m1.flags.c_contiguous and m1.flags.writeable and m1.shape == (200_000, 3, 3)
    m2 = quatvk.to_matrix(q2, ctx=gpu)
    assert m1.ctypes.data != m2.ctypes.data
    assert np.array_equal(m1, want1) and np.array_equal(m2, want2)
    at1 = m1.ctypes.data
    del m1
    m3 = quatvk.to_matrix(q2, ctx=gpu)  # may take m1's freed block
    assert m3.ctypes.data != m2.ctypes.data
    assert np.array_equal(m3, want2) and np.array_equal(m2, want2)
    m3[:] = 0  # writing one result leaves the others alone
    assert np.array_equal(m2, want2)
    views = [quatvk.slerp(q1, q2, 0.25, ctx=gpu)[::2] for _ in range(3)]  # a view keeps its block alive
    assert len({v.ctypes.data for v in views}) == 3
    for v in views:
        assert np.array_equal(v, views[0])
    del at1


def test_value_checks_name_the_first_bad_element_in_any_block(gpu):
    # The checks fold a "bad" bit over blocks of 1024 items before naming the element: a bad item
    # in a later block, the last item, -0.0 zeros and the largest finite floats.
    q = random_quats(5000)
    for i in (1023, 1024, 3000, 4999):
        bad = q.copy()
        bad[i] = [-0.0, 0.0, -0.0, 0.0]
        with pytest.raises(ValueError, match=rf"q\[{i}\] = \(-0, 0, -0, 0\)"):
            quatvk.to_matrix(bad, ctx=gpu)
        bad = q.copy()
        bad[i, 2] = np.inf
        with pytest.raises(ValueError, match=rf"q\[{i}\] = .*inf"):
            quatvk.normalize(bad, ctx=gpu)
    two = q.copy()
    two[[2500, 4000], 0] = np.nan
    with pytest.raises(ValueError, match=r"q\[2500\]"):
        quatvk.to_matrix(two, ctx=gpu)
    big = q.copy()
    big[4321] = [3.4e38, 0, 0, 0]  # finite: its double norm does not overflow
    assert np.isfinite(quatvk.to_matrix(big, ctx=gpu)).all()
    pts = np.ones((3000, 3), np.float32)
    pts[2049, 1] = np.nan
    with pytest.raises(ValueError, match=r"points\[2049\] = .*NaN or infinity"):
        quatvk.rotate(q[:3000], pts, ctx=gpu)


def test_value_checks_of_large_inputs_split_over_threads_still_name_the_first(gpu):
    # From 2^19 items the checks run on several threads (one contiguous range each): the error
    # names the first bad element overall, wherever the ranges are cut.
    q = random_quats(600_000)
    for bad in ([599_999], [450_000, 599_999], [70, 450_000], [299_999, 300_000]):
        b = q.copy()
        b[bad, 3] = np.nan
        with pytest.raises(ValueError, match=rf"q\[{bad[0]}\] = "):
            quatvk.inverse(b, ctx=gpu)


def test_auto_context_runs_small_element_wise_calls_on_the_host():
    auto = quatvk.Context("auto")
    assert auto.policy == "auto" and auto.last_path == "none"
    q = random_quats(10)
    m = quatvk.to_matrix(q, ctx=auto)
    # lavapipe is a CPU device: the built-in crossover keeps element-wise calls on the host
    assert auto.last_path == ("host" if auto.device["type"] == "cpu" else auto.last_path)
    assert np.array_equal(m, quatvk.to_matrix(q, ctx=quatvk.Context("cpu")))  # bitwise the CPU reference
    quatvk.slerp(q, q, 0.5, ctx=auto)
    assert auto.last_path == "device"
    dev = quatvk.Context()
    quatvk.to_matrix(q, ctx=dev)
    assert dev.policy == "device" and dev.last_path == "device"
    assert quatvk.Context("cpu").last_path == "cpu"


@pytest.mark.parametrize("name", ["to_matrix", "from_rotvec", "from_matrix"])
def test_large_float64_inputs_cast_on_the_cores_as_numpy_casts(name):
    # float64 arrays of 2^18 numbers and more are cast to float32 by the binding on the host's cores:
    # the same values as numpy's astype(float32), so the same results bit for bit; values beyond
    # float32's range become +-inf there, as in numpy's cast, and are refused naming the row.
    rng = np.random.default_rng(7)
    if name == "to_matrix":
        arg, call = rng.normal(size=(1 << 16, 4)), quatvk.to_matrix  # exactly 2^18 numbers
    elif name == "from_rotvec":
        arg = rng.normal(size=(100_003, 3)) * np.exp(rng.uniform(-30, 30, size=(100_003, 1)))
        call = quatvk.from_rotvec
    else:
        arg = quatvk.to_matrix(rng.normal(size=(40_001, 4)).astype(np.float32)).astype(np.float64)
        arg += rng.normal(scale=1e-3, size=arg.shape)
        call = lambda m: quatvk.from_matrix(m, any_matrix=True)  # noqa: E731
    got = call(arg)
    assert quatvk._quatvk._debug_last_call()["converted"] == 1
    want = call(arg.astype(np.float32))
    assert quatvk._quatvk._debug_last_call()["converted"] == 0
    np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))
    for bad in (-1e300, np.nan, np.inf):  # the cast sees them: the value check names the row
        big = arg.copy()
        big[7].flat[1] = bad
        with pytest.raises(ValueError, match=r"\[7\]"):
            call(big)
