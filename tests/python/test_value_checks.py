"""slerp / nlerp value checks with the device kernels' input flag (python/src/ops.cpp `interp`).

On a device context the binding skips its scan of q0, q1, t when the kernel reports every input
usable (Context::lastInputFlag), and runs the same checks after the call otherwise. Bad input must
raise the same ValueError, naming the same element, as the CPU reference context (which still
checks before the call) and as before the change; tiny and huge finite quaternions still work.
"""
import numpy as np
import pytest

import quatvk
from qdata import random_quats

N = 4099  # not a multiple of 4 (the last t travels in the push constants) nor of 256


def last_checks():
    return quatvk._quatvk._debug_last_call()["value_checks"]


def inputs(n=N, seed=0):
    rng = np.random.default_rng(seed)
    return random_quats(n, seed), random_quats(n, seed + 1), rng.uniform(size=n).astype(np.float32)


BAD_QUATS = {
    "nan": [np.nan, 0, 0, 1],
    "inf": [0, 0, 0, np.inf],
    "-inf": [0, -np.inf, 0, 0.5],
    "zero": [0, 0, 0, 0],
    "signed zero": [-0.0, 0, -0.0, -0.0],
}
BAD_T = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf}


def message(fn, *args, ctx):
    with pytest.raises(ValueError) as e:
        getattr(quatvk, fn)(*args, ctx=ctx)
    return str(e.value)


@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
@pytest.mark.parametrize("arg", ["q0", "q1"])
@pytest.mark.parametrize("kind", list(BAD_QUATS))
@pytest.mark.parametrize("index", [0, 1234, N - 1])
def test_bad_quaternion_names_the_same_element(fn, arg, kind, index, cpu):
    q0, q1, t = inputs()
    (q0 if arg == "q0" else q1)[index] = BAD_QUATS[kind]
    got = message(fn, q0, q1, t, ctx=None)
    assert last_checks() == "after"
    assert got.startswith(f"{fn}: {arg}[{index}] = (")
    assert "zero or non-finite norm" in got
    assert got == message(fn, q0, q1, t, ctx=cpu)
    assert last_checks() == "before"


@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
@pytest.mark.parametrize("kind", list(BAD_T))
@pytest.mark.parametrize("index", [0, 2000, N - 1])
def test_bad_t_names_the_same_element(fn, kind, index, cpu):
    q0, q1, t = inputs()
    t[index] = BAD_T[kind]
    got = message(fn, q0, q1, t, ctx=None)
    assert got.startswith(f"{fn}: t[{index}] = ") and got.endswith("NaN or infinity")
    assert got == message(fn, q0, q1, t, ctx=cpu)


@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
def test_first_bad_argument_and_index_win_as_before(fn, cpu):
    # Several bad elements: q0 is checked before q1 and t, and the first bad index is named.
    q0, q1, t = inputs()
    q0[3000] = [0, 0, 0, 0]
    q0[2999] = [np.nan, 0, 0, 0]
    q1[10] = [0, 0, 0, 0]
    t[5] = np.nan
    for ctx in (None, cpu):
        assert message(fn, q0, q1, t, ctx=ctx).startswith(f"{fn}: q0[2999] = (nan")
    q0[2999] = q0[3000] = [0, 0, 0, 1]
    for ctx in (None, cpu):
        assert message(fn, q0, q1, t, ctx=ctx).startswith(f"{fn}: q1[10] = (0, 0, 0, 0)")


@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
def test_broadcast_and_unbatched_bad_inputs(fn, cpu):
    q0, q1, t = inputs(1000)
    cases = [
        ((np.array([0, 0, 0, 0], np.float32), q1, t), f"{fn}: q0 = (0, 0, 0, 0)"),
        ((q0, np.array([np.nan, 0, 0, 1], np.float32), 0.5), f"{fn}: q1 = (nan"),
        ((q0, q1, np.float32(np.inf)), f"{fn}: t = inf"),
        ((q0[0], q1[0], np.nan), f"{fn}: t = nan"),
        ((q0[:1], q1, np.float32(0.25)), None),  # good: a (1, 4) q0 for all pairs
    ]
    for args, start in cases:
        if start is None:
            for ctx in (None, cpu):
                getattr(quatvk, fn)(*args, ctx=ctx)
            continue
        got = message(fn, *args, ctx=None)
        assert got.startswith(start), got
        assert got == message(fn, *args, ctx=cpu)


