"""quatvk.skin (linear-blend and dual-quaternion skinning) against a float64 numpy reference
written here, on the GPU and on the CPU reference: shapes, dtypes, sign handling, bad input, and
a round trip through `quatvk skin`."""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quatvk

from conftest import ROOT, TOL


@pytest.fixture(params=["gpu", "cpu"])
def ctx(request, gpu, cpu):
    return gpu if request.param == "gpu" else cpu


def _mul(a, b):
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), aw * bw - np.sum(av * bv, -1, keepdims=True)], -1)


def _conj(q):
    return np.concatenate([-q[..., :3], q[..., 3:]], -1)


def _rotate(q, v):
    """q v q* for unit q (..., 4) and v (..., 3)."""
    p = np.concatenate([v, np.zeros(v.shape[:-1] + (1,))], -1)
    return _mul(_mul(q, p), _conj(q))[..., :3]


def reference(v, idx, w, t, method):
    """float64 skinning: v (V, 3), idx (V, K), w (V, K), t (C, B, 7) -> (C, V, 3)."""
    v, w, t = (np.asarray(a, np.float64) for a in (v, w, t))
    q = t[..., :4] / np.linalg.norm(t[..., :4], axis=-1, keepdims=True)  # (C, B, 4)
    tr = t[..., 4:]
    qk, tk = q[:, idx], tr[:, idx]  # (C, V, K, 4), (C, V, K, 3)
    if method == "lbs":
        vk = np.broadcast_to(v[None, :, None, :], tk.shape)
        return np.sum(w[None, :, :, None] * (_rotate(qk, vk) + tk), axis=2)
    dual = 0.5 * _mul(np.concatenate([tk, np.zeros(tk.shape[:-1] + (1,))], -1), qk)
    s = np.where(np.sum(qk * qk[:, :, :1], -1) < 0, -1.0, 1.0) * w[None]  # signs against column 0
    real = np.sum(s[..., None] * qk, 2)
    dual = np.sum(s[..., None] * dual, 2)
    n = np.linalg.norm(real, axis=-1, keepdims=True)
    real, dual = real / n, dual / n
    trans = 2 * _mul(dual, _conj(real))[..., :3]
    return _rotate(real, np.broadcast_to(v, real.shape[:-1] + (3,))) + trans


def rig(nv, k, nb, nc, seed):
    rng = np.random.default_rng(seed)
    v = rng.uniform(-1, 1, (nv, 3)).astype(np.float32)
    idx = rng.integers(0, nb, (nv, k))
    w = rng.uniform(0.05, 1, (nv, k))
    w = (w / w.sum(1, keepdims=True)).astype(np.float32)
    q = rng.normal(size=(nc, nb, 4))
    q *= rng.uniform(0.5, 2, (nc, nb, 1)) / np.linalg.norm(q, axis=-1, keepdims=True)
    t = np.concatenate([q, rng.uniform(-1, 1, (nc, nb, 3))], -1).astype(np.float32)
    return v, idx, w, t


def _err(got, want):
    return np.max(np.abs(got - want).max(-1) / np.maximum(1, np.linalg.norm(want, axis=-1)), initial=0)


@pytest.mark.parametrize("method", ["lbs", "dqs"])
@pytest.mark.parametrize("k", [1, 4, 8])
@pytest.mark.parametrize("nv", [0, 1, 65, 700])
def test_against_numpy(ctx, method, k, nv):
    v, idx, w, t = rig(nv, k, 11, 3, seed=nv * 10 + k)
    got = quatvk.skin(v, idx, w, t, method, ctx=ctx)
    assert got.dtype == np.float32 and got.shape == (3, nv, 3)
    assert _err(got, reference(v, idx, w, t, method)) <= TOL["kSkinRelTol"]
    one = quatvk.skin(v, idx, w, t[1], method=method, ctx=ctx)
    assert one.shape == (nv, 3)
    assert np.array_equal(one, got[1])


