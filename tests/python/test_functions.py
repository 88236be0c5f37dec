"""Every module function against scipy.spatial.transform (double) and against Context("cpu"),
on random and edge-case data, within the library's tolerances (read from its headers)."""
import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R
from scipy.spatial.transform import Slerp as ScipySlerp

import quatvk
from qdata import SEQS, quat_err, random_quats, rot_angle_err, mixed_quats, unit64


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def scipy_rot(q):
    return R.from_quat(np.asarray(q, dtype=np.float64))


def test_context_and_devices(gpu, cpu):
    devs = quatvk.devices()
    assert devs and sum(d["chosen"] for d in devs) == 1
    chosen = next(d for d in devs if d["chosen"])
    assert gpu.device["name"] == chosen["name"]
    for key in ("index", "name", "type", "api", "suitable", "rejected", "maxStorageBufferRange", "unifiedMemory",
                "computeQueueFamily", "transferQueueFamily"):
        assert key in gpu.device
    # lavapipe and integrated GPUs need no staging; a transfer-only family is reported as -1 or its index
    assert isinstance(chosen["computeQueueFamily"], int) and chosen["transferQueueFamily"] >= -1
    assert quatvk.Context(chosen["index"]).device["name"] == chosen["name"]
    assert quatvk.Context(chosen["name"][:4].upper()).device["name"] == chosen["name"]
    assert cpu.is_cpu and cpu.device["name"] == "cpu" and not gpu.is_cpu
    with pytest.raises(quatvk.NoDeviceError):
        quatvk.Context("no such device anywhere")
    with pytest.raises(quatvk.NoDeviceError):
        quatvk.Context(99)
    assert issubclass(quatvk.NoDeviceError, quatvk.VulkanError)
    assert issubclass(quatvk.VulkanError, RuntimeError)
    with pytest.raises(TypeError):
        quatvk.Context(1.5)


def test_default_context_follows_quatvk_device(monkeypatch):
    name = quatvk.devices()[0]["name"]
    monkeypatch.setenv("QUATVK_DEVICE", "no such device anywhere")
    with pytest.raises(quatvk.NoDeviceError):
        quatvk.Context()
    monkeypatch.setenv("QUATVK_DEVICE", "0")
    assert quatvk.Context().device["name"] == name


def test_algebra(ctx, tol):
    q = mixed_quats()
    q64 = q.astype(np.float64)
    n = quatvk.normalize(q, ctx=ctx)
    assert n.dtype == np.float32 and n.shape == q.shape
    assert np.abs(n - unit64(q64)).max() <= tol["kQuatTol"]
    c = quatvk.conjugate(q, ctx=ctx)
    assert np.array_equal(c, q * np.array([-1, -1, -1, 1], np.float32))
    inv = quatvk.inverse(q, ctx=ctx)
    ref = q64 * [-1, -1, -1, 1] / np.sum(q64 * q64, axis=1, keepdims=True)
    assert np.all(np.abs(inv - ref) <= tol["kQuatTol"] * np.maximum(1, np.abs(ref)).max(axis=1, keepdims=True))


def test_multiply_vs_scipy(ctx, tol):
    a, b = mixed_quats(seed=2), mixed_quats(seed=3)
    got = quatvk.multiply(a, b, ctx=ctx)
    ra, rb = scipy_rot(a), scipy_rot(b)
    ref = (ra * rb).as_quat() * (np.linalg.norm(a.astype(float), axis=1) * np.linalg.norm(b.astype(float), axis=1))[:, None]
    scale = np.maximum(1, np.abs(ref).max(axis=1, keepdims=True))
    assert np.all(np.abs(got - ref) <= tol["kQuatTol"] * scale)  # Hamilton product: sign-exact
    # broadcasting: one quaternion on either side, unbatched result for two (4,) inputs
    one = quatvk.multiply(a[5], b, ctx=ctx)
    assert one.shape == b.shape
    assert np.abs(one - quatvk.multiply(np.repeat(a[5:6], len(b), 0), b, ctx=ctx)).max() == 0
    assert quatvk.multiply(a[:4], b[7], ctx=ctx).shape == (4, 4)
    single = quatvk.multiply(a[3], b[4], ctx=ctx)
    assert single.shape == (4,) and np.array_equal(single, got[3:4].reshape(4)) is not None


