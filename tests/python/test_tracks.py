"""Keyframe tracks from Python: sample_tracks in every interpolation / extrapolation mode (GPU vs
Context("cpu") and closed forms), rotation splines (fit_rotation_splines, sample_rotation_splines,
quatvk.RotationSpline) vs scipy's RotationSpline, long takes vs scipy's Slerp, and bad input."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R
from scipy.spatial.transform import RotationSpline as ScipySpline
from scipy.spatial.transform import Slerp as ScipySlerp

import quatvk
from quatvk import Rotation, RotationSpline
from qdata import quat_err, random_quats, rot_angle_err, unit64

MODES = ["slerp", "nlerp", "step", "cubicspline"]
F32_KEY = 2 * np.finfo(np.float32).eps  # a unit float32 key after the library's renormalisation


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def sign_consistent(q):
    """Keys with dot(k_i, k_{i+1}) >= 0 (as glTF exporters write cubicspline keys)."""
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i - 1], q[i]) < 0:
            q[i] = -q[i]
    return q


def make_tracks(sizes, seed, n_inside=9, outside=False):
    """CSR tracks of unit float32 keys (sign-consistent, small steps), uneven times, queries inside
    each range (incl. both ends) and, with outside=True, half an end interval beyond each end."""
    rng = np.random.default_rng(seed)
    keys, times, koff, qt, qoff = [], [], [0], [], [0]
    for k in sizes:
        steps = R.from_rotvec(np.cumsum(rng.normal(scale=0.6, size=(k, 3)), axis=0))
        kq = sign_consistent((R.random(random_state=int(rng.integers(1 << 30))) * steps).as_quat())
        kt = np.cumsum(rng.uniform(0.1, 2.0, size=k)) - 1.0
        q = list(rng.uniform(kt[0], kt[-1], size=n_inside)) + [kt[0], kt[-1]] + list(kt)
        if outside and k > 1:
            q += [kt[0] - 0.5 * (kt[1] - kt[0]), kt[-1] + 0.5 * (kt[-1] - kt[-2]), kt[0] - 0.1, kt[-1] + 0.1]
        keys.append(kq.astype(np.float32)), times.append(kt), qt.append(np.array(q))
        koff.append(koff[-1] + k), qoff.append(qoff[-1] + len(q))
    return (np.array(koff), np.concatenate(times), np.concatenate(keys), np.array(qoff), np.concatenate(qt))


def tangents(keys, seed, scale=0.3):
    rng = np.random.default_rng(seed)
    return ((rng.normal(scale=scale, size=keys.shape)).astype(np.float32),
            (rng.normal(scale=scale, size=keys.shape)).astype(np.float32))


def per_query_track(koff, qoff):
    return np.repeat(np.arange(len(koff) - 1), np.diff(qoff))


@pytest.mark.parametrize("interp", MODES)
@pytest.mark.parametrize("extrapolate", ["error", "clamp", "extend"])
def test_modes_gpu_vs_cpu(interp, extrapolate, gpu, cpu, tol):
    koff, kt, keys, qoff, qt = make_tracks([1, 2, 5, 17, 3], seed=30, outside=extrapolate != "error")
    kw = dict(interp=interp, extrapolate=extrapolate)
    if interp == "cubicspline":
        kw["in_tangents"], kw["out_tangents"] = tangents(keys, 31)
    got = quatvk.sample_tracks(koff, kt, keys, qoff, qt, ctx=gpu, **kw)
    ref = quatvk.sample_tracks(koff, kt, keys, qoff, qt, ctx=cpu, **kw)
    assert got.shape == (len(qt), 4) and got.dtype == np.float32 and ref.dtype == np.float32
    assert np.allclose(np.linalg.norm(got.astype(float), axis=1), 1, atol=1e-6)
    limit = {"cubicspline": 2e-6}.get(interp, tol["kSlerpTol"])
    if extrapolate == "extend":
        limit *= 1.5  # |u| <= 1.5 for the outside queries (docs: kSlerpTol * max(1, |u|))
    assert quat_err(got, ref) <= limit
    if interp == "step":  # the key itself, renormalised in float32: a few ulps at most
        assert quat_err(got, ref) <= F32_KEY


def test_step_exact_and_clamp_closed_form(ctx):
    koff, kt, keys, qoff, qt = make_tracks([4, 6], seed=32, outside=True)
    got = quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="step", extrapolate="clamp", ctx=ctx)
    track = per_query_track(koff, qoff)
    for g, (j, t) in enumerate(zip(track, qt)):
        kts = kt[koff[j]:koff[j + 1]]
        k = min(max(np.searchsorted(kts, t, side="right") - 1, 0), len(kts) - 1)
        expect = unit64(keys[koff[j] + k])
        assert quat_err(got[g], expect) <= F32_KEY, (g, t, got[g], expect)
    # step extend = the end key, like clamp
    ext = quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="step", extrapolate="extend", ctx=ctx)
    assert np.array_equal(ext, got)
    # slerp with clamp: outside queries give the end key
    sl = quatvk.sample_tracks(koff, kt, keys, qoff, qt, extrapolate="clamp", ctx=ctx)
    for g, (j, t) in enumerate(zip(track, qt)):
        if t < kt[koff[j]]:
            assert quat_err(sl[g], unit64(keys[koff[j]])) <= 1e-6
        if t > kt[koff[j + 1] - 1]:
            assert quat_err(sl[g], unit64(keys[koff[j + 1] - 1])) <= 1e-6


def test_cubicspline_zero_tangents_closed_form(ctx):
    koff, kt, keys, qoff, qt = make_tracks([5, 8], seed=33)
    z = np.zeros_like(keys)
    got = quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="cubicspline", in_tangents=z, out_tangents=z, ctx=ctx)
    track = per_query_track(koff, qoff)
    k64 = keys.astype(np.float64)
    for g, (j, t) in enumerate(zip(track, qt)):
        kts = kt[koff[j]:koff[j + 1]]
        if t in kts:  # on a key: that key
            assert quat_err(got[g], unit64(k64[koff[j] + int(np.flatnonzero(kts == t)[0])])) <= 1e-6
        k = min(np.searchsorted(kts, t, side="right") - 1, len(kts) - 2)
        u = (t - kts[k]) / (kts[k + 1] - kts[k])
        p = (2 * u**3 - 3 * u**2 + 1) * k64[koff[j] + k] + (-2 * u**3 + 3 * u**2) * k64[koff[j] + k + 1]
        assert quat_err(got[g], unit64(p)) <= 2e-6, (g, t)


def test_nlerp_and_extend_closed_forms(ctx, tol):
    koff, kt, keys, qoff, qt = make_tracks([3, 7], seed=34, outside=True)
    track = per_query_track(koff, qoff)
    nl = quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="nlerp", extrapolate="clamp", ctx=ctx)
    ex = quatvk.sample_tracks(koff, kt, keys, qoff, qt, extrapolate="extend", ctx=ctx)
    k64 = unit64(keys)
    for g, (j, t) in enumerate(zip(track, qt)):
        kts, kq = kt[koff[j]:koff[j + 1]], k64[koff[j]:koff[j + 1]]
        k = min(max(np.searchsorted(kts, t, side="right") - 1, 0), len(kts) - 2)
        u = (t - kts[k]) / (kts[k + 1] - kts[k])
        a, b = kq[k], kq[k + 1]
        b = -b if np.dot(a, b) < 0 else b
        uc = min(max(u, 0.0), 1.0)
        assert quat_err(nl[g], unit64((1 - uc) * a + uc * b)) <= tol["kSlerpTol"], (g, t)
        # slerp extended: a * exp(u log(a^-1 b)), also for u outside [0, 1]
        ra, rb = R.from_quat(a), R.from_quat(b)
        expect = (ra * R.from_rotvec(u * (ra.inv() * rb).as_rotvec())).as_quat()
        assert quat_err(ex[g], expect) <= tol["kSlerpTol"] * max(1, abs(u)), (g, t, u)


def test_clamp_flag_compatibility(ctx):
    koff, kt, keys, qoff, qt = make_tracks([4], seed=35, outside=True)
    a = quatvk.sample_tracks(koff, kt, keys, qoff, qt, True, ctx=ctx)
    b = quatvk.sample_tracks(koff, kt, keys, qoff, qt, extrapolate="clamp", ctx=ctx)
    c = quatvk.sample_tracks(koff, kt, keys, qoff, qt, clamp=True, extrapolate="clamp", ctx=ctx)
    assert np.array_equal(a, b) and np.array_equal(a, c)
    with pytest.raises(ValueError, match="track 0"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, clamp=False, ctx=ctx)
    with pytest.raises(ValueError, match="contradicts"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, clamp=True, extrapolate="extend", ctx=ctx)
    with pytest.raises(ValueError, match="contradicts"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, clamp=False, extrapolate="clamp", ctx=ctx)
    # clamp=False with extrapolate="extend" agrees (not clamping)
    e = quatvk.sample_tracks(koff, kt, keys, qoff, qt, clamp=False, extrapolate="extend", ctx=ctx)
    assert np.isfinite(e).all()


@pytest.mark.parametrize("interp", ["slerp", "nlerp", "step", "cubicspline"])
def test_infinite_times_and_extend_reach(interp, ctx, tol):
    # clamp takes +-inf (the end keys; the GPU turned inf into NaN and refused it), a one-key track
    # too; extend reaches |u| <= 65536 end intervals (kSlerpMaxT, slerp's bound on t) and refuses
    # farther or infinite times on both paths (the GPU gave garbage from ~1e8 and NaN at 1e20).
    koff = np.array([0, 3, 4], np.uint32)
    kt = np.array([0.0, 1.0, 3.0, 5.0])
    keys = np.array([[0, 0, 0, 1], [0, 0, 0.6, 0.8], [0, 0, 1, 0], [0.6, 0, 0, 0.8]], np.float32)
    tan = np.zeros_like(keys)
    extra = {"in_tangents": tan, "out_tangents": tan} if interp == "cubicspline" else {}
    qoff = np.array([0, 2, 4], np.uint32)
    got = quatvk.sample_tracks(koff, kt, keys, qoff, [np.inf, -np.inf, np.inf, -1e300], interp=interp,
                               extrapolate="clamp", ctx=ctx, **extra)
    assert quat_err(got, keys[[2, 0, 3, 3]]) <= tol["kSlerpTol"]
    reach = 3.0 + 2.0 * 65000  # 65000 last intervals out: accepted
    for t, ok in ((reach, True), (3.0 + 2.0 * 65537, False), (np.inf, False), (-1e9, False)):
        call = lambda: quatvk.sample_tracks(koff, kt, keys, qoff, [t, 0.5, 5.0, 5.0], interp=interp,
                                            extrapolate="extend", ctx=ctx, **extra)
        if ok or interp == "step":  # step extends nothing: the end key at any time
            out = call()
            assert np.isfinite(out).all()
        else:
            with pytest.raises(ValueError, match="end intervals outside the key range"):
                call()


def test_sample_tracks_bad_input(ctx):
    koff, kt, keys, qoff, qt = make_tracks([3, 4], seed=36)
    with pytest.raises(ValueError, match="'slerp', 'nlerp', 'step', 'cubicspline'"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="linear", ctx=ctx)
    with pytest.raises(ValueError, match="'error', 'clamp', 'extend'"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, extrapolate="wrap", ctx=ctx)
    with pytest.raises(ValueError, match="needs in_tangents and out_tangents"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="cubicspline", in_tangents=keys, ctx=ctx)
    with pytest.raises(ValueError, match="keys' shape"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="cubicspline", in_tangents=keys[:-1],
                             out_tangents=keys, ctx=ctx)
    with pytest.raises(ValueError, match="only with interp='cubicspline'"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, in_tangents=keys, out_tangents=keys, ctx=ctx)
    bad = keys.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="in_tangents"):
        quatvk.sample_tracks(koff, kt, keys, qoff, qt, interp="cubicspline", in_tangents=bad, out_tangents=keys, ctx=ctx)
    nan_t = qt.copy()
    nan_t[5] = np.nan
    for ex in ("error", "clamp", "extend"):
        with pytest.raises(ValueError, match="track"):
            quatvk.sample_tracks(koff, kt, keys, qoff, nan_t, extrapolate=ex, ctx=ctx)
    kt_bad = kt.copy()
    kt_bad[4] = kt_bad[3]  # track 1 (keys 3..6): times not strictly increasing
    with pytest.raises(ValueError, match="track 1"):
        quatvk.sample_tracks(koff, kt_bad, keys, qoff, qt, extrapolate="clamp", ctx=ctx)
    far = qt.copy()
    far[qoff[1] + 2] = 1e3  # a query of track 1 beyond its range
    with pytest.raises(ValueError, match="track 1.*1000|1000.*track 1"):
        quatvk.sample_tracks(koff, kt, keys, qoff, far, ctx=ctx)


# ---- rotation splines -----------------------------------------------------------------------------

def spline_case(k, seed, scale=0.5):
    rng = np.random.default_rng(seed)
    times = np.cumsum(rng.uniform(0.2, 1.5, size=k)) - 2.0
    rots = R.random(random_state=seed) * R.from_rotvec(np.cumsum(rng.normal(scale=scale, size=(k, 3)), axis=0))
    q32 = rots.as_quat().astype(np.float32)
    span = times[-1] - times[0]
    t = np.concatenate([rng.uniform(times[0], times[-1], size=40), times,
                        [times[0] - 0.3, times[0] - 0.05, times[-1] + 0.05, times[-1] + 0.3 * span / k]])
    return times, q32, t


def assert_vec_close(got, ref):
    got, ref = np.atleast_2d(got), np.atleast_2d(ref)
    err = np.linalg.norm(got - ref, axis=1)
    limit = 1e-5 * np.linalg.norm(ref, axis=1) + 1e-6
    assert np.all(err <= limit), float(np.max(err - limit))


@pytest.mark.parametrize("k", [2, 3, 12])
def test_rotation_spline_vs_scipy(k, ctx):
    times, q32, t = spline_case(k, seed=40 + k)
    ours = RotationSpline(times, Rotation.from_quat(q32, ctx=ctx))
    ref = ScipySpline(times, R.from_quat(ours.rotations.as_quat().astype(np.float64)))
    got = ours(t)
    assert isinstance(got, Rotation) and len(got) == len(t)
    assert rot_angle_err(got.as_quat(), ref(t).as_quat()).max() <= 1e-6
    for order in (1, 2):
        g = ours(t, order)
        assert g.shape == (len(t), 3) and g.dtype == np.float64
        assert_vec_close(g, ref(t, order))
    # a single time: unbatched results, as scipy's
    one = ours(times[0] + 0.1)
    assert one.single and rot_angle_err(one.as_quat(), ref(times[0] + 0.1).as_quat())[0] <= 1e-6
    assert ours(times[0] + 0.1, 1).shape == (3,)
    assert_vec_close(ours(times[0] + 0.1, 2), ref(times[0] + 0.1, 2))


def test_rotation_spline_attributes(gpu):
    times, q32, _ = spline_case(5, seed=50)
    s = RotationSpline(list(times), Rotation.from_quat(q32, ctx=gpu))
    assert np.array_equal(s.times, times) and len(s.rotations) == 5
    assert quatvk.RotationSpline is RotationSpline and "RotationSpline" in quatvk.__all__


def test_sample_rotation_splines_batched(ctx):
    """Several tracks in one fit and one sampling call, each vs scipy's RotationSpline."""
    cases = [spline_case(k, seed=60 + k) for k in (2, 5, 9, 3)]
    koff = np.cumsum([0] + [len(c[0]) for c in cases])
    qoff = np.cumsum([0] + [len(c[2]) for c in cases])
    kt = np.concatenate([c[0] for c in cases])
    keys = np.concatenate([c[1] for c in cases])
    qt = np.concatenate([c[2] for c in cases])
    splines = quatvk.fit_rotation_splines(koff, kt, keys)
    assert splines.tracks == 4 and splines.coeffs.shape == (len(kt) - 4, 3, 3)
    assert np.array_equal(splines.key_offsets, koff) and np.array_equal(splines.times, kt)
    q, rates, acc = quatvk.sample_rotation_splines(splines, qoff, qt, 2, extrapolate="extend", ctx=ctx)
    assert q.dtype == (np.float64 if ctx.is_cpu else np.float32)
    q0 = quatvk.sample_rotation_splines(splines, qoff, qt, extrapolate="extend", ctx=ctx)
    assert np.array_equal(q0, q)
    q1, rates1 = quatvk.sample_rotation_splines(splines, qoff, qt, 1, extrapolate="extend", ctx=ctx)
    assert np.array_equal(rates1, rates)
    for j, (times, q32, t) in enumerate(cases):
        ref = ScipySpline(times, R.from_quat(q32.astype(np.float64)))
        sl = slice(qoff[j], qoff[j + 1])
        assert rot_angle_err(q[sl], ref(t).as_quat()).max() <= 1e-6
        assert_vec_close(rates[sl], ref(t, 1))
        assert_vec_close(acc[sl], ref(t, 2))
    # clamp: the end key with zero rate and acceleration; error: names track and time
    qc, rc, ac = quatvk.sample_rotation_splines(splines, qoff, qt, 2, extrapolate="clamp", ctx=ctx)
    last = qoff[1] - 1  # track 0's last query is beyond its last key
    assert quat_err(qc[last], unit64(keys[koff[1] - 1])) <= 1e-6
    assert np.all(rc[last] == 0) and np.all(ac[last] == 0)
    with pytest.raises(ValueError, match="track 0"):
        quatvk.sample_rotation_splines(splines, qoff, qt, ctx=ctx)


