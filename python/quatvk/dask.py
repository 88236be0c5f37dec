"""quatvk on Dask arrays: the same functions chunk by chunk, on one machine or a cluster.

Every helper builds a lazy Dask graph; each task calls one quatvk function on one chunk in the
worker process that runs it, with that process's own Context, created on first use (the
default context, whose device follows $QUATVK_DEVICE of the worker, or ``device=``). Results
are the same, bit for bit, as one call on the whole array in one process: the element-wise
functions compute each element on its own, and a group's alignment or mean does not depend on
how the groups are cut into calls. Groups are never split across chunks.

    import dask.array as da, quatvk.dask as qd
    q = da.from_array(big_quats, chunks=(1 << 20, 4))
    m = qd.to_matrix(q)                       # dask array (N, 3, 3), float32
    res = qd.align_groups(src, dst, offsets)  # dict of dask arrays, one entry per group
    m.compute(); dask.compute(res)

Arrays are chunked along the first axis only (other axes are made one chunk). Arguments that
are not Dask arrays (a single quaternion to broadcast, a scalar t, seq=, degrees=) go to every
chunk as they are.
"""
import operator

import numpy as np

import dask
import dask.array as da

import quatvk

# Output item shape (after the first axis) of each element-wise function: the library's catalog
# (quatvk.ELEMENTWISE), less the two that return a pair (their helpers below pack one array), plus
# slerp and nlerp.
_PAIRS = ("to_axis_angle", "to_euler")
_ITEM = {name: shape for name, shape in quatvk.ELEMENTWISE.items() if name not in _PAIRS}
_ITEM.update({"slerp": (4,), "nlerp": (4,)})

__all__ = ["elementwise", "align_groups", "mean_groups", "worker_context"] + list(quatvk.ELEMENTWISE) + ["slerp", "nlerp"]

_contexts = {}


def worker_context(device=None):
    """The Context of this process for `device` (None: the process's default context, whose
    device follows $QUATVK_DEVICE), created on first use and kept for the life of the process."""
    if device is None:
        return None
    ctx = _contexts.get(device)
    if ctx is None:
        ctx = _contexts[device] = quatvk.Context(device)
    return ctx


def _call(func, device, kwargs, *args):
    """Runs in the worker: one quatvk call on one chunk."""
    f = getattr(quatvk, func) if isinstance(func, str) else func
    return f(*args, ctx=worker_context(device), **kwargs)


def _euler_packed(q, seq, degrees, ctx):
    angles, lock = quatvk.to_euler(q, seq, degrees=degrees, ctx=ctx)
    return np.concatenate([angles, lock[:, None].astype(np.float32)], axis=1)


def _rows(x):
    """A Dask array chunked along axis 0 only."""
    if x.ndim > 1 and any(len(c) > 1 for c in x.chunks[1:]):
        x = x.rechunk({i: -1 for i in range(1, x.ndim)})
    return x


def elementwise(func, *args, item_shape=None, dtype=np.float32, device=None, **kwargs):
    """Applies an element-wise function chunk by chunk (``map_blocks``).

    func: the name of a quatvk function ("to_matrix", "slerp", ...) or any callable
    ``f(*chunks, ctx=..., **kwargs)`` returning one row per input row (then give item_shape,
    the output's shape after the first axis, and dtype). Dask arrays among args must have the
    same number of rows; they are rechunked to the chunks of the first one. Other args are
    passed to every chunk unchanged (broadcast).
    """
    if item_shape is None:
        if not isinstance(func, str) or func not in _ITEM:
            raise ValueError("elementwise: give item_shape= for a function quatvk.dask does not know")
        item_shape = _ITEM[func]
    arrays = [i for i, a in enumerate(args) if isinstance(a, da.Array)]
    if not arrays:
        raise ValueError("elementwise: at least one argument must be a dask array")
    first = _rows(args[arrays[0]])
    n = first.shape[0]
    chunks0 = first.chunks[0]
    blocks = list(args)
    for i in arrays:
        a = _rows(args[i])
        if a.ndim == 0 or a.shape[0] != n:
            raise ValueError(f"elementwise: argument {i} has {a.shape[0] if a.ndim else 0} rows, expected {n}")
        if a.chunks[0] != chunks0:
            a = a.rechunk({0: chunks0})
        blocks[i] = a
    # map_blocks aligns dask arrays by block; non-dask arguments are passed through.
    fixed = {i: a for i, a in enumerate(blocks) if i not in arrays}

    def run(*chunks):
        it = iter(chunks)
        call_args = [fixed[i] if i in fixed else next(it) for i in range(len(blocks))]
        return _call(func, device, kwargs, *call_args)

    # map_blocks aligns arrays of different ndim by their trailing axes: give every dask argument
    # the same ndim (trailing axes of length 1), removed again inside the task.
    ndim_in = max(blocks[i].ndim for i in arrays)
    orig_ndim = {i: blocks[i].ndim for i in arrays}
    dask_args = [blocks[i].reshape(blocks[i].shape + (1,) * (ndim_in - blocks[i].ndim)) for i in arrays]

    def run_squeezed(*chunks):
        return run(*[c.reshape(c.shape[:orig_ndim[i]]) for c, i in zip(chunks, arrays)])

    out_chunks = (chunks0,) + tuple((s,) for s in item_shape)
    ndim_out = 1 + len(item_shape)
    extra = {}
    if ndim_out > ndim_in:
        extra["new_axis"] = list(range(ndim_in, ndim_out))
    elif ndim_out < ndim_in:
        extra["drop_axis"] = list(range(ndim_out, ndim_in))
    name = func if isinstance(func, str) else getattr(func, "__name__", "fn")
    return da.map_blocks(run_squeezed, *dask_args, dtype=dtype, chunks=out_chunks, name=f"quatvk-{name}", **extra)