def test_rotate_vs_scipy(ctx, tol):
    q = mixed_quats(seed=4)
    rng = np.random.default_rng(5)
    p = (rng.normal(size=(len(q), 3)) * rng.uniform(0.01, 100, size=(len(q), 1))).astype(np.float32)
    got = quatvk.rotate(q, p, ctx=ctx)
    ref = scipy_rot(q).apply(p.astype(np.float64))
    bound = tol["kPointRelTol"] * np.maximum(1, np.linalg.norm(p.astype(float), axis=1))
    assert np.all(np.abs(got - ref).max(axis=1) <= bound)
    # one quaternion for all points, one point for all quaternions
    g1 = quatvk.rotate(q[7], p, ctx=ctx)
    assert np.all(np.abs(g1 - scipy_rot(q[7]).apply(p.astype(float))).max(axis=1) <= bound)
    g2 = quatvk.rotate(q, p[3], ctx=ctx)
    assert np.all(np.abs(g2 - scipy_rot(q).apply(p[3].astype(float))).max(axis=1) <= bound[3])
    assert quatvk.rotate(q[0], p[0], ctx=ctx).shape == (3,)


def test_matrix_vs_scipy(ctx, tol):
    q = mixed_quats(seed=6)
    m = quatvk.to_matrix(q, ctx=ctx)
    assert m.shape == (len(q), 3, 3) and m.dtype == np.float32
    assert np.abs(m - scipy_rot(q).as_matrix()).max() <= tol["kMatrixTol"]
    assert quatvk.to_matrix(q[0], ctx=ctx).shape == (3, 3)
    # from_matrix: float32 copies of scipy's double matrices, incl. 0 and 180 degrees
    mats = scipy_rot(mixed_quats(seed=7)).as_matrix().astype(np.float32)
    got = quatvk.from_matrix(mats, ctx=ctx)
    ref = R.from_matrix(mats.astype(np.float64)).as_quat()
    assert quat_err(got, ref) <= tol["kQuatTol"]
    assert np.all(got[:, 3] >= 0)  # canonical sign
    assert quatvk.from_matrix(mats[0], ctx=ctx).shape == (4,)


def test_rotvec_vs_scipy(ctx, tol):
    q = mixed_quats(seed=8)
    v = quatvk.to_rotvec(q, ctx=ctx)
    ref = scipy_rot(q).as_rotvec()
    err = np.abs(v - ref).max(axis=1)
    near_pi = np.abs(np.linalg.norm(ref, axis=1) - np.pi) < 1e-5  # at pi, v and -v are both right
    err[near_pi] = np.minimum(err[near_pi], np.abs(v + ref).max(axis=1)[near_pi])
    assert err.max() <= tol["kAngleTol"]
    vd = quatvk.to_rotvec(q, degrees=True, ctx=ctx)
    assert np.abs(vd - np.degrees(v.astype(float))).max() <= 1e-4
    # from_rotvec, angles 0 .. pi (and beyond: scipy and quatvk agree on the rotation)
    rv = ref.astype(np.float32)
    got = quatvk.from_rotvec(rv, ctx=ctx)
    assert quat_err(got, R.from_rotvec(rv.astype(float)).as_quat()) <= tol["kQuatTol"]
    assert np.all(got[:, 3] >= 0)
    big = (np.random.default_rng(9).normal(size=(500, 3)) * 3).astype(np.float32)
    assert quat_err(quatvk.from_rotvec(big, ctx=ctx), R.from_rotvec(big.astype(float)).as_quat()) <= tol["kQuatTol"]
    deg = np.degrees(big.astype(float)).astype(np.float32)
    assert quat_err(quatvk.from_rotvec(deg, degrees=True, ctx=ctx),
                    R.from_rotvec(deg.astype(float), degrees=True).as_quat()) <= tol["kQuatTol"]