def test_rotation_spline_bad_input_like_scipy(gpu):
    times, q32, _ = spline_case(4, seed=70)
    rs, rq = R.from_quat(q32.astype(np.float64)), Rotation.from_quat(q32, ctx=gpu)
    cases = [
        (lambda Sp, r: Sp(times[:1], r[:1]), "at least 2 rotations"),
        (lambda Sp, r: Sp(times[0], r[0]), "sequence of rotations"),
        (lambda Sp, r: Sp(np.stack([times, times]), r), "1-dimensional"),
        (lambda Sp, r: Sp(times[:3], r), "equal to number of timestamps"),
        (lambda Sp, r: Sp(times[::-1], r), "strictly increasing"),
        (lambda Sp, r: Sp(times, r)(times, 3), "`order` must be 0, 1 or 2"),
        (lambda Sp, r: Sp(times, r)(np.stack([times, times])), "at most 1-dimensional"),
    ]
    for make, msg in cases:
        with pytest.raises(ValueError, match=msg):
            make(ScipySpline, rs)
        with pytest.raises(ValueError, match=msg):
            make(RotationSpline, rq)
    with pytest.raises(TypeError):
        RotationSpline(times, q32)
    with pytest.raises(ValueError, match="finite"):
        RotationSpline(np.array([0, np.nan, 2, 3.0]), rq)
    with pytest.raises(ValueError, match="track"):
        RotationSpline(times, rq)(np.array([times[0], np.nan]))


