"""scipy 1.16's additions to ``Rotation`` (the methods of quatvk.Rotation call these):
``from_quat(..., scalar_first=)``, ``as_quat(canonical=, scalar_first=)``, ``r ** p``,
``approx_equal``, ``random(..., rng=)``, ``from_davenport`` and ``as_davenport``.

Signatures, semantics, exception types and messages follow scipy 1.16's documentation; the data
stay float32 (see rotation.py). ``r ** p`` and ``from_davenport`` run on the library's kernels
(to_rotvec / from_rotvec, multiply); ``as_davenport`` has a kernel of its own (to_davenport).
"""
import numbers
import warnings

import numpy as np

from . import _quatvk as _q
from ._angles import angle_rows

_ORDER_MSG = ("order should be 'e'/'extrinsic' for extrinsic sequences or 'i'/'intrinsic' for intrinsic "
              "sequences, got {}")
_GIMBAL_MSG = ("Gimbal lock detected. Setting third angle to zero since it is not possible to uniquely "
               "determine all angles.")


def _floats(a, name):
    """a as a float64 array; ValueError / TypeError naming `name` for complex or non-numeric data."""
    arr = np.asarray(a)
    if arr.dtype.kind == "c":
        raise ValueError(f"`{name}` is complex (dtype {arr.dtype}); pass real numbers")
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"`{name}` must be an array of real numbers, got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.float64)


def _extrinsic(order):
    if isinstance(order, str):
        if order in ("e", "extrinsic"):
            return True
        if order in ("i", "intrinsic"):
            return False
    raise ValueError(_ORDER_MSG.format(order))


def _unit_axes(axes):
    """Normalised axes (k, 3); ValueError for a zero or non-finite axis (scipy would give NaN)."""
    norms = np.linalg.norm(axes, axis=1)
    bad = ~(np.isfinite(norms) & (norms > 0))
    if np.any(bad):
        i = int(np.nonzero(bad)[0][0])
        raise ValueError(f"`axes` must be finite vectors of non-zero length, got axes[{i}] = {axes[i].tolist()}")
    return axes / norms[:, None]


def _check_orthogonal(axes):
    if any(abs(float(np.dot(axes[i], axes[i + 1]))) >= 1e-7 for i in range(len(axes) - 1)):
        raise ValueError("Consecutive axes must be orthogonal.")


def _radians(a, degrees):
    """float64 angles in radians, reduced to [-pi, pi) (the same rotations; a float32 rotation vector
    of a reduced angle keeps its accuracy)."""
    if degrees:
        return np.deg2rad(np.remainder(a + 180.0, 360.0) - 180.0)
    return np.remainder(a + np.pi, 2 * np.pi) - np.pi


# ---- quaternion layout -------------------------------------------------------------------------------

def from_quat(cls, quat, scalar_first, ctx):
    q = np.asarray(quat)
    if q.dtype.kind == "c":
        raise ValueError(f"`quat` is complex (dtype {q.dtype}); pass real numbers")
    if scalar_first and q.ndim in (1, 2) and q.shape[-1] == 4:
        q = np.roll(q, -1, axis=-1)
    return cls(q, normalize=True, ctx=ctx)


def canonical(q):
    """q (N, 4) with scipy's canonical sign: w > 0, or for w == 0 the first non-zero of x, y, z > 0."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    flip = (w < 0) | ((w == 0) & ((x < 0) | ((x == 0) & ((y < 0) | ((y == 0) & (z < 0))))))
    out = q.copy()
    out[flip] = -out[flip]
    return out


def as_quat(rot, canonical_, scalar_first):
    q = canonical(rot._quat) if canonical_ else rot._quat.copy()
    if scalar_first:
        q = np.ascontiguousarray(np.roll(q, 1, axis=-1))
    return rot._out(q)


# ---- powers ----------------------------------------------------------------------------------------------

def _exponent(n):
    """n as a finite Python float; None where Python's `**` should say the types do not fit."""
    if isinstance(n, np.ndarray):
        if n.dtype.kind not in "biuf":
            return None
        if n.shape not in ((), (1,)):
            raise ValueError("Array exponent must be a scalar")
        n = n.reshape(())[()]
    if not isinstance(n, numbers.Real):
        return None
    p = float(n)
    if not np.isfinite(p):
        raise ValueError(f"The exponent `n` must be finite, got {p}")
    return p


def power(rot, n, modulus):
    if modulus is not None:
        raise NotImplementedError("modulus not supported")
    p = _exponent(n)
    if p is None:
        return NotImplemented
    cls, ctx, q = type(rot), rot._ctx, rot._quat
    if p == 0:
        out = np.zeros_like(q)
        out[:, 3] = 1
    elif p == -1:
        return rot.inv()
    elif p == 1:
        out = q.copy()
    else:
        v = _q.to_rotvec(q, ctx=ctx).astype(np.float64)
        # scipy's rule at a half turn (w == 0): the rotation vector keeps the stored sign of (x, y, z)
        # (to_rotvec gives the canonical one), so that r ** 0.5 turns the way scipy's does
        half = q[:, 3] == 0
        if np.any(half):
            s = np.sign(np.sum(v[half] * q[half, :3], axis=1))
            v[half] *= np.where(s < 0, -1.0, 1.0)[:, None]
        angle = np.linalg.norm(v, axis=1)
        scaled = p * angle
        # the angle p * |v| reduced modulo 2 pi in double (the same rotation): float32 keeps its accuracy
        reduced = np.remainder(scaled + np.pi, 2 * np.pi) - np.pi
        with np.errstate(invalid="ignore", divide="ignore"):
            k = np.where(angle > 0, reduced / np.where(angle > 0, angle, 1.0), 0.0)
        out = _q.from_rotvec(v * k[:, None], ctx=ctx)
    return cls._wrap(out, ctx, single=rot._single, checked=p != 1 or getattr(rot, "_checked", False))