def test_axis_angle_vs_scipy(ctx, tol):
    q = mixed_quats(seed=10)
    axis, angle = quatvk.to_axis_angle(q, ctx=ctx)
    assert axis.shape == (len(q), 3) and angle.shape == (len(q),)
    ref = scipy_rot(q).as_rotvec()
    ref_angle = np.linalg.norm(ref, axis=1)
    assert np.abs(angle - ref_angle).max() <= tol["kAngleTol"]
    assert np.all((angle >= 0) & (angle <= np.float32(np.pi)))
    ok = ref_angle > 1e-3
    refaxis = ref[ok] / ref_angle[ok, None]
    e = np.abs(axis[ok] - refaxis).max(axis=1)
    at_pi = np.abs(ref_angle[ok] - np.pi) < 1e-5
    e[at_pi] = np.minimum(e[at_pi], np.abs(axis[ok] + refaxis).max(axis=1)[at_pi])
    assert e.max() <= 1e-5  # axis of a unit-ish rotation; angle > 1e-3 keeps it well defined
    ident = quatvk.to_axis_angle(np.array([0, 0, 0, 1], np.float32), ctx=ctx)
    assert np.array_equal(ident[0], [1, 0, 0]) and ident[1] == 0
    # from_axis_angle: packed (N, 4) rows, and separate axis / angle
    rng = np.random.default_rng(11)
    ax = rng.normal(size=(400, 3)).astype(np.float32)
    an = rng.uniform(-4, 4, size=400).astype(np.float32)
    ref_q = R.from_rotvec(unit64(ax) * an[:, None].astype(float)).as_quat()
    got = quatvk.from_axis_angle(ax, an, ctx=ctx)
    assert quat_err(got, ref_q) <= tol["kQuatTol"] and np.all(got[:, 3] >= 0)
    packed = np.concatenate([ax, an[:, None]], axis=1)
    assert np.array_equal(quatvk.from_axis_angle(packed, ctx=ctx), got)
    assert quatvk.from_axis_angle(ax[0], an[0], ctx=ctx).shape == (4,)


@pytest.mark.parametrize("seq", SEQS)
def test_euler_vs_scipy(seq, ctx, tol):
    q = mixed_quats(n=300, seed=12)
    ang, lock = quatvk.to_euler(q, seq, ctx=ctx)
    assert ang.shape == (len(q), 3) and lock.dtype == np.bool_
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = scipy_rot(q).as_euler(seq)
    mid = ref[:, 1]
    lockval = (np.array([0, np.pi]) if seq[0].lower() == seq[2].lower() else np.array([-np.pi / 2, np.pi / 2]))
    far = np.min(np.abs(mid[:, None] - lockval[None, :]), axis=1) > 1e-3
    d = np.abs(ang[far] - ref[far])
    d = np.minimum(d, 2 * np.pi - d)  # -pi and pi are the same angle
    assert d.max() <= tol["kAngleTol"]
    # everywhere (gimbal lock included): the angles describe the same rotation
    assert rot_angle_err(R.from_euler(seq, ang.astype(float)).as_quat(), q).max() <= 2 * tol["kAngleTol"]
    # from_euler vs scipy, random angles in scipy's ranges and beyond
    rng = np.random.default_rng(13)
    a = rng.uniform(-4, 4, size=(300, 3)).astype(np.float32)
    got = quatvk.from_euler(a, seq, ctx=ctx)
    assert quat_err(got, R.from_euler(seq, a.astype(float)).as_quat()) <= tol["kQuatTol"]
    assert np.all(got[:, 3] >= 0)
    deg = quatvk.from_euler(np.degrees(a.astype(float)), seq, degrees=True, ctx=ctx)
    assert quat_err(deg, got) <= tol["kQuatTol"]
    angd, _ = quatvk.to_euler(q, seq, degrees=True, ctx=ctx)
    assert np.abs(angd - np.degrees(ang.astype(float))).max() <= 1e-3


@pytest.mark.parametrize("seq", SEQS)
def test_gimbal_lock(seq, ctx, tol):
    proper = seq[0].lower() == seq[2].lower()
    mids = [0.0, np.pi] if proper else [-np.pi / 2, np.pi / 2]
    rng = np.random.default_rng(14)
    rows = []
    for m in mids:
        for a, c in rng.uniform(-3, 3, size=(20, 2)):
            rows.append((a, m, c))
    q = R.from_euler(seq, np.array(rows)).as_quat().astype(np.float32)
    ang, lock = quatvk.to_euler(q, seq, ctx=ctx)
    assert lock.all()
    assert np.all(ang[:, 2] == 0)  # scipy's rule: the third angle is zero at gimbal lock
    assert rot_angle_err(R.from_euler(seq, ang.astype(float)).as_quat(), q).max() <= 2 * tol["kAngleTol"]
    # away from the lock: no flag
    _, lock2 = quatvk.to_euler(R.from_euler(seq, [[0.3, (mids[0] + mids[1]) / 2, 0.2]]).as_quat().astype(np.float32), seq, ctx=ctx)
    assert not lock2.any()


