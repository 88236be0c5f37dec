"""Rigid-motion tracks from Python: sample_rigid_tracks (rotation channel as sample_tracks, translation
channel linear / step / glTF cubicspline) against closed forms on the GPU and on Context("cpu"), and bad
input (the GPU against the double reference on ragged tracks: tests/rigid_tracks_test.cpp)."""
import numpy as np
import pytest

import quatvk


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def hermite(v0, b0, v1, a1, d, u):
    """glTF 2.0's CUBICSPLINE (Appendix C) on each component."""
    u2, u3 = u * u, u * u * u
    return (2 * u3 - 3 * u2 + 1) * v0 + d * (u3 - 2 * u2 + u) * b0 + (-2 * u3 + 3 * u2) * v1 + d * (u3 - u2) * a1


def two_tracks():
    """Track 0: rotation keys at 0, 2 (about z, 0 and 90 degrees), translation keys at 0, 1, 3 (own times);
    track 1: one key in each channel. Times offset by 600 s."""
    keys = np.array([[0, 0, 0, 1], [0, 0, np.sqrt(0.5), np.sqrt(0.5)], [1, 0, 0, 0]], np.float32)
    kt = 600 + np.array([0.0, 2.0, 5.0])
    ko = np.array([0, 2, 3])
    tv = np.array([[1, 2, 3], [3, -2, 5], [-1, 0, 1], [9, 8, 7]], np.float32)
    tin = np.array([[0.5, 0, -1], [1, 1, 0], [-2, 0.5, 0], [0, 0, 0]], np.float32)
    tout = np.array([[0, 1, 2], [-1, 0.25, 1], [0.5, 0.5, 0.5], [0, 0, 0]], np.float32)
    tt = 600 + np.array([0.0, 1.0, 3.0, 4.0])
    to = np.array([0, 3, 4])
    qt = 600 + np.array([0.25, 1.0, 2.5, 3.0, 1e6])
    qo = np.array([0, 4, 5])
    return keys, kt, ko, tv, tin, tout, tt, to, qt, qo


def test_translation_modes_against_closed_forms(ctx):
    keys, kt, ko, tv, tin, tout, tt, to, qt, qo = two_tracks()
    lin = quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, qo, qt, extrapolate="clamp", ctx=ctx)
    assert lin.shape == (5, 7) and lin.dtype == np.float32
    want = np.array([[1.5, 1, 3.5], [3, -2, 5], [0, -0.5, 2], [-1, 0, 1], [9, 8, 7]])
    np.testing.assert_allclose(lin[:, 4:], want, atol=2e-6)
    rot = quatvk.sample_tracks(ko, kt, keys, qo, qt, extrapolate="clamp", ctx=ctx)
    assert np.array_equal(lin[:, :4], rot)  # the rotation channel is sample_tracks' result
    step = quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, qo, qt, translation_interp="step",
                                      extrapolate="clamp", ctx=ctx)
    np.testing.assert_array_equal(step[:, 4:], tv[[0, 1, 1, 2, 3]])
    cub = quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, qo, qt, translation_interp="cubicspline",
                                     translation_in_tangents=tin, translation_out_tangents=tout,
                                     extrapolate="clamp", ctx=ctx)
    v, a, b = tv.astype(np.float64), tin.astype(np.float64), tout.astype(np.float64)
    exp = np.array([hermite(v[0], b[0], v[1], a[1], 1, 0.25), v[1], hermite(v[1], b[1], v[2], a[2], 2, 0.75),
                    v[2], v[3]])
    np.testing.assert_allclose(cub[:, 4:], exp, atol=1e-5)
    # extend: the end interval's line (u = 1.5 of the last interval at 604 s).
    ext = quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, np.array([0, 1, 1]), np.array([604.0]),
                                     extrapolate="extend", ctx=ctx)
    np.testing.assert_allclose(ext[0, 4:], v[1] + 1.5 * (v[2] - v[1]), atol=1e-5)


def test_bad_input(ctx):
    keys, kt, ko, tv, tin, tout, tt, to, qt, qo = two_tracks()
    wide = kt.copy()
    wide[:2] = [590, 610]  # 604.5 s: inside track 0's rotation keys, after its translation keys
    with pytest.raises(ValueError, match="translation channel.*track 0"):
        quatvk.sample_rigid_tracks(ko, wide, keys, to, tt, tv, np.array([0, 1, 1]), np.array([604.5]), ctx=ctx)
    with pytest.raises(ValueError, match="rotation channel"):
        quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, np.array([0, 1, 1]), np.array([604.5]), ctx=ctx)
    with pytest.raises(ValueError, match="translation_in_tangents"):
        quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, qo, qt, translation_interp="cubicspline", ctx=ctx)
    with pytest.raises(ValueError, match="translation_interp"):
        quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv, qo, qt, translation_interp="slerp", ctx=ctx)
    with pytest.raises(ValueError, match="tracks"):
        quatvk.sample_rigid_tracks(ko, kt, keys, np.array([0, 4]), tt, tv, qo, qt, ctx=ctx)
    with pytest.raises(ValueError, match="translations"):
        quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, tv[:, :2], qo, qt, ctx=ctx)
    bad = tv.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError):
        quatvk.sample_rigid_tracks(ko, kt, keys, to, tt, bad, qo, qt, extrapolate="clamp", ctx=ctx)