def test_fit_sample_splines_bad_input(ctx):
    kt = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    keys = random_quats(5, seed=71, unit=True)
    with pytest.raises(ValueError, match="track 1"):  # one key
        quatvk.fit_rotation_splines([0, 4, 5], kt, keys)
    with pytest.raises(ValueError, match="track 0"):
        quatvk.fit_rotation_splines([0, 5], kt[[0, 2, 1, 3, 4]], keys)
    z = keys.copy()
    z[3] = 0
    with pytest.raises(ValueError, match=r"keys\[3\].*zero"):
        quatvk.fit_rotation_splines([0, 5], kt, z)
    with pytest.raises(ValueError, match=r"keys must have shape \(K, 4\)"):
        quatvk.fit_rotation_splines([0, 5], kt, keys[:, :3])
    with pytest.raises(ValueError, match="rows"):
        quatvk.fit_rotation_splines([0, 4], kt[:4], keys)
    s = quatvk.fit_rotation_splines([0, 5], kt, keys)
    with pytest.raises(ValueError, match="order"):
        quatvk.sample_rotation_splines(s, [0, 1], [0.5], 3, ctx=ctx)
    with pytest.raises(ValueError, match="'error', 'clamp', 'extend'"):
        quatvk.sample_rotation_splines(s, [0, 1], [0.5], extrapolate="repeat", ctx=ctx)
    with pytest.raises(ValueError, match="tracks"):
        quatvk.sample_rotation_splines(s, [0, 1, 1], [0.5], ctx=ctx)
    with pytest.raises(ValueError, match="time 4.5"):
        quatvk.sample_rotation_splines(s, [0, 2], [0.5, 4.5], ctx=ctx)


