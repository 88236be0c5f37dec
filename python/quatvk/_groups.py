"""Rotation groups and the reduction of rotations by symmetry, behind ``Rotation.create_group`` and
``Rotation.reduce`` (scipy 1.10's semantics).

The groups are built here in float64 as products of cyclic subgroups, then rounded to float32
once, canonical sign w >= 0 (for w == 0 the first non-zero of x, y, z positive):

- ``Cn``: the n rotations by 2 pi k / n about the axis;
- ``Dn``: Cn and the n half turns about the axes at angles pi k / n in the plane perpendicular
  to the axis (from the next coordinate axis, X -> Y -> Z -> X, towards the one after);
- ``T`` (12): the half turns about X, Y and Z (with the identity, the Klein four-group) times the
  turns by 0, 120 and 240 degrees about (1, 1, 1): the rotations of the tetrahedron
  (1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1);
- ``O`` (24): T and T times the quarter turn about Z: the rotations of the cube and of the
  octahedron (+-1, 0, 0), (0, +-1, 0), (0, 0, +-1);
- ``I`` (60): T times the five turns by 2 pi k / 5 about (0, 1, phi): the rotations of the
  icosahedron whose vertices are the cyclic permutations of (0, +-1, +-phi).

``T``, ``O`` and ``I`` do not depend on ``axis`` (as scipy's).
"""
import re

import numpy as np

from . import _quatvk as _q

_PERMITTED_AXES = ["x", "y", "z", "X", "Y", "Z"]
_NAME = re.compile(r"[CD][0-9]+", re.ASCII)


def _axis_angle(axis, angle):
    """(k, 4) quaternions x, y, z, w of the rotations by angles (k,) about the unit axis (3,)."""
    half = 0.5 * np.asarray(angle, np.float64).reshape(-1, 1)
    return np.concatenate([np.sin(half) * np.asarray(axis, np.float64), np.cos(half)], axis=1)


def _mul(a, b):
    """Hamilton products of every a[i] with every b[j], i-major: (len(a) * len(b), 4)."""
    a = a[:, None, :]
    b = b[None, :, :]
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    v = aw * bv + bw * av + np.cross(av, bv)
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate([v, w], axis=-1).reshape(-1, 4)


def _cyclic(n, axis):
    return _axis_angle(axis, 2 * np.pi * np.arange(n) / n)


def _canonical_float32(q):
    """Rounds exact zeros' noise, gives the canonical sign, float32 unit quaternions."""
    q = np.where(np.abs(q) < 1e-14, 0.0, q)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    first = np.where(q[:, 3] != 0, q[:, 3], np.where(q[:, 0] != 0, q[:, 0], np.where(q[:, 1] != 0, q[:, 1], q[:, 2])))
    q[first < 0] *= -1
    return np.ascontiguousarray(q, dtype=np.float32)


def _tetrahedral():
    klein = np.concatenate([[[0, 0, 0, 1.0]], _axis_angle([1, 0, 0], [np.pi]), _axis_angle([0, 1, 0], [np.pi]),
                            _axis_angle([0, 0, 1], [np.pi])])
    return _mul(klein, _cyclic(3, np.ones(3) / np.sqrt(3)))


def group_quats(group, axis="Z"):
    """The float32 (n, 4) quaternions of the named group (scipy's names and error messages)."""
    if not isinstance(group, str):
        raise ValueError("`group` argument must be a string")
    if not (isinstance(axis, str) and axis in _PERMITTED_AXES):
        raise ValueError("`axis` must be one of " + ", ".join(_PERMITTED_AXES))
    if group in ("I", "O", "T"):
        t = _tetrahedral()
        if group == "T":
            q = t
        elif group == "O":
            q = np.concatenate([t, _mul(t, _axis_angle([0, 0, 1], [np.pi / 2]))])
        else:
            phi = (1 + np.sqrt(5)) / 2
            q = _mul(t, _cyclic(5, np.array([0, 1, phi]) / np.sqrt(1 + phi * phi)))
        return _canonical_float32(q)
    if not _NAME.fullmatch(group):
        raise ValueError("`group` must be one of 'I', 'O', 'T', 'Dn', 'Cn'")
    n = int(group[1:])
    if n < 1:
        raise ValueError("Group order must be positive")
    a = "xyz".index(axis.lower())
    e = np.eye(3)
    q = _cyclic(n, e[a])
    if group[0] == "D":
        theta = np.pi * np.arange(n) / n
        axes = np.cos(theta)[:, None] * e[(a + 1) % 3] + np.sin(theta)[:, None] * e[(a + 2) % 3]
        flips = np.concatenate([axes, np.zeros((n, 1))], axis=1)  # half turns: w = 0
        q = np.concatenate([q, flips])
    return _canonical_float32(q)


def _side(rot, name):
    if rot is None:
        return np.array([[0, 0, 0, 1]], np.float32)
    if not hasattr(rot, "_quat"):
        raise TypeError(f"`{name}` must be a Rotation or None, got {type(rot).__name__}")
    if len(rot._quat) == 0:
        raise ValueError(f"`{name}` holds no rotations: at least one is needed (None for the identity)")
    return rot._quat


def reduce(p, left, right, return_indices):
    """Rotation.reduce: (reduced, left indices, right indices) or reduced (see rotation.py)."""
    if left is None and right is None:
        reduced = type(p)._wrap(p._quat.copy(), p._ctx, single=p._single, checked=getattr(p, "_checked", False))
        return (reduced, None, None) if return_indices else reduced
    lq, rq = _side(left, "left"), _side(right, "right")
    q, li, ri = _q.reduce_rotations(p._quat, lq, rq, ctx=p._ctx, _checked=getattr(p, "_checked", False))
    if p._single:
        q, li, ri = q[0], li[0], ri[0]
    reduced = type(p)._wrap(q, p._ctx, single=p._single)
    return (reduced, li, ri) if return_indices else reduced
