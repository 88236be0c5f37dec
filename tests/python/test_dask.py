"""quatvk.dask on a real distributed.LocalCluster with 2 worker processes (not threads): a chunked
Dask array of quaternions converted and 10^5 groups aligned over several chunks, each result
equal bit for bit to the single-process call; each worker holds its own Context."""
import os
import time

import numpy as np
import pytest

import dask
import dask.array as da

import quatvk
import quatvk.dask as qd

distributed = pytest.importorskip("distributed")

# 10^7 quaternions: large enough for many chunks per worker, within the file's ~60 s budget on a
# 2-core machine (timings: docs/guide/python.md).
N_QUATS = int(os.environ.get("QUATVK_DASK_N", 10_000_000))
N_GROUPS = 100_000


def _worker_env():
    keys = ("VK_ICD_FILENAMES", "VK_DRIVER_FILES", "LP_NUM_THREADS", "QUATVK_VALIDATION", "QUATVK_DEVICE",
            "QUATVK_SYNC_VALIDATION", "PYTHONPATH", "VK_LAYER_PATH")
    return {k: os.environ[k] for k in keys if k in os.environ}


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                                       env=_worker_env(), memory_limit=0, silence_logs=40)
    c = distributed.Client(cluster)
    yield c
    # validation messages in the workers fail the run too
    counts = c.run(lambda: __import__("quatvk")._quatvk._validation_messages())
    c.close()
    cluster.close()
    assert sum(counts.values()) == 0, counts


def _worker_device(ctx_name=None):
    import os as _os
    import quatvk as q
    return _os.getpid(), q.Context().device["name"]


def test_workers_are_processes_with_their_own_device(client):
    info = client.run(_worker_device)
    pids = {pid for pid, _ in info.values()}
    assert len(info) == 2 and len(pids) == 2 and os.getpid() not in pids
    assert all(name == quatvk.Context().device["name"] for _, name in info.values())


def test_convert_many_quaternions_bit_for_bit(client):
    rng = np.random.default_rng(1)
    q = rng.standard_normal((N_QUATS, 4), dtype=np.float32)
    t0 = time.perf_counter()
    # the chunks go to the workers directly (not inside the graph)
    nchunks = 8
    bounds = np.linspace(0, N_QUATS, nchunks + 1).astype(int)
    futures = client.scatter([q[a:b] for a, b in zip(bounds[:-1], bounds[1:])])
    dq = da.concatenate([da.from_delayed(f, shape=(b - a, 4), dtype=np.float32)
                         for f, a, b in zip(futures, bounds[:-1], bounds[1:])])
    assert dq.numblocks[0] == nchunks
    v = qd.to_rotvec(dq)
    assert v.shape == (N_QUATS, 3) and v.dtype == np.float32
    got = v.compute()
    t1 = time.perf_counter()
    ref = quatvk.to_rotvec(q)
    assert np.array_equal(got, ref)
    where = client.who_has(futures)
    assert len({w for ws in where.values() for w in ws}) == 2  # both worker processes held chunks
    print(f"\ndask to_rotvec of {N_QUATS} quaternions on 2 worker processes: {t1 - t0:.1f} s (not a benchmark)")


def test_elementwise_broadcast_and_euler(client):
    q = np.random.default_rng(2).standard_normal((100_003, 4), dtype=np.float32)
    t = np.random.default_rng(3).uniform(size=len(q)).astype(np.float32)
    dq = da.from_array(q, chunks=30_001)
    dt = da.from_array(t, chunks=17_000)  # other chunks: rechunked to dq's
    s = qd.slerp(dq, q[5], dt).compute()
    assert np.array_equal(s, quatvk.slerp(q, q[5], t))
    ang, lock = qd.to_euler(dq, "ZXZ")
    ang, lock = dask.compute(ang, lock)
    ra, rl = quatvk.to_euler(q, "ZXZ")
    assert np.array_equal(ang, ra) and np.array_equal(lock, rl) and lock.dtype == np.bool_
    ax, an = dask.compute(*qd.to_axis_angle(dq))
    rax, ran = quatvk.to_axis_angle(q)
    assert np.array_equal(ax, rax) and np.array_equal(an, ran)
    assert np.array_equal(qd.multiply(dq, dq[::-1]).compute(), quatvk.multiply(q, q[::-1]))
    # any callable, with its item shape
    norms = qd.elementwise(lambda x, ctx: np.linalg.norm(quatvk.normalize(x, ctx=ctx), axis=1), dq, item_shape=(),
                           dtype=np.float32).compute()
    assert norms.shape == (len(q),)
    # a named device per worker: the CPU reference
    assert np.array_equal(qd.to_matrix(dq, device="cpu").compute(), quatvk.to_matrix(q, ctx=quatvk.Context("cpu")))