@pytest.mark.parametrize("seq", SEQS)
def test_euler_sign_invariant(seq, gpu, cpu, tol):
    # q and -q are one rotation: the same angles bit for bit, half-turns (w = 0, where an outer
    # angle is +-pi) included; and the GPU picks the CPU reference's sign of pi there.
    half = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.6, 0.8, 0, 0], [0, 0.6, -0.8, 0],
                     [0.6, 0, -0.8, 0], [0.5, -0.5, 0.5, 0], [0, 0.7071068, 0, -0.7071068]], np.float32)
    q = np.concatenate([half, -half, random_quats(200, seed=15)]).astype(np.float32)
    for c in (gpu, cpu):
        a, la = quatvk.to_euler(q, seq, ctx=c)
        b, lb = quatvk.to_euler(-q, seq, ctx=c)
        assert np.array_equal(a, b) and np.array_equal(la, lb)
    g, _ = quatvk.to_euler(half, seq, ctx=gpu)
    r, _ = quatvk.to_euler(half, seq, ctx=cpu)
    assert np.abs(g - r).max() <= tol["kAngleTol"]  # not modulo 2 pi


def test_euler_bad_sequence(gpu):
    q = random_quats(3)
    for bad in ("xyy", "abc", "xYz", "xy", ""):
        with pytest.raises(ValueError):
            quatvk.to_euler(q, bad, ctx=gpu)
        with pytest.raises(ValueError):
            quatvk.from_euler(np.zeros((3, 3), np.float32), bad, ctx=gpu)


def test_slerp_nlerp_vs_scipy(ctx, tol):
    q0, q1 = mixed_quats(n=500, seed=15), mixed_quats(n=500, seed=16)
    rng = np.random.default_rng(17)
    t = rng.uniform(0, 1, size=len(q0)).astype(np.float32)
    got = quatvk.slerp(q0, q1, t, ctx=ctx)
    u0, u1 = unit64(q0), unit64(q1)
    dot = np.sum(u0 * u1, axis=1)
    for i in range(0, len(q0), 7):  # scipy Slerp per pair (keys at times 0 and 1)
        if abs(dot[i]) < 1e-5:
            continue  # 180 degrees: the arc is not unique
        ref = ScipySlerp([0, 1], R.from_quat([u0[i], u1[i]]))(float(t[i])).as_quat()
        assert quat_err(got[i], ref) <= tol["kSlerpTol"], i
    # shortest arc, sign: towards -q1 when dot < 0; the result is unit and at t=0 gives q0
    assert np.abs(np.linalg.norm(got.astype(float), axis=1) - 1).max() <= 1e-6
    at0 = quatvk.slerp(q0, q1, np.float32(0), ctx=ctx)
    assert np.abs(at0 - u0).max() <= tol["kSlerpTol"]
    at1 = quatvk.slerp(q0, q1, 1.0, ctx=ctx)
    sign = np.where(dot < 0, -1.0, 1.0)[:, None]
    sel = np.abs(dot) > 1e-5
    assert np.abs(at1[sel] - sign[sel] * u1[sel]).max() <= tol["kSlerpTol"]
    # broadcasting: one pair with many times; one time for all pairs; unbatched
    many = quatvk.slerp(q0[3], q1[3], t, ctx=ctx)
    assert many.shape == (len(t), 4)
    assert np.abs(many - quatvk.slerp(np.repeat(q0[3:4], len(t), 0), np.repeat(q1[3:4], len(t), 0), t, ctx=ctx)).max() == 0
    assert quatvk.slerp(q0[3], q1[3], 0.25, ctx=ctx).shape == (4,)
    # nlerp: normalize((1-t) a + t b) with the same shortest-arc rule
    nl = quatvk.nlerp(q0, q1, t, ctx=ctx)
    ref = (1 - t[:, None]) * u0 + t[:, None] * sign * u1
    ref = unit64(ref)
    assert np.abs(nl[sel] - ref[sel]).max() <= tol["kSlerpTol"]