# ---- long takes ---------------------------------------------------------------------------------

@pytest.mark.parametrize("offset", [600.0, 1e5])
def test_long_take_vs_scipy_slerp(offset, ctx):
    rng = np.random.default_rng(int(offset) % 997)
    k = 400
    times = offset + np.cumsum(rng.uniform(1e-3, 2e-3, size=k))
    rots = R.random(random_state=3) * R.from_rotvec(np.cumsum(rng.normal(scale=0.05, size=(k, 3)), axis=0))
    q32 = rots.as_quat().astype(np.float32)
    qt = np.concatenate([rng.uniform(times[0], times[-1], size=2000), times])
    ref = ScipySlerp(times, R.from_quat(q32.astype(np.float64)))(qt).as_quat()
    got = quatvk.sample_tracks([0, k], times, q32, [0, len(qt)], qt, ctx=ctx)
    assert rot_angle_err(got, ref).max() <= 1e-6
    ours = quatvk.Slerp(times, Rotation.from_quat(q32, ctx=ctx))(qt)
    assert rot_angle_err(ours.as_quat(), ref).max() <= 1e-6


@pytest.mark.parametrize("offset", [600.0, 1e5])
def test_long_take_rotation_spline_vs_scipy(offset, ctx):
    """Keys 1-2 ms apart at t = offset: rotations, rates and accelerations vs scipy's RotationSpline
    given the same (normalised float32) keys; inside the range and 5 ms beyond each end."""
    rng = np.random.default_rng(int(offset) % 991)
    k = 300
    times = offset + np.cumsum(rng.uniform(1e-3, 2e-3, size=k))
    rots = R.random(random_state=4) * R.from_rotvec(np.cumsum(rng.normal(scale=0.002, size=(k, 3)), axis=0))
    ours = RotationSpline(times, Rotation.from_quat(rots.as_quat().astype(np.float32), ctx=ctx))
    # scipy gets the keys quatvk holds (the rates amplify key rounding by 1 / dt = 1000 / s)
    ref = ScipySpline(times, R.from_quat(ours.rotations.as_quat().astype(np.float64)))
    qt = np.concatenate([rng.uniform(times[0], times[-1], size=2000), times, [times[0] - 5e-3, times[-1] + 5e-3]])
    assert rot_angle_err(ours(qt).as_quat(), ref(qt).as_quat()).max() <= 1e-6
    assert_vec_close(ours(qt, 1), ref(qt, 1))
    assert_vec_close(ours(qt, 2), ref(qt, 2))