def test_align_groups_over_chunks_bit_for_bit(client):
    rng = np.random.default_rng(4)
    sizes = rng.integers(0, 24, size=N_GROUPS)
    off = np.concatenate([[0], np.cumsum(sizes)])
    n = int(off[-1])
    src = rng.standard_normal((n, 3), dtype=np.float32)
    rot = quatvk.Rotation.random(N_GROUPS, random_state=5)
    dst = (quatvk.rotate(np.repeat(rot.as_quat(), sizes, axis=0), src) + 2).astype(np.float32)
    dst += rng.normal(scale=1e-3, size=dst.shape).astype(np.float32)
    w = rng.uniform(0.1, 1, size=n).astype(np.float32)
    dsrc = da.from_array(src, chunks=(n // 7 + 1, 3))
    res = qd.align_groups(dsrc, da.from_array(dst, chunks=(n // 5, 3)), off, w)
    assert res["quat"].numblocks[0] >= 5
    got = dask.compute(res)[0]
    ref = quatvk.align_groups(src, dst, off, w)
    assert set(got) == set(ref)
    for k in ref:
        assert got[k].dtype == ref[k].dtype and np.array_equal(got[k], ref[k], equal_nan=k == "covariance"), k
    mq = rot.as_quat()
    mres = dask.compute(qd.mean_groups(np.repeat(mq, sizes, axis=0), off, points_per_chunk=n // 6))[0]
    mref = quatvk.mean_groups(np.repeat(mq, sizes, axis=0), off)
    for k in mref:
        assert np.array_equal(mres[k], mref[k]), k


def test_groups_never_split():
    off = np.array([0, 5, 5, 9, 20, 21, 40])
    cuts = qd._cuts(off, 7)
    assert cuts[0] == 0 and cuts[-1] == len(off) - 1 and np.all(np.diff(cuts) > 0)
    # chunk boundaries fall on group boundaries by construction
    assert set(off[cuts]) <= set(off)


@pytest.mark.parametrize("offsets", [[0, 2.5, 7], np.array([0.0, 3.0, 7.0]), [0, 3, 2, 7], [1, 3, 7], [0, 3, 6],
                                     [0, 3, 8], [0, -1, 7], [], [[0, 7]], [True, True]])
def test_group_offsets_checked_as_the_single_call(client, offsets):
    """The group helpers refuse what the single call refuses, with its exception and message (float
    offsets were truncated: [0, 2.5, 7] cut at 2)."""
    rng = np.random.default_rng(6)
    src = rng.standard_normal((7, 3), dtype=np.float32)
    q = quatvk.Rotation.random(7, random_state=7).as_quat()
    for helper, single, args in ((qd.align_groups, quatvk.align_groups, (src, src)),
                                 (qd.mean_groups, quatvk.mean_groups, (q,))):
        with pytest.raises(ValueError) as want:
            single(*args, offsets)
        for data in (args, tuple(da.from_array(a, chunks=(3,) + a.shape[1:]) for a in args)):
            with pytest.raises(ValueError) as got:
                helper(*data, offsets)
            assert str(got.value) == str(want.value)


def test_group_offsets_of_any_integer_type(client):
    rng = np.random.default_rng(8)
    q = quatvk.Rotation.random(9, random_state=9).as_quat()
    ref = quatvk.mean_groups(q, [0, 4, 9])
    for off in ([0, 4, 9], np.array([0, 4, 9], np.uint16), (0, 4, 9)):
        got = dask.compute(qd.mean_groups(da.from_array(q, chunks=(5, 4)), off, points_per_chunk=4))[0]
        for k in ref:
            assert np.array_equal(got[k], ref[k]), k
    src = rng.standard_normal((9, 3), dtype=np.float32)
    got = dask.compute(qd.align_groups(src, src + 1, np.array([0, 4, 9], np.int8)))[0]
    assert np.array_equal(got["quat"], quatvk.align_groups(src, src + 1, [0, 4, 9])["quat"])
