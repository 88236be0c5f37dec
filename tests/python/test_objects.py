"""The module's objects: no instance without its C++ object (cls.__new__(cls)), copies and pickles
of Rotation / Slerp / RotationSpline equal to the original, Context arguments and out-of-memory
conversions reported as what they are."""
import copy
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import quatvk
from quatvk import Rotation, RotationSpline, Slerp


def _extension_classes():
    ext = quatvk._quatvk
    return [v for v in vars(ext).values() if isinstance(v, type) and not issubclass(v, BaseException)]


def test_every_extension_class_refuses_or_initialises_new(gpu):
    classes = _extension_classes()
    assert {c.__name__ for c in classes} >= {"Context", "AlignResult", "MeanResult", "RotationSplines"}
    for cls in classes:
        if cls is quatvk.Context:
            continue
        # pybind11's default would give an object without its C++ part (uninitialised memory)
        with pytest.raises(TypeError, match=f"quatvk.{cls.__name__} objects cannot be created directly"):
            cls.__new__(cls)
        with pytest.raises(TypeError):
            cls()


def test_context_new_makes_a_whole_context(gpu):
    c = quatvk.Context.__new__(quatvk.Context)  # Context(): the default choice of device
    assert not c.is_cpu and c.device["name"] == gpu.device["name"]
    q = np.array([[0, 0, 0.6, 0.8]], np.float32)
    assert np.array_equal(quatvk.to_matrix(q, ctx=c), quatvk.to_matrix(q, ctx=gpu))
    cpu = quatvk.Context.__new__(quatvk.Context, "cpu")
    assert cpu.is_cpu and repr(cpu) == "quatvk.Context('cpu')"
    cpu.__init__()  # a second __init__ changes nothing
    assert cpu.is_cpu
    with pytest.raises(TypeError, match="must be quatvk.Context"):
        quatvk.Context.__new__(quatvk.AlignResult)
    with pytest.raises(TypeError):
        quatvk.Context.__new__(quatvk.Context, 1.5)

    class Sub(quatvk.Context):
        pass

    assert Sub("cpu").is_cpu and isinstance(Sub("cpu"), quatvk.Context)


@pytest.mark.parametrize("index", [10**30, 2**32, 2**63])
def test_context_index_out_of_range(index):
    with pytest.raises(ValueError, match=rf"^Context: device index {index} is out of range"):
        quatvk.Context(index)


def test_context_index_arguments(gpu):
    for bad in (-1, -10**30):
        with pytest.raises(ValueError, match=rf"^Context: device index must be >= 0, got {bad}$"):
            quatvk.Context(bad)
    for bad in (True, 1.0, b"cpu", [0]):
        with pytest.raises(TypeError, match="device must be None, a str or an int"):
            quatvk.Context(bad)
    with pytest.raises(quatvk.NoDeviceError):
        quatvk.Context(len(quatvk.devices()))
    assert quatvk.Context(np.int64(gpu.device["index"])).device["name"] == gpu.device["name"]


def test_conversion_out_of_memory_is_memory_error(cpu):
    huge = np.broadcast_to(np.array([0, 0, 0, 1], np.float64), (10**12, 4))  # 16 TB as float32
    with pytest.raises(MemoryError, match=r"^to_matrix: q: out of memory converting .*Unable to allocate"):
        quatvk.to_matrix(huge, ctx=cpu)
    with pytest.raises(MemoryError, match=r"^fit_rotation_splines: keys: out of memory"):
        quatvk.fit_rotation_splines([0, 2], [0.0, 1.0], huge)
    times = np.broadcast_to(np.array([0.5], np.float32), (10**12,))
    with pytest.raises(MemoryError, match=r"^sample_tracks: query_times: out of memory"):
        quatvk.sample_tracks([0, 2], [0.0, 1.0], huge[:2], [0, 10**12], times, ctx=cpu)
    # what numpy cannot convert at all is still a ValueError
    with pytest.raises(ValueError, match="not a numeric array"):
        quatvk.to_matrix([[1, 2, 3, "x"]], ctx=cpu)


def test_billion_rows_out_of_memory_in_a_limited_process():
    """The reported case: a 10^9-row broadcast input whose float32 copy (16 GB) cannot be allocated
    (here: a 4 GiB address-space limit) raises MemoryError, not a complaint about the values."""
    script = textwrap.dedent("""
        import resource, numpy as np, quatvk
        cpu = quatvk.Context("cpu")
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, resource.getrlimit(resource.RLIMIT_AS)[1]))
        q = np.broadcast_to(np.array([0.0, 0.0, 0.0, 1.0]), (10**9, 4))
        try:
            quatvk.to_matrix(q, ctx=cpu)
        except MemoryError as e:
            print("MemoryError", e)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("MemoryError to_matrix: q: out of memory"), (r.stdout, r.stderr)


def _same_rotation(a, b):
    assert a.single == b.single
    assert np.array_equal(a.as_quat(), b.as_quat())


def test_rotation_copy_and_pickle(cpu):
    r = Rotation.random(50, random_state=3, ctx=cpu)
    for other in (copy.copy(r), copy.deepcopy(r)):
        _same_rotation(other, r)
        assert other._ctx is cpu  # copies keep the context (a device is shared, not copied)
    d = copy.deepcopy(r)
    d._quat[0] = 0  # a deep copy owns its data
    assert not np.array_equal(d.as_quat(), r.as_quat())
    for proto in range(2, pickle.HIGHEST_PROTOCOL + 1):
        back = pickle.loads(pickle.dumps(r, protocol=proto))
        _same_rotation(back, r)
        assert back._ctx is None  # a Context is not pickled: the default context
        _same_rotation(pickle.loads(pickle.dumps(r[7], protocol=proto)), r[7])
    with pytest.raises(TypeError):
        pickle.dumps(cpu)


@pytest.mark.parametrize("kind", ["slerp", "spline"])
def test_interpolator_copy_and_pickle(kind, gpu):
    rng = np.random.default_rng(11)
    times = np.cumsum(rng.uniform(0.2, 1.0, size=9))
    keys = Rotation.random(9, random_state=12, ctx=gpu)
    f = Slerp(times, keys) if kind == "slerp" else RotationSpline(times, keys)
    t = np.concatenate([times, rng.uniform(times[0], times[-1], size=200)])
    if kind == "spline":
        t = np.concatenate([t, [times[0] - 3.0, times[-1] + 2.5]])
    ref = f(t)
    for g in (copy.copy(f), copy.deepcopy(f), pickle.loads(pickle.dumps(f)),
              pickle.loads(pickle.dumps(f, protocol=2))):
        assert type(g) is type(f)
        assert np.array_equal(g.times, f.times)
        _same_rotation(g(t), ref)
        _same_rotation(g(float(t[5])), f(float(t[5])))
        if kind == "spline":
            for order in (1, 2):
                assert np.array_equal(g(t, order), f(t, order))
    d = copy.deepcopy(f)
    d.times[0] = -1.0  # a deep copy owns its times
    assert f.times[0] == times[0]


def test_default_context_follows_quatvk_device_cpu():
    # As the CLI: QUATVK_DEVICE=cpu makes the default context the CPU reference.
    code = textwrap.dedent("""
        import quatvk
        print(quatvk.Context().policy, quatvk.Context("cpu").policy)
    """)
    env = dict(os.environ, QUATVK_DEVICE="cpu")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[:2] == ["cpu", "cpu"]