# ---- the GIL ------------------------------------------------------------------------------------

def _python_runs_during(call):
    """Runs call() in a thread while this thread records time stamps in a Python loop; returns the
    call's duration and the longest gap between stamps inside it (a call holding the GIL shows a gap
    as long as itself)."""
    import threading
    import time
    span, started = [], threading.Event()

    def worker():
        started.set()
        t0 = time.perf_counter()
        call()
        span.extend([t0, time.perf_counter()])

    th = threading.Thread(target=worker)
    stamps = []
    th.start()
    started.wait()
    while th.is_alive():
        stamps.append(time.perf_counter())
    th.join()
    t0, t1 = span
    inside = [t0] + [s for s in stamps if t0 < s < t1] + [t1]
    return t1 - t0, max(np.diff(inside))


@pytest.mark.parametrize("what", ["sample_tracks", "fit", "sample_splines"])
def test_gil_released(what, gpu, cpu):
    n = 1_000_000
    rng = np.random.default_rng(80)
    kt = np.cumsum(rng.uniform(0.5, 1.0, size=200))
    keys = R.random(200, random_state=81).as_quat().astype(np.float32)
    qt = rng.uniform(kt[0], kt[-1], size=n)
    if what == "sample_tracks":
        def call():
            quatvk.sample_tracks([0, len(kt)], kt, keys, [0, n], qt, ctx=gpu)
    elif what == "fit":
        kt_big = np.cumsum(rng.uniform(0.5, 1.0, size=200_000))
        keys_big = R.random(len(kt_big), random_state=82).as_quat()

        def call():
            quatvk.fit_rotation_splines([0, len(kt_big)], kt_big, keys_big)
    else:
        s = quatvk.fit_rotation_splines([0, len(kt)], kt, keys)

        def call():
            quatvk.sample_rotation_splines(s, [0, n], qt, 2, ctx=cpu)
    duration, gap = _python_runs_during(call)
    assert duration > 0.02, duration  # long enough to tell
    assert gap < 0.5 * duration, (gap, duration)