@pytest.mark.parametrize("method", ["lbs", "dqs"])
def test_dtypes(ctx, method):
    v, idx, w, t = rig(100, 4, 7, 2, seed=5)
    want = quatvk.skin(v, idx, w, t, method, ctx=ctx)
    for dt in (np.int8, np.uint8, np.int16, np.uint16, np.int32, np.uint32, np.int64, np.uint64):
        assert np.array_equal(quatvk.skin(v, idx.astype(dt), w, t, method, ctx=ctx), want), dt
    v64, w64, t64 = (a.astype(np.float64) for a in (v, w, t))
    assert np.array_equal(quatvk.skin(v64, idx, w64, t64, method, ctx=ctx), want)
    assert np.array_equal(quatvk.skin(v.tolist(), idx.tolist(), w.tolist(), t.tolist(), method, ctx=ctx), want)
    # non-contiguous inputs
    assert np.array_equal(quatvk.skin(np.asfortranarray(v), np.asfortranarray(idx), w, t, method, ctx=ctx), want)


def test_dqs_signs_and_collapse(ctx):
    v, idx, w, t = rig(200, 4, 5, 1, seed=9)
    want = quatvk.skin(v, idx, w, t, "dqs", ctx=ctx)
    t2 = t.copy()
    t2[0, [0, 2], :4] *= -1
    assert _err(quatvk.skin(v, idx, w, t2, "dqs", ctx=ctx), reference(v, idx, w, t, "dqs")[0]) <= TOL["kSkinRelTol"]
    assert _err(want, reference(v, idx, w, t, "dqs")[0]) <= TOL["kSkinRelTol"]
    # a twist of 180 degrees about x at half weight: LBS collapses onto the axis, DQS keeps radius 1
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.stack([np.zeros(16), np.cos(a), np.sin(a)], 1).astype(np.float32)
    bones = np.array([[0, 0, 0, 1, 0, 0, 0], [1, 0, 0, 0, 0, 0, 0]], np.float32)
    i2 = np.tile([0, 1], (16, 1))
    w2 = np.full((16, 2), 0.5, np.float32)
    assert np.linalg.norm(quatvk.skin(ring, i2, w2, bones, "lbs", ctx=ctx)[:, 1:], axis=1).max() <= 1e-6
    dqs = quatvk.skin(ring, i2, w2, bones, "dqs", ctx=ctx)
    assert np.allclose(np.linalg.norm(dqs[:, 1:], axis=1), 1, atol=1e-6)
    # the real parts' dot product is exactly 0 there: nothing flips, the blend turns by +90 degrees
    assert _err(dqs, reference(ring, i2, w2, bones[None], "dqs")[0]) <= TOL["kSkinRelTol"]
    assert np.allclose(dqs, np.stack([np.zeros(16), -np.sin(a), np.cos(a)], 1), atol=1e-6)


def test_bad_input(ctx):
    v, idx, w, t = rig(10, 3, 4, 1, seed=3)
    t = t[0]

    def bad(match, **kw):
        args = dict(vertices=v, bone_indices=idx, bone_weights=w, transforms=t)
        args.update(kw)
        with pytest.raises(ValueError, match=match):
            quatvk.skin(**args, ctx=ctx)

    w1 = w.copy()
    w1[6, 1] += 1e-4
    bad(r"bone_weights\[6\]` sums to", bone_weights=w1)
    w2 = w.copy()
    w2[2, 0] = np.nan
    bad(r"bone_weights\[2, 0\]` = nan", bone_weights=w2)
    i1 = idx.copy()
    i1[7, 2] = 4
    bad(r"bone_indices\[7, 2\]` = 4 is not a bone \(B = 4\)", bone_indices=i1)
    i2 = idx.copy()
    i2[5, 1] = -1
    bad(r"bone_indices\[5, 1\] = -1 is negative", bone_indices=i2)
    bad(r"bone_indices\[0, 0\] = 5000000000", bone_indices=np.full((10, 3), 5000000000, np.int64))
    bad(r"bone_indices must be integers", bone_indices=idx.astype(np.float64))
    t1 = t.copy()
    t1[2, :4] = 0
    bad(r"transforms\[2\]` \(character 0, bone 2\).*zero quaternion", transforms=t1)
    t2 = t.copy()
    t2[3, 5] = np.inf
    bad(r"transforms\[3\]`.*NaN or infinite", transforms=t2)
    v1 = v.copy()
    v1[9, 0] = np.nan
    bad(r"vertices\[9\]` = \(nan", vertices=v1)
    with pytest.raises(ValueError, match="unknown method 'lbx'"):
        quatvk.skin(v, idx, w, t, "lbx", ctx=ctx)
    bad(r"K = 9", bone_indices=np.zeros((10, 9), np.int64), bone_weights=np.full((10, 9), 1 / 9, np.float32))
    bad(r"K = 0", bone_indices=np.zeros((10, 0), np.int64), bone_weights=np.zeros((10, 0), np.float32))
    bad(r"transforms must have shape", transforms=t[:, :6])
    bad(r"vertices must have shape", vertices=v[:, :2])
    bad(r"bone_weights must have the shape", bone_weights=w[:, :2])
    bad(r"one row per vertex", bone_indices=idx[:9], bone_weights=w[:9])
    bad(r"no bones", transforms=np.zeros((0, 7), np.float32))