# ---- comparison ----------------------------------------------------------------------------------------------

def approx_equal(rot, other, atol, degrees):
    from .rotation import Rotation  # noqa: PLC0415 (rotation.py imports this module)

    if not isinstance(other, Rotation):
        raise TypeError(f"`other` must be a Rotation, got {type(other).__name__}")
    if atol is None:
        if degrees:
            warnings.warn("atol must be set to use the degrees flag, defaulting to 1e-8 radians.", UserWarning,
                          stacklevel=3)
        atol = 1e-8
    else:
        if isinstance(atol, (bool, np.bool_)) or not isinstance(atol, numbers.Real):
            raise TypeError(f"`atol` must be a real number, got {type(atol).__name__}")
        atol = float(atol)
        if np.isnan(atol):
            raise ValueError("`atol` must be a number, got nan")
        if degrees:
            atol = np.deg2rad(atol)
    n1, n2 = len(rot._quat), len(other._quat)
    if not (n1 == 1 or n2 == 1 or n1 == n2):
        raise ValueError("Expected equal number of rotations in both or a single rotation in either object, got "
                         f"{n1} rotations in first and {n2} rotations in second object.")
    # the angle of other * self^-1, in double from the stored float32 quaternions (the float32 product
    # would carry ~1e-7 rad of rounding, above the default atol)
    a = rot._quat.astype(np.float64)
    b = other._quat.astype(np.float64)
    aw, av = a[:, 3:], a[:, :3]
    bw, bv = b[:, 3:], b[:, :3]
    w = bw * aw + np.sum(bv * av, axis=1, keepdims=True)
    v = aw * bv - bw * av - np.cross(bv, av)
    angles = 2 * np.arctan2(np.linalg.norm(v, axis=1), np.abs(w[:, 0]))
    result = angles < atol
    return result[0] if rot._single and other._single else result


# ---- random rotations --------------------------------------------------------------------------------------

def random(cls, num, random_state, rng, ctx):
    if rng is not None and random_state is not None:
        raise TypeError("random() got multiple values for argument now known as `rng`. Specify one of `rng` or "
                        "`random_state`.")
    if rng is not None:
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    elif random_state is None:
        gen = np.random.mtrand._rand
    elif isinstance(random_state, (int, np.integer)):
        gen = np.random.RandomState(random_state)
    else:
        gen = random_state
    sample = gen.normal(size=(num, 4) if num is not None else 4)
    return cls(sample, normalize=True, ctx=ctx)


# ---- Davenport angles ---------------------------------------------------------------------------------------

def _davenport_angles(angles, k):
    """Angles (N, k) float64 and whether one rotation was given (scipy's accepted shapes)."""
    a = _floats(angles, "angles")
    rows = angle_rows(a, k)
    if rows is None:
        raise ValueError(f"Expected `angles` to match number of axes, got {a.shape} angles and {k} axes "
                         f"(shape ({k},) or (N, {k}); for one axis also a float or (N,)).")
    a, single = rows
    if not np.all(np.isfinite(a)):
        i = int(np.nonzero(~np.all(np.isfinite(a), axis=1))[0][0])
        raise ValueError(f"`angles` must be finite, got {a[i].tolist()} in row {i}")
    return a, single


def from_davenport(cls, axes, order, angles, degrees, ctx):
    extrinsic = _extrinsic(order)
    ax = _floats(axes, "axes")
    if ax.ndim == 1:
        ax = ax.reshape(1, -1)
    if ax.ndim != 2 or ax.shape[1] != 3:
        raise ValueError("Axes must be vectors of length 3.")
    k = ax.shape[0]
    if not 1 <= k <= 3:
        raise ValueError(f"Expected up to 3 axes, got {k}")
    ax = _unit_axes(ax)
    _check_orthogonal(ax)
    a, single = _davenport_angles(angles, k)
    a = _radians(a, degrees)
    # one rotation about each axis (from_rotvec), composed by the library's product (Rotation.__mul__)
    r = None
    for i in range(k):
        ri = cls._wrap(_q.from_rotvec(a[:, i:i + 1] * ax[i], ctx=ctx), ctx, single=False)
        r = ri if r is None else (ri * r if extrinsic else r * ri)
    q = canonical(r._quat)  # w >= 0, as the library's other conversions to quaternions
    return cls._wrap(q[0] if single else q, ctx, single=single)


def as_davenport(rot, axes, order, degrees):
    extrinsic = _extrinsic(order)
    ax = _floats(axes, "axes")
    if ax.ndim == 0 or len(ax) != 3:
        raise ValueError(f"Expected 3 axes, got {ax.shape[0] if ax.ndim else ax.shape}.")
    if ax.ndim != 2 or ax.shape[1] != 3:
        raise ValueError("Axes must be vectors of length 3.")
    ax = _unit_axes(ax)
    _check_orthogonal(ax)
    angles, lock = _q.to_davenport(rot._arg(), np.ascontiguousarray(ax), "extrinsic" if extrinsic else "intrinsic",
                                   degrees=degrees, ctx=rot._ctx, _checked=getattr(rot, "_checked", False))
    if np.any(lock):
        warnings.warn(_GIMBAL_MSG, UserWarning, stacklevel=3)
    return angles