def _unary(name):
    def f(x, *, device=None, **kwargs):
        return elementwise(name, x, device=device, **kwargs)
    f.__name__ = name
    f.__doc__ = f"quatvk.{name} chunk by chunk on a Dask array (see quatvk.{name})."
    return f


def from_euler(angles, seq, degrees=False, *, device=None):
    """quatvk.from_euler chunk by chunk."""
    return elementwise("from_euler", angles, seq=seq, degrees=degrees, device=device)


def multiply(a, b, *, device=None):
    """quatvk.multiply chunk by chunk (either side may be a single numpy quaternion)."""
    return elementwise("multiply", a, b, device=device)


def rotate(q, points, *, device=None):
    """quatvk.rotate chunk by chunk (q may be a single numpy quaternion)."""
    return elementwise("rotate", q, points, device=device)


def pose_apply(pose, points, *, device=None):
    """quatvk.pose_apply chunk by chunk (pose may be a single numpy pose)."""
    return elementwise("pose_apply", pose, points, device=device)


def pose_apply_inverse(pose, points, *, device=None):
    """quatvk.pose_apply_inverse chunk by chunk (pose may be a single numpy pose)."""
    return elementwise("pose_apply_inverse", pose, points, device=device)


def pose_compose(a, b, *, device=None):
    """quatvk.pose_compose chunk by chunk (either side may be a single numpy pose)."""
    return elementwise("pose_compose", a, b, device=device)


def slerp(q0, q1, t, *, device=None):
    """quatvk.slerp chunk by chunk (any of q0, q1, t may be a single value)."""
    return elementwise("slerp", q0, q1, t, device=device)


def nlerp(q0, q1, t, *, device=None):
    """quatvk.nlerp chunk by chunk."""
    return elementwise("nlerp", q0, q1, t, device=device)


def _axis_angle_packed(q, ctx):
    axis, angle = quatvk.to_axis_angle(q, ctx=ctx)
    return np.concatenate([axis, angle[:, None]], axis=1)


def to_axis_angle(q, *, device=None):
    """(axis, angle) as Dask arrays (N, 3) and (N,), from one chunked call."""
    packed = elementwise(_axis_angle_packed, q, item_shape=(4,), device=device)
    return packed[:, :3], packed[:, 3]


def to_euler(q, seq, degrees=False, *, device=None):
    """(angles, gimbal) as Dask arrays (N, 3) float32 and (N,) bool, from one chunked call."""
    packed = elementwise(_euler_packed, q, seq, degrees, item_shape=(4,), device=device)
    return packed[:, :3], packed[:, 3].astype(bool)


# Every other element-wise function of the catalog takes one array: x -> elementwise(name, x).
for _name in quatvk.ELEMENTWISE:
    if _name not in globals():
        globals()[_name] = _unary(_name)


# ---- groups ---------------------------------------------------------------------------------------------

def _cuts(offsets, points_per_chunk):
    """Group indices where chunks start: whole groups, about points_per_chunk points each."""
    total = int(offsets[-1])
    g = len(offsets) - 1
    targets = np.arange(points_per_chunk, total, points_per_chunk)
    cuts = np.searchsorted(offsets, targets, side="left")
    cuts = np.unique(np.concatenate([[0], cuts, [g]]))
    return cuts


def _as_rows(x, chunks):
    if isinstance(x, da.Array):
        return _rows(x).rechunk({0: chunks})
    return da.from_array(np.asarray(x), chunks=(chunks,) + tuple((s,) for s in np.shape(x)[1:]))