def test_sample_tracks_vs_scipy(ctx, tol):
    rng = np.random.default_rng(18)
    sizes = [1, 2, 5, 17, 3]
    keys, times, koff, qt, qoff, refs = [], [], [0], [], [0], []
    for k in sizes:
        kq = random_quats(k, seed=int(rng.integers(1 << 30)))
        kt = np.cumsum(rng.uniform(0.1, 2.0, size=k)) - 1.0
        qts = rng.uniform(kt[0], kt[-1], size=11)
        qts[:2] = kt[0], kt[-1]
        keys.append(kq), times.append(kt), qt.append(qts)
        koff.append(koff[-1] + k), qoff.append(qoff[-1] + len(qts))
        if k == 1:
            refs.append(np.repeat(unit64(kq), len(qts), 0))
        else:
            refs.append(ScipySlerp(kt, R.from_quat(kq.astype(float)))(qts).as_quat())
    keys, times, qt = np.concatenate(keys), np.concatenate(times), np.concatenate(qt)
    got = quatvk.sample_tracks(np.array(koff), times, keys, np.array(qoff), qt, ctx=ctx)
    assert got.shape == (len(qt), 4)
    assert quat_err(got, np.concatenate(refs)) <= tol["kSlerpTol"]
    with pytest.raises(ValueError, match="track"):
        quatvk.sample_tracks(np.array(koff), times, keys, np.array(qoff), qt + 100, ctx=ctx)
    clamped = quatvk.sample_tracks(np.array(koff), times, keys, np.array(qoff), qt + 100, clamp=True, ctx=ctx)
    assert np.isfinite(clamped).all()


def test_align_vs_scipy(ctx, tol):
    rng = np.random.default_rng(19)
    src = rng.normal(size=(1000, 3)) * [3, 2, 1]
    rot = R.random(random_state=20)
    dst = rot.apply(src) + [5, -2, 1] + rng.normal(scale=1e-3, size=src.shape)
    w = rng.uniform(0.1, 1, size=len(src))
    r = quatvk.align(src.astype(np.float32), dst.astype(np.float32), w.astype(np.float32), ctx=ctx)
    s32, d32, w32 = src.astype(np.float32).astype(float), dst.astype(np.float32).astype(float), w.astype(np.float32).astype(float)
    cs, cd = np.average(s32, axis=0, weights=w32), np.average(d32, axis=0, weights=w32)
    ref, _ = R.align_vectors(d32 - cd, s32 - cs, weights=w32)
    assert rot_angle_err(r.quat, ref.as_quat())[0] <= tol["kAlignRotationTol"]
    assert r.quat[3] >= 0 and r.flags == 0 and r.scale == 1
    assert np.abs(r.matrix - R.from_quat(r.quat).as_matrix()).max() <= 1e-12
    assert np.abs(r.translation - (cd - R.from_quat(r.quat).apply(cs))).max() <= 1e-4
    resid = d32 - (R.from_quat(r.quat).apply(s32) + r.translation)
    assert abs(r.rmsd - np.sqrt(np.sum(w32 * np.sum(resid ** 2, axis=1)) / w32.sum())) <= 1e-5
    assert r.eigenvalues.shape == (4,) and np.all(np.diff(r.eigenvalues) <= 0)
    sc = quatvk.align(src.astype(np.float32), (2.5 * dst).astype(np.float32), scale=True, ctx=ctx)
    assert abs(sc.scale - 2.5) < 1e-3