def test_float64_and_strided_inputs_are_checked_too(cpu):
    q0, q1, t = inputs()
    q64 = q0.astype(np.float64)
    q64[77] = [0, 0, 0, 0]
    assert message("slerp", q64, q1, t, ctx=None).startswith("slerp: q0[77] = (0, 0, 0, 0)")
    wide = np.zeros((N, 8), np.float32)
    wide[:, ::2] = q1
    wide[500, ::2] = [0, np.inf, 0, 0]
    assert message("nlerp", q0, wide[:, ::2], t, ctx=None).startswith("nlerp: q1[500] = (0, inf")


def test_good_input_skips_the_scan_only_on_the_device(gpu, cpu):
    q0, q1, t = inputs()
    r = quatvk.slerp(q0, q1, t)
    assert last_checks() == "skipped"  # the kernel saw every input usable
    r2 = quatvk.nlerp(q0, q1, 0.5, ctx=gpu)
    assert last_checks() == "skipped"
    assert gpu.last_input_flag == "clean"
    bad = q1.copy()
    bad[7] = 0
    with pytest.raises(ValueError, match=r"q1\[7\]"):
        quatvk.nlerp(q0, bad, 0.5, ctx=gpu)
    assert gpu.last_input_flag == "flagged"
    quatvk.to_matrix(q0, ctx=gpu)
    assert gpu.last_input_flag == "not_reported"
    assert cpu.last_input_flag == "not_reported"
    ref = quatvk.slerp(q0, q1, t, ctx=cpu)
    assert last_checks() == "before"
    assert np.abs(r - ref).max() < 1e-5
    assert np.abs(r2 - quatvk.nlerp(q0, q1, 0.5, ctx=cpu)).max() < 1e-5
    # A time outside +-kSlerpMaxT: the library's own error, after the binding's checks pass.
    t2 = t.copy()
    t2[9] = 1e9
    for ctx in (None, cpu):
        with pytest.raises(ValueError, match=r"t\[9\] = 1000000000.* is not a finite time within"):
            quatvk.slerp(q0, q1, t2, ctx=ctx)


@pytest.mark.parametrize("fn", ["slerp", "nlerp"])
def test_tiny_and_huge_quaternions_behave_as_before(fn, cpu, tol):
    q0, q1, t = random_quats(2000, 5, unit=True), random_quats(2000, 6, unit=True), inputs(2000)[2]
    for scale in (1e-30, 1e-38, 1e30, 1e38):
        a = (q0 * np.float32(scale)).astype(np.float32)
        b = (q1 * np.float32(scale)).astype(np.float32)
        got = getattr(quatvk, fn)(a, b, t)
        # 1e-38: some components are subnormal, which a device's texel loads may flush to zero
        # (a false alarm: the checks then run after the call and pass); lavapipe reads the bits.
        assert last_checks() == "skipped" or (scale == 1e-38 and last_checks() == "after")
        ref = getattr(quatvk, fn)(a, b, t, ctx=cpu)
        assert np.isfinite(got).all()
        assert np.abs(got - ref).max() < 10 * tol["kSlerpTol"]
    # Subnormal components (the double norm is not zero): accepted as before, on both contexts.
    sub = np.zeros((8, 4), np.float32)
    sub[:, 3] = np.float32(1e-45)
    sub[1::2, 0] = np.float32(-3e-42)
    for ctx in (None, cpu):
        out = getattr(quatvk, fn)(sub, q1[:8], np.float32(0.5), ctx=ctx)
        assert out.shape == (8, 4)
        assert last_checks() in ("skipped", "after", "before")  # no ValueError either way