# quatvk.align_groups on the GPU gives a group bitwise the same result wherever the group sits
# in the call only if its first point's index is the same modulo 4 (measured on lavapipe: the
# kernel reads points in fours); a chunk whose first point is not at a multiple of 4 is given
# that many zero points as a leading dummy group, whose result is dropped. mean_groups and the
# element-wise functions do not depend on the position.
_ALIGN_POINTS = 4


def _groups(func, point_args, offsets, weights, points_per_chunk, device, kwargs, fields, pad_to=1):
    rows = point_args[0].shape[0]
    for a in point_args[1:]:
        if a.shape[0] != rows:
            raise ValueError(f"{func}: the point arrays have {rows} and {a.shape[0]} rows")
    if not isinstance(rows, (int, np.integer)) or isinstance(rows, bool):  # nan: unknown chunk sizes
        raise ValueError(f"{func}: the number of rows must be known (dask: compute_chunk_sizes())")
    # the single call's own check and message (integers only, 0 .. rows, non-decreasing)
    offsets = quatvk._quatvk._check_offsets(offsets, int(rows), func)
    if points_per_chunk is None:
        first = point_args[0]
        points_per_chunk = first.chunksize[0] if isinstance(first, da.Array) else 1 << 20
    cuts = _cuts(offsets, max(1, int(points_per_chunk)))
    sizes = tuple(int(s) for s in np.diff(offsets[cuts]))
    sizes = sizes if sizes else (0,)
    blocks = [_as_rows(a, sizes).to_delayed().ravel() for a in point_args]
    wblocks = _as_rows(weights, sizes).to_delayed().ravel() if weights is not None else [None] * len(sizes)
    out = {k: [] for k in fields}
    call = dask.delayed(_group_call, pure=True)
    for i in range(len(cuts) - 1):
        g0, g1 = int(cuts[i]), int(cuts[i + 1])
        local = (offsets[g0:g1 + 1] - offsets[g0]).astype(np.int64)
        pad = int(offsets[g0]) % pad_to
        part = call(func, device, kwargs, local, pad, wblocks[i], *[b[i] for b in blocks])
        for k, (tail, dtype) in fields.items():
            item = dask.delayed(operator.getitem, pure=True)(part, k)
            out[k].append(da.from_delayed(item, shape=(g1 - g0,) + tail, dtype=dtype))
    return {k: (da.concatenate(v) if v else da.zeros((0,) + fields[k][0], dtype=fields[k][1])) for k, v in out.items()}


def _group_call(func, device, kwargs, local_offsets, pad, weights, *blocks):
    f = getattr(quatvk, func)
    if pad:
        blocks = [np.concatenate([np.zeros((pad,) + b.shape[1:], np.float32), np.asarray(b, np.float32)]) for b in blocks]
        if weights is not None:
            weights = np.concatenate([np.zeros(pad, np.float32), np.asarray(weights, np.float32)])
        local_offsets = np.concatenate([[0], local_offsets + pad])
    out = f(*blocks, local_offsets, weights, ctx=worker_context(device), **kwargs)
    return {k: v[1:] for k, v in out.items()} if pad else out


def align_groups(src, dst, offsets, weights=None, scale=False, *, robust=None, threshold=None, points_per_chunk=None,
                 device=None):
    """quatvk.align_groups over chunks of whole groups.

    src, dst: (N, 3) numpy or Dask arrays; offsets: (G + 1,) numpy CSR offsets (known on the
    client: they decide the chunks); weights: None or (N,). Chunks hold whole groups, about
    points_per_chunk points each (default: src's chunk size, or 2^20). Returns a dict of Dask
    arrays as quatvk.align_groups: quat (G, 4), translation (G, 3), scale, rmsd (G,), flags (G,),
    covariance (G, 6, 6). robust, threshold: as quatvk.align_groups (the per-group fields only; the
    per-point inliers and weights are not returned here).
    """
    kwargs = {"scale": scale}
    if robust is not None or threshold is not None:
        kwargs.update(robust=robust, threshold=threshold)
    fields = {"quat": ((4,), np.float64), "translation": ((3,), np.float64), "scale": ((), np.float64),
              "rmsd": ((), np.float64), "flags": ((), np.uint32), "covariance": ((6, 6), np.float64)}
    return _groups("align_groups", [src, dst], offsets, weights, points_per_chunk, device, kwargs, fields,
                   pad_to=_ALIGN_POINTS)


def mean_groups(q, offsets, weights=None, *, points_per_chunk=None, device=None):
    """quatvk.mean_groups over chunks of whole groups (see align_groups). Returns a dict of Dask
    arrays: quat (G, 4), weight (G,), flags (G,)."""
    fields = {"quat": ((4,), np.float64), "weight": ((), np.float64), "flags": ((), np.uint32)}
    return _groups("mean_groups", [q], offsets, weights, points_per_chunk, device, {}, fields)