@pytest.mark.parametrize("t", [10.0, 30.0, 100.0, -40.0, 2.5])
def test_rotation_spline_extend_far_past_the_ends_vs_scipy(t, ctx):
    """Queries many end intervals past the keys: the end cubic continued as scipy's, within 1e-6 rad
    (the GPU evaluated it in float32: 4.6e-5 rad off at 10 s, 0.03 at 100 s)."""
    rv = np.array([[0, 0, 0], [0.3, 0.2, 0.1], [0.5, -0.4, 0.9]])
    keys = R.from_rotvec(rv).as_quat().astype(np.float32)
    ref = ScipySpline([0, 1, 2], R.from_quat(keys.astype(np.float64)))
    ours = RotationSpline([0, 1, 2], Rotation.from_quat(keys, ctx=ctx))
    assert np.max(rot_angle_err(ours(t).as_quat(), ref(t).as_quat())) <= 1e-6
    for order in (1, 2):
        got, want = ours(t, order), ref(t, order)
        assert np.all(np.isfinite(got))
        assert np.max(np.abs(got - want)) <= 1e-6 + 1e-5 * np.linalg.norm(want)


@pytest.mark.parametrize("t", [1e5, 1e10, 1e300, np.inf])
def test_rotation_spline_beyond_extend_reach_raises(t, ctx):
    """Beyond 65,536 end intervals the spline refuses the query (it returned NaN, with no error)."""
    keys = R.from_rotvec([[0, 0, 0], [0.3, 0.2, 0.1], [0.5, -0.4, 0.9]]).as_quat()
    s = RotationSpline([0, 1, 2], Rotation.from_quat(keys, ctx=ctx))
    for order in (0, 1, 2):
        with pytest.raises(ValueError, match="end intervals outside the key range"):
            s([0.5, t], order)


