"""Bad input raises the documented exception (ValueError with the library's message naming the
element; TypeError for a wrong ctx), and 10^4 bad calls leave resident memory stable."""
import numpy as np
import pytest

import quatvk
from qdata import random_quats

Q = random_quats(50)
P = np.ones((50, 3), np.float32)


def with_nan(a, index):
    a = a.copy()
    a.reshape(len(a), -1)[index, 0] = np.nan
    return a


def zero_at(a, index):
    a = a.copy()
    a[index] = 0
    return a


REFLECT = np.tile(np.diag([1, 1, -1]).astype(np.float32), (4, 1, 1))
NOT_ROT = np.tile((2 * np.eye(3)).astype(np.float32), (4, 1, 1))
OFF = np.array([0, 20, 50])

CASES = [
    # (call, message fragment)
    (lambda: quatvk.to_matrix(np.ones((5, 3), np.float32)), r"q must have shape \(4,\) or \(N, 4\), got \(5, 3\)"),
    (lambda: quatvk.to_matrix(np.ones((2, 2, 4), np.float32)), "q must have shape"),
    (lambda: quatvk.to_matrix(with_nan(Q, 7)), r"to_matrix: q\[7\] = \(nan"),
    (lambda: quatvk.normalize(zero_at(Q, 3)), r"normalize: q\[3\] = \(0, 0, 0, 0\): quaternion .* zero"),
    (lambda: quatvk.inverse(np.zeros(4, np.float32)), "zero or non-finite norm"),
    (lambda: quatvk.to_rotvec(np.array([np.inf, 0, 0, 1])), "non-finite"),
    (lambda: quatvk.to_euler(zero_at(Q, 1), "xyz"), r"q\[1\]"),
    (lambda: quatvk.to_euler(Q, "xyq"), "xyq"),
    (lambda: quatvk.from_euler(P, "XYx"), "XYx"),
    (lambda: quatvk.from_euler(with_nan(P, 4), "xyz"), r"angles\[4\].*NaN"),
    (lambda: quatvk.from_rotvec(with_nan(P, 0)), r"rotvec\[0\]"),
    (lambda: quatvk.from_rotvec(np.ones((3, 4), np.float32)), "rotvec must have shape"),
    (lambda: quatvk.from_matrix(REFLECT), r"matrix\[0\] has determinant -1"),
    (lambda: quatvk.from_matrix(NOT_ROT), r"matrix\[0\] is not a rotation"),
    (lambda: quatvk.from_matrix(np.ones((4, 3), np.float32)), "matrix must have shape"),
    (lambda: quatvk.from_axis_angle(np.ones((3, 3), np.float32)), "axis_angle must have shape"),
    (lambda: quatvk.from_axis_angle(P, np.ones(7, np.float32)), "cannot broadcast"),
    (lambda: quatvk.multiply(Q, Q[:7]), "cannot broadcast a .50. b .7."),
    (lambda: quatvk.multiply(Q, zero_at(Q, 49)), r"b\[49\]"),
    (lambda: quatvk.rotate(Q[:3], P), "cannot broadcast"),
    (lambda: quatvk.rotate(Q, with_nan(P, 2)), r"points\[2\]"),
    (lambda: quatvk.slerp(Q, Q, np.ones(3, np.float32)), "cannot broadcast"),
    (lambda: quatvk.slerp(Q, Q, np.nan), "t = nan"),
    (lambda: quatvk.nlerp(zero_at(Q, 0), Q, 0.5), r"q0\[0\]"),
    (lambda: quatvk.to_matrix("abc"), "not a numeric array"),
    (lambda: quatvk.to_matrix([[1, 2, 3, "x"]]), "not a numeric array"),
    (lambda: quatvk.to_matrix(np.array([[0, 0, 0, 1 + 1j]])), r"to_matrix: q is complex \(dtype complex128\)"),
    (lambda: quatvk.slerp(Q, Q, np.complex64(0.5j) * np.ones(50)), "t is complex"),
    (lambda: quatvk.align(P.astype(np.complex64), P), "src is complex"),
    (lambda: quatvk.align(P, P[:10]), "src has 50 points and dst 10"),
    (lambda: quatvk.align(P, with_nan(P, 5)), r"dst\[5\]"),
    (lambda: quatvk.align(P, P, -np.ones(50, np.float32)), r"weights\[0\] = -1"),
    (lambda: quatvk.align(P, P, np.ones(3, np.float32)), "weights must have shape"),
    (lambda: quatvk.align_groups(P, P, [0, 60]), "offsets"),
    (lambda: quatvk.align_groups(P, P, [0, 30, 20, 50]), r"offsets\[2\] = 20"),
    (lambda: quatvk.align_groups(P, P, [1, 50]), r"offsets\[0\] = 1"),
    (lambda: quatvk.align_groups(P, P, [0.0, 50.0]), "must be integers"),
    (lambda: quatvk.mean(Q[0]), r"q must have shape \(N, 4\)"),
    (lambda: quatvk.mean(zero_at(Q, 9)), r"mean: q\[9\]"),
    (lambda: quatvk.mean_groups(Q, [0, 10]), "offsets ends at 10, expected 50"),
    (lambda: quatvk.mean_groups(Q, OFF, np.full(50, np.inf, np.float32)), "weights"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [2.0]), "track 0"),
    (lambda: quatvk.sample_tracks([0, 2], [1.0, 0.0], Q[:2], [0, 1], [0.5]), "track 0"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:3], [0, 1], [0.5]), "keys has 3 rows"),
    (lambda: quatvk.sample_tracks([0, 1, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5]), "tracks"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [np.nan], clamp=True), "track 0"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5], interp="cubic"), "'cubicspline'"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5], extrapolate="wrap"), "'extend'"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5], True, extrapolate="error"), "contradicts"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5], interp="cubicspline"), "in_tangents"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [0.5], interp="cubicspline",
                                  in_tangents=Q[:2], out_tangents=Q[:3]), "keys' shape"),
    (lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [2.0], interp="step"), "track 0"),
    (lambda: quatvk.fit_rotation_splines([0, 1, 2], [0.0, 1.0], Q[:2]), "track 0 has one key"),
    (lambda: quatvk.fit_rotation_splines([0, 2], [0.0, 0.0], Q[:2]), "track 0"),
    (lambda: quatvk.fit_rotation_splines([0, 2], [0.0, 1.0], zero_at(Q, 1)[:2]), r"keys\[1\]"),
    (lambda: quatvk.sample_rotation_splines(quatvk.fit_rotation_splines([0, 2], [0.0, 1.0], Q[:2]), [0, 1], [2.0]),
     "time 2"),
    (lambda: quatvk.RotationSpline([0.0, 1.0], quatvk.Rotation.from_quat(Q[:2]))([0.5], order=3), "order"),
]