def _cli():
    b = os.environ.get("QUATVK_BINARY_DIR")
    build = Path(b) if b else ROOT / "build"
    exe = build / "quatvk"
    if not exe.is_file():
        pytest.skip("no quatvk binary (set QUATVK_BINARY_DIR to the build directory)")
    return exe


@pytest.mark.parametrize("method", ["lbs", "dqs"])
def test_cli_round_trip(tmp_path, method, gpu):
    exe = _cli()
    v, idx, w, t = rig(50, 4, 6, 2, seed=21)
    paths = {}
    for name, a in (("V", v), ("I", idx.astype(np.float64)), ("W", w), ("T", t.reshape(-1, 7))):
        paths[name] = tmp_path / f"{name}.npy"
        np.save(paths[name], a)
    out = tmp_path / "out.npy"
    r = subprocess.run([str(exe), "skin", "--vertices", str(paths["V"]), "--indices", str(paths["I"]), "--weights",
                        str(paths["W"]), "--transforms", str(paths["T"]), "--bones", "6", "--method", method,
                        "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = np.load(out)
    assert got.dtype == np.float32 and got.shape == (100, 3)
    assert np.array_equal(got.reshape(2, 50, 3), quatvk.skin(v, idx, w, t, method, ctx=gpu))
    before = out.read_bytes()
    # a bad weight row: exit 2 naming the file and row, the output left as it was
    w[3, 0] += 1e-3
    np.save(paths["W"], w)
    r = subprocess.run([str(exe), "skin", "--vertices", str(paths["V"]), "--indices", str(paths["I"]), "--weights",
                        str(paths["W"]), "--transforms", str(paths["T"]), "--bones", "6", "-o", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "W.npy:row 4" in r.stderr and "sum to" in r.stderr
    assert out.read_bytes() == before


def test_cli_errors_name_the_file(tmp_path):
    exe = _cli()
    v, idx, w, t = rig(6, 2, 3, 1, seed=22)
    i2 = idx.astype(np.float64)
    i2[4, 1] = 1.5
    files = {"V": v, "I": i2, "W": w, "T": t[0]}
    for name, a in files.items():
        np.save(tmp_path / f"{name}.npy", a)
    out = tmp_path / "out.npy"

    def run(**over):
        paths = {k: str(tmp_path / f"{k}.npy") for k in files}
        paths.update(over)
        return subprocess.run([str(exe), "skin", "--vertices", paths["V"], "--indices", paths["I"], "--weights",
                               paths["W"], "--transforms", paths["T"], "-o", str(out)], capture_output=True, text=True,
                              timeout=120)

    r = run()
    assert r.returncode == 2 and "I.npy:row 5, column 2" in r.stderr and "bone index 1.5" in r.stderr, r.stderr
    np.save(tmp_path / "I.npy", idx[:5].astype(np.float64))
    r = run()
    assert r.returncode == 2 and "I.npy has 5 rows" in r.stderr, r.stderr
    t0 = t[0].copy()
    t0[1, :4] = 0
    np.save(tmp_path / "T0.npy", t0)
    np.save(tmp_path / "I.npy", idx.astype(np.float64))
    r = run(T=str(tmp_path / "T0.npy"))
    assert r.returncode == 2 and "T0.npy:row 2" in r.stderr and "zero" in r.stderr, r.stderr
    assert not out.exists()