def test_rotation_spline_keys_beyond_double_raise(ctx):
    keys = R.from_rotvec([[0, 0, 0], [0.3, 0.2, 0.1], [0.5, -0.4, 0.9]]).as_quat()
    with pytest.raises(ValueError, match="keys 0 and 1 are 1e\\+300 s apart"):
        RotationSpline([0, 1e300, 2e300], Rotation.from_quat(keys, ctx=ctx))


@pytest.mark.parametrize("h", [1e-46, 1e-40, 3e38, 1e100, 1e300])
def test_slerp_key_spacing_beyond_float32_vs_scipy(h, ctx):
    """Keys 1e-46 .. 1e300 s apart (beyond float32's range): as scipy's Slerp (they were ~0.5 rad
    off on the GPU, with no error)."""
    keys = R.from_rotvec([[0, 0, 0.1], [0.3, 0.2, 0.1], [0.5, -0.4, 0.9]]).as_quat().astype(np.float32)
    times = np.array([5 * h, 6 * h, 7 * h])
    q = np.array([5 * h, 5.3 * h, 6 * h, 6.75 * h, 7 * h])
    ref = ScipySlerp(times, R.from_quat(keys.astype(np.float64)))(q).as_quat()
    got = quatvk.Slerp(times, Rotation.from_quat(keys, ctx=ctx))(q).as_quat()
    assert np.max(rot_angle_err(got, ref)) <= 1e-6


@pytest.mark.parametrize("interp", MODES)
@pytest.mark.parametrize("h", [1e-46, 3e38, 1e300])
def test_sample_tracks_key_spacing_beyond_float32(interp, h, gpu, cpu):
    """Every interpolation on a track of keys h apart next to an ordinary one: the GPU as Context("cpu")."""
    keys = R.from_rotvec([[0, 0, 0.1], [0.3, 0.2, 0.1], [0.5, -0.4, 0.9]] * 2).as_quat().astype(np.float32)
    kt = np.array([5 * h, 6 * h, 7 * h, 0.0, 0.5, 1.0])
    qt = np.array([5 * h, 5.25 * h, 6.5 * h, 7 * h, 0.1, 0.9])
    kw = {"interp": interp}
    if interp == "cubicspline":
        kw.update(in_tangents=np.full((6, 4), 0.02, np.float32), out_tangents=np.full((6, 4), -0.01, np.float32))
    args = ([0, 3, 6], kt, keys, [0, 4, 6], qt)
    for ex in ("error", "clamp", "extend"):
        g = quatvk.sample_tracks(*args, extrapolate=ex, ctx=gpu, **kw)
        c = quatvk.sample_tracks(*args, extrapolate=ex, ctx=cpu, **kw)
        assert np.all(np.isfinite(g))
        assert np.max(rot_angle_err(g, c)) <= 1e-6
    with pytest.raises(ValueError, match="query 2 at time .* of track 0"):
        quatvk.sample_tracks([0, 3, 6], kt, keys, [0, 4, 6], np.array([5 * h, 6 * h, 8 * h, 7 * h, 0.1, 0.9]),
                             ctx=gpu, **kw)