@pytest.mark.parametrize("case", range(len(CASES)))
@pytest.mark.parametrize("device", [None, "cpu"])
def test_bad_input_raises_value_error(case, device):
    call, pattern = CASES[case]
    ctx = quatvk.Context(device) if device else None
    with pytest.raises(ValueError, match=pattern):
        if ctx is None:
            call()
        else:  # the same call on the CPU reference: rebind the default by a keyword
            import functools
            orig = {}
            for name in dir(quatvk):
                f = getattr(quatvk, name)
                if callable(f) and getattr(f, "__module__", "") == "quatvk._quatvk" and not isinstance(f, type):
                    orig[name] = f
                    setattr(quatvk, name, functools.partial(f, ctx=ctx))
            try:
                call()
            finally:
                for name, f in orig.items():
                    setattr(quatvk, name, f)


def test_wrong_ctx_type():
    with pytest.raises(TypeError):
        quatvk.to_matrix(Q, ctx="cpu")
    with pytest.raises(TypeError):
        quatvk.to_matrix(Q, None)  # ctx is keyword-only


def test_no_device_error_is_vulkan_error():
    with pytest.raises(quatvk.VulkanError, match="no Vulkan device matches"):
        quatvk.Context("definitely-not-a-device")


def rss_kib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def test_bad_calls_do_not_leak():
    big = with_nan(random_quats(4000), 3999)  # each call allocates a 144 KB output before it fails
    mats = np.tile(np.diag([1, 1, -1]).astype(np.float32), (1000, 1, 1))
    calls = [
        lambda: quatvk.to_matrix(big),
        lambda: quatvk.from_matrix(mats),
        lambda: quatvk.slerp(big, big, 0.5),
        lambda: quatvk.align(big[:, :3], big[:, :3]),
        lambda: quatvk.to_euler(big.astype(np.float64), "zyx"),
        lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [2.0]),
        lambda: quatvk.sample_tracks([0, 2], [0.0, 1.0], Q[:2], [0, 1], [2.0], interp="cubicspline",
                                     in_tangents=Q[:2], out_tangents=Q[:2]),
        lambda: quatvk.fit_rotation_splines([0, 1, 2], [0.0, 1.0], Q[:2]),
        lambda: quatvk.multiply(Q, Q[:3]),
    ]

    def run(n):
        for i in range(n):
            try:
                calls[i % len(calls)]()
            except ValueError:
                pass
            else:
                raise AssertionError("no error")

    run(2000)  # warm up: allocator pools, kernels, caches
    before = rss_kib()
    run(10000)
    grown = rss_kib() - before
    assert grown < 8 * 1024, f"resident memory grew by {grown} KiB over 10^4 bad calls"


def test_messages_name_function_and_argument(gpu):
    # An Euler sequence error names the function and `seq`; axis and angle given apart are named
    # as the pair; a non-bool clamp is a TypeError (it was pybind11's RuntimeError of a failed cast).
    with pytest.raises(ValueError, match=r'^to_euler: seq: invalid Euler sequence "xyy"'):
        quatvk.to_euler([0, 0, 0, 1], "xyy", ctx=gpu)
    with pytest.raises(ValueError, match=r'^from_euler: seq: invalid Euler sequence "abc"'):
        quatvk.from_euler([0, 0, 0], "abc", ctx=gpu)
    with pytest.raises(ValueError, match=r"^from_axis_angle: \(axis, angle\)\[1\] = \(0, 1, 0, nan\)"):
        quatvk.from_axis_angle([[1, 0, 0], [0, 1, 0]], [0.5, np.nan], ctx=gpu)
    keys = np.array([[0, 0, 0, 1], [0, 0, 1, 0]], np.float32)
    with pytest.raises(TypeError, match="clamp must be a bool or None, not str"):
        quatvk.sample_tracks([0, 2], [0.0, 1.0], keys, [0, 1], [0.5], clamp="yes", ctx=gpu)
    assert np.array_equal(quatvk.sample_tracks([0, 2], [0.0, 1.0], keys, [0, 1], [5.0], clamp=np.True_, ctx=gpu), keys[1:])