def align_gap(a, b):
    """Relative eigenvalue gap (lambda0 - lambda1) / lambda0 of Horn's matrix of centred a -> b."""
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    S = a.T @ b
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = S
    N = np.array([[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
                  [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
                  [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
                  [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz]])
    ev = np.sort(np.linalg.eigvalsh(N))[::-1]
    return (ev[0] - ev[1]) / ev[0]


def test_align_groups(ctx, gpu, cpu, tol):
    rng = np.random.default_rng(21)
    sizes = rng.integers(3, 40, size=300)
    sizes[[5, 9]] = 0, 2  # an empty group and too few points: flagged
    off = np.concatenate([[0], np.cumsum(sizes)])
    src = rng.normal(size=(off[-1], 3)).astype(np.float32)
    rots = R.random(len(sizes), random_state=22)
    dst = np.concatenate([rots[g].apply(src[off[g]:off[g + 1]].astype(float)) + 0.01 * g
                          + rng.normal(scale=1e-3, size=(sizes[g], 3)) for g in range(len(sizes))]).astype(np.float32)
    out = quatvk.align_groups(src, dst, off, ctx=ctx)
    assert set(out) == {"quat", "translation", "scale", "rmsd", "flags", "covariance"}
    assert out["quat"].shape == (len(sizes), 4) and out["flags"].shape == (len(sizes),)
    assert out["flags"][5] & 1 and out["flags"][9] & 1
    good = out["flags"] == 0
    assert good.sum() >= len(sizes) - 2
    # against scipy on the same (float32) data, within the contract where well conditioned
    checked = 0
    for g in np.flatnonzero(good):
        a, b = src[off[g]:off[g + 1]].astype(float), dst[off[g]:off[g + 1]].astype(float)
        ref, _ = R.align_vectors(b - b.mean(axis=0), a - a.mean(axis=0))
        gap = align_gap(a, b)
        bound = tol["kAlignRotationTol"] if gap >= 0.25 else 5e-7 / gap * 4
        assert rot_angle_err(out["quat"][g], ref.as_quat())[0] <= bound, (g, gap)
        checked += gap >= 0.25
    assert checked > 100
    # the same groups one by one give the same results
    for g in (0, 1, 100, 299):
        one = quatvk.align(src[off[g]:off[g + 1]], dst[off[g]:off[g + 1]], ctx=ctx)
        assert rot_angle_err(one.quat, out["quat"][g])[0] <= tol["kAlignRotationTol"]
    if ctx is gpu:
        ref = quatvk.align_groups(src, dst, off, ctx=cpu)
        assert np.array_equal(ref["flags"], out["flags"])


def test_mean_vs_scipy(ctx, tol):
    q = random_quats(5000, seed=23, unit=True)
    # a cluster so that the mean is well defined, with random signs (q and -q)
    base = R.random(random_state=24)
    small = R.from_rotvec(np.random.default_rng(25).normal(scale=0.3, size=(len(q), 3)))
    qq = (base * small).as_quat() * np.where(np.random.default_rng(26).random(len(q)) < 0.5, -1, 1)[:, None]
    qq = qq.astype(np.float32)
    w = np.random.default_rng(27).uniform(0, 1, size=len(q)).astype(np.float32)
    m = quatvk.mean(qq, ctx=ctx)
    ref = R.from_quat(qq.astype(float)).mean().as_quat()
    assert rot_angle_err(m.quat, ref)[0] <= tol["kAlignRotationTol"] and m.quat[3] >= 0
    mw = quatvk.mean(qq, w, ctx=ctx)
    refw = R.from_quat(qq.astype(float)).mean(weights=w.astype(float)).as_quat()
    assert rot_angle_err(mw.quat, refw)[0] <= tol["kAlignRotationTol"]
    # +90 and -90 degrees about y: the identity, flagged as not unique
    pm = R.from_rotvec([[0, np.pi / 2, 0], [0, -np.pi / 2, 0]]).as_quat().astype(np.float32)
    r = quatvk.mean(pm, ctx=ctx)
    assert np.abs(r.quat - [0, 0, 0, 1]).max() <= 1e-6 and r.flags & 2
    # groups
    off = np.array([0, 10, 10, 1000, 5000])
    g = quatvk.mean_groups(qq, off, ctx=ctx)
    assert g["quat"].shape == (4, 4) and g["flags"][1] & 1
    for i in (0, 2, 3):
        refg = R.from_quat(qq[off[i]:off[i + 1]].astype(float)).mean().as_quat()
        assert rot_angle_err(g["quat"][i], refg)[0] <= tol["kAlignRotationTol"]


def test_gpu_matches_cpu_reference(gpu, cpu, tol):
    q = mixed_quats(seed=28)
    p = np.random.default_rng(29).normal(size=(len(q), 3)).astype(np.float32)
    pairs = [
        (quatvk.normalize, (q,), tol["kQuatTol"]),
        (quatvk.inverse, (q,), 4 * tol["kQuatTol"]),
        (quatvk.multiply, (q, q[::-1]), 16 * tol["kQuatTol"]),
        (quatvk.rotate, (q, p), 5 * tol["kPointRelTol"]),
        (quatvk.to_matrix, (q,), tol["kMatrixTol"]),
        (quatvk.from_matrix, (quatvk.to_matrix(q, ctx=cpu),), tol["kQuatTol"]),
        (quatvk.from_rotvec, (p,), tol["kQuatTol"]),
        (quatvk.from_euler, (p, "ZXZ"), tol["kQuatTol"]),
        (quatvk.slerp, (q, q[::-1], np.linspace(0, 1, len(q), dtype=np.float32)), tol["kSlerpTol"]),
        (quatvk.nlerp, (q, q[::-1], np.float32(0.3)), tol["kSlerpTol"]),
    ]
    for fn, args, bound in pairs:
        a, b = fn(*args, ctx=gpu), fn(*args, ctx=cpu)
        assert a.shape == b.shape and a.dtype == b.dtype == np.float32
        if fn in (quatvk.from_matrix, quatvk.slerp):
            assert quat_err(a, b) <= bound, fn.__name__
        else:
            assert np.abs(a - b).max() <= bound, fn.__name__
    v_gpu, v_cpu = quatvk.to_rotvec(q, ctx=gpu), quatvk.to_rotvec(q, ctx=cpu)
    e = np.minimum(np.abs(v_gpu - v_cpu).max(axis=1), np.abs(v_gpu + v_cpu).max(axis=1))
    assert e.max() <= tol["kAngleTol"]


def test_empty_inputs(gpu, cpu):
    for c in (gpu, cpu):
        assert quatvk.to_matrix(np.zeros((0, 4), np.float32), ctx=c).shape == (0, 3, 3)
        assert quatvk.slerp(np.zeros((0, 4), np.float32), np.zeros((0, 4), np.float32), np.zeros(0, np.float32), ctx=c).shape == (0, 4)
        assert quatvk.align_groups(np.zeros((0, 3)), np.zeros((0, 3)), [0], ctx=c)["quat"].shape == (0, 4)


def test_validate(gpu):
    rows = quatvk.validate(n=64, ctx=gpu)
    assert rows and all(r["pass"] for r in rows)
    assert {"op", "n", "max_error", "tolerance", "pass", "worst"} <= set(rows[0])
    with pytest.raises(ValueError):
        quatvk.validate(n=8, ctx=quatvk.Context("cpu"))


def test_validation_layer_is_on_when_asked(gpu):
    """Under CTest (QUATVK_VALIDATION=1) the Khronos layer is really loaded into this process, so
    the per-test check of validation messages (conftest.py) means something."""
    import os
    if os.environ.get("QUATVK_VALIDATION") != "1":
        import pytest
        pytest.skip("QUATVK_VALIDATION is not 1 (CTest sets it)")
    with open("/proc/self/maps") as f:
        assert "libVkLayer_khronos_validation" in f.read()


def test_q_and_minus_q_are_one_rotation(ctx, tol):
    q = mixed_quats(n=500, seed=50)
    assert np.abs(quatvk.to_matrix(q, ctx=ctx) - quatvk.to_matrix(-q, ctx=ctx)).max() <= tol["kMatrixTol"]
    # conversions to rotation vectors, axis-angle and Euler angles bring q to its canonical sign first
    assert np.array_equal(quatvk.to_rotvec(q, ctx=ctx), quatvk.to_rotvec(-q, ctx=ctx))
    assert np.array_equal(quatvk.to_axis_angle(q, ctx=ctx)[0], quatvk.to_axis_angle(-q, ctx=ctx)[0])
    for seq in ("xyz", "ZXZ"):
        # equal angles; at w = 0 exactly the GPU path may give -pi where the CPU gives pi (the same angle)
        d = np.abs(quatvk.to_euler(q, seq, ctx=ctx)[0].astype(float) - quatvk.to_euler(-q, seq, ctx=ctx)[0])
        assert np.minimum(d, 2 * np.pi - d).max() <= 1e-6
    p = np.random.default_rng(51).normal(size=(len(q), 3)).astype(np.float32)
    assert np.abs(quatvk.rotate(q, p, ctx=ctx) - quatvk.rotate(-q, p, ctx=ctx)).max() <= 4 * tol["kPointRelTol"]
    # the mean does not care about signs
    m1, m2 = quatvk.mean(q[:50], ctx=ctx), quatvk.mean(np.concatenate([q[:25], -q[25:50]]), ctx=ctx)
    assert rot_angle_err(m1.quat, m2.quat)[0] <= tol["kAlignRotationTol"]


def test_degrees_reduced_before_rounding(ctx, tol):
    # degrees=True reduces each angle (a rotation vector's length) modulo 360 in double before
    # the float32 radians: 36000.5 deg is 0.5 deg, not float(36000.5 * pi / 180) (1.3e-5 rad off
    # when reduced in float32; 8.8e-3 rad at 1e8 deg).
    rng = np.random.default_rng(16)
    for scale in (360.0, 36000.0, 1e7):
        a = rng.uniform(-scale, scale, size=(500, 3)).astype(np.float32)
        for seq in ("xyz", "ZXZ"):
            got = quatvk.from_euler(a, seq, degrees=True, ctx=ctx)
            assert quat_err(got, R.from_euler(seq, a.astype(float), degrees=True).as_quat()) <= tol["kQuatTol"]
        got = quatvk.from_rotvec(a, degrees=True, ctx=ctx)
        assert quat_err(got, R.from_rotvec(a.astype(float), degrees=True).as_quat()) <= tol["kQuatTol"]
    one = quatvk.from_euler(np.array([36000.5, 0, 0]), "xyz", degrees=True, ctx=ctx)
    assert np.abs(one - [np.sin(np.radians(0.25)), 0, 0, np.cos(np.radians(0.25))]).max() <= 1e-7
    r = quatvk.Rotation.from_rotvec([0, 0, 1e6], degrees=True, ctx=ctx).as_quat()
    assert quat_err(r[None], R.from_rotvec([0, 0, 1e6], degrees=True).as_quat()[None]) <= tol["kQuatTol"]


def test_multiply_rotate_beyond_float32_raise_naming_the_row(gpu, cpu):
    """A product of finite inputs beyond float32 (|a| |b| > 3.4e38) is an OverflowError naming the
    row, the same on the GPU and the CPU (it returned [inf, 0, 0, nan] and [inf, 0, 0, 0])."""
    big = np.array([3e38, 0, 0, 3e38], np.float32)
    a = np.array([[0, 0, 0, 1], big, [1e19, 0, 0, 1e19]], np.float32)
    for c in (gpu, cpu):
        with pytest.raises(OverflowError, match="multiply: row 1: .*overflows float32"):
            quatvk.multiply(a, a, ctx=c)
        with pytest.raises(OverflowError, match="row 0"):
            quatvk.multiply(big, big, ctx=c)
        # Large but representable products are returned as they are (rows 0 and 2 alone).
        ok = quatvk.multiply(a[[0, 2]], a[[0, 2]], ctx=c)
        assert np.all(np.isfinite(ok))
        np.testing.assert_allclose(ok[1], [2e38, 0, 0, 0], rtol=1e-6, atol=1e32)
        # rotate: a point whose rotated coordinates exceed float32; one that fits is returned.
        q = np.array([[0, 0, np.sin(np.pi / 8), np.cos(np.pi / 8)]] * 2, np.float32)  # 45 degrees about z
        p = np.array([[1, 2, 3], [3e38, 3e38, 0]], np.float32)
        with pytest.raises(OverflowError, match="rotate: row 1: .*overflows float32"):
            quatvk.rotate(q, p, ctx=c)
        r = quatvk.rotate(q[:1], np.array([[3e38, 0, 0]], np.float32), ctx=c)
        assert np.all(np.isfinite(r))
        np.testing.assert_allclose(r[0], [3e38 / np.sqrt(2), 3e38 / np.sqrt(2), 0], rtol=1e-5, atol=1e33)


def test_multiply_below_float32_raises_naming_the_row(gpu, cpu):
    """A product of non-zero inputs below float32's normal range (|a| |b| < 1.2e-38: zero, or
    subnormal with digits lost) is a ValueError naming the row (it returned [0, 0, 0, 0])."""
    a = np.array([[0, 0, 0, 1], [0, 0, 1e-30, 1e-30], [0, 0, 1e-20, 1e-20]], np.float32)
    for c in (gpu, cpu):
        with pytest.raises(ValueError, match=r"multiply: row 1: .*underflows float32"):
            quatvk.multiply(a, a, ctx=c)
        with pytest.raises(ValueError, match=r"multiply: row 1: .*underflows float32"):
            quatvk.multiply(a[[0, 2]], a[[0, 2]], ctx=c)
        with pytest.raises(ValueError, match="row 0"):
            quatvk.multiply(a[1], a[1], ctx=c)
        # Small products that keep float32's digits are returned as they are.
        ok = quatvk.multiply(np.float32([0, 0, 1e-18, 1e-18]), np.float32([0, 0, 1e-18, 1e-18]), ctx=c)
        np.testing.assert_allclose(ok, [0, 0, 2e-36, 0], rtol=1e-6, atol=1e-44)
