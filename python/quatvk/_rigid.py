"""``quatvk.RigidTransform``: scipy 1.16's ``scipy.spatial.transform.RigidTransform`` on quatvk's
batched pose functions (``pose_apply``, ``pose_compose``, ``pose_inverse``, ``pose_to_matrix4`` ..., see
python/src/pose.cpp), so that ``from quatvk import RigidTransform`` can replace
``from scipy.spatial.transform import RigidTransform`` for batched work.
"""
import numbers

import numpy as np

from . import _quatvk as _q
from . import _scipy116 as _s116
from .rotation import Rotation
from .rotation import _real as _rotation_real

__all__ = ["RigidTransform"]

_MATRIX_SHAPE = "Expected `matrix` to have shape (4, 4), or (N, 4, 4), got {}."
# The largest |n| of `**` that one quatvk.pose_pow call takes (its t bound, slerp's kSlerpMaxT).
_MAX_POWER = 65536.0
_COUNT_MSG = ("Expected equal number of transforms in both or a single transform in either object, got {} "
              "transforms in first and {} transforms in second object.")


def _floats(a, name):
    """a as a float array (float32 and float64 kept, other real dtypes as float64); ValueError for
    complex data (numpy's cast would drop the imaginary parts), TypeError for non-numbers."""
    arr = np.asarray(a)
    if arr.dtype.kind == "c":
        raise ValueError(f"`{name}` is complex (dtype {arr.dtype}); pass real numbers")
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"`{name}` must be an array of real numbers, got dtype {arr.dtype}")
    return arr if arr.dtype in (np.float32, np.float64) else arr.astype(np.float64)


def _finite_rows(a, name, what):
    """ValueError naming the first item of a (N, ...) with a NaN or infinite value."""
    bad = ~np.all(np.isfinite(a.reshape(len(a), int(np.prod(a.shape[1:])))), axis=1)
    if np.any(bad):
        i = int(np.nonzero(bad)[0][0])
        raise ValueError(f"Expected `{name}` to be finite, got a non-finite value in {what} {i}: {a[i].tolist()}.")


def _check_last_rows(m3):
    ok = np.all(m3[:, 3, :] == np.array([0, 0, 0, 1]), axis=1)
    if not np.all(ok):
        i = int(np.nonzero(~ok)[0][0])
        raise ValueError(f"Expected last row of transformation matrix {i} to be exactly [0, 0, 0, 1], got "
                         f"{m3[i, 3, :]}.")


def _translations(translation):
    t = _floats(translation, "translation")
    if t.ndim not in (1, 2) or t.shape[-1] != 3:
        raise ValueError(f"Expected `translation` to have shape (3,), or (N, 3), got {t.shape}.")
    _finite_rows(t.reshape(-1, 3), "translation", "translation")
    return t


class RigidTransform:
    """Rigid transforms in 3 dimensions (rotation, then translation: p' = R p + t), scipy 1.16's API.

    Stored as a batch of float32 poses (x, y, z, w, tx, ty, tz): the rotation's unit quaternion
    (scalar last) and the translation. Every method is one or two batched library calls
    (quatvk.pose_*; composition also normalises the product's quaternions, as Rotation's does).

    RigidTransform(matrix, normalize=True, copy=True, *, ctx=None): matrix (4, 4) or (N, 4, 4), the
    last row exactly (0, 0, 0, 1). ``ctx`` (a quatvk.Context, None = the default) is used by this
    transform's methods and passed on to the transforms and rotations they return.

    Differences from scipy 1.16:

    - Data are float32 (scipy: float64): results (as_matrix, apply, translation ...) are float32
      arrays with float32 rounding, within the library's tolerances (2e-6 per quaternion or matrix
      component, relative to max(1, |x|) for translations and points; 4e-6 for exponential
      coordinates). ``repr`` shows the float32 matrices (a transform built from float64 data does
      not round-trip exactly through its repr).
    - ``copy`` is accepted and has no effect: the matrices are always converted to float32 poses,
      so a transform never shares the caller's array (scipy's ``copy=False`` does).
    - ``normalize=False`` still stores the rotation of the 3x3 part (a quaternion): quatvk cannot
      hold a matrix that is not a rotation. A 3x3 part that is not orthogonal gives the normalised
      quaternion of its raw entries (scipy 1.10's from_matrix rule; scipy 1.16 takes the nearest
      rotation by SVD: the same rotation for a rotation matrix, a different one otherwise).
    - Non-finite values raise ValueError naming the item (matrices, translations, exponential
      coordinates, dual quaternions; scipy computes with them). A 3x3 part with determinant <= 0
      raises scipy's ValueError with normalize=False too (the determinant of the float32 matrix;
      the last row must be exactly (0, 0, 0, 1) in the caller's dtype, as scipy's).
    - Quaternions of ``rotation``, ``as_components`` and ``as_dual_quat`` have the canonical sign
      (w >= 0); scipy's sign may differ (the same transform).
    - ``mean`` and ``approx_equal`` are provided (scipy 1.16's RigidTransform has neither): see
      their docstrings.
    """

    def __init__(self, matrix, normalize=True, copy=True, *, ctx=None):
        self._ctx = ctx
        m = _floats(matrix, "matrix")
        if m.ndim not in (2, 3) or m.shape[-2:] != (4, 4):
            raise ValueError(_MATRIX_SHAPE.format(m.shape))
        self._single = m.ndim == 2
        m3 = m.reshape(-1, 4, 4)
        if m3.dtype != np.float32:
            _check_last_rows(m3)  # exactly (0, 0, 0, 1) before the float32 rounding
        try:
            # the library checks the float32 matrices: finite, last row (0, 0, 0, 1), determinant > 0
            self._pose = _q.pose_from_matrix4(m3, ctx=ctx)
        except ValueError:
            _check_last_rows(m3)  # scipy's messages, where they apply
            _finite_rows(m3, "matrix", "transformation matrix")
            dets = np.linalg.det(m3[:, :3, :3].astype(np.float64))
            if np.any(dets <= 0):
                i = int(np.nonzero(dets <= 0)[0][0])
                raise ValueError("Non-positive determinant (left-handed or null coordinate frame) in rotation "
                                 f"matrix {i}: {m3[i, :3, :3]}.") from None
            raise

    @classmethod
    def _wrap(cls, pose, ctx, single=None):
        """A RigidTransform around a float32 pose array the library wrote (no copy, no checks)."""
        tf = cls.__new__(cls)
        tf._ctx = ctx
        tf._single = pose.ndim == 1 if single is None else single
        tf._pose = pose.reshape(-1, 7)
        return tf

    def _arg(self):
        return self._pose[0] if self._single else self._pose

    def _out(self, arr):
        return arr[0] if self._single else arr

    # ---- construction ---------------------------------------------------------------------------------

    @classmethod
    def from_matrix(cls, matrix, *, ctx=None):
        """From homogeneous matrices (4, 4) or (N, 4, 4) [R t; 0 0 0 1] (column vectors); the
        rotation part is made a rotation (see the class notes)."""
        return cls(matrix, normalize=True, copy=True, ctx=ctx)

    @classmethod
    def from_rotation(cls, rotation, *, ctx=None):
        """From a Rotation (single or a batch), without translation."""
        if not isinstance(rotation, Rotation):
            raise ValueError(f"Expected `rotation` to be a `Rotation` instance, got {type(rotation)}.")
        q = rotation._quat
        pose = np.zeros((len(q), 7), np.float32)
        pose[:, :4] = q
        return cls._wrap(pose, rotation._ctx if ctx is None else ctx, single=rotation.single)

    @classmethod
    def from_translation(cls, translation, *, ctx=None):
        """From translations (3,) or (N, 3), without rotation."""
        t = _translations(translation)
        t2 = t.reshape(-1, 3)
        pose = np.zeros((len(t2), 7), np.float32)
        pose[:, 3] = 1
        pose[:, 4:] = t2
        return cls._wrap(pose, ctx, single=t.ndim == 1)

    @classmethod
    def from_components(cls, translation, rotation, *, ctx=None):
        """From translations (3,) or (N, 3) and a Rotation: p' = rotation.apply(p) + translation
        (= from_translation(translation) * from_rotation(rotation)). Either may hold one item."""
        if not isinstance(rotation, Rotation):
            raise TypeError("`rotation` must be a Rotation instance.")
        t = _translations(translation)
        t2 = t.reshape(-1, 3)
        q = rotation._quat
        nt, nr = len(t2), len(q)
        if not (nt == 1 or nr == 1 or nt == nr):
            raise ValueError(_COUNT_MSG.format(nt, nr))
        n = nr if nt == 1 else nt
        pose = np.empty((n, 7), np.float32)
        pose[:, :4] = q
        pose[:, 4:] = t2
        return cls._wrap(pose, rotation._ctx if ctx is None else ctx, single=t.ndim == 1 and rotation.single)

    @classmethod
    def from_exp_coords(cls, exp_coords, *, ctx=None):
        """From exponential coordinates (6,) or (N, 6): the rotation vector, then v with t = J_l(rotvec) v
        (scipy's from_exp_coords; any angle)."""
        e = _floats(exp_coords, "exp_coords")
        if e.ndim not in (1, 2) or e.shape[-1] != 6:
            raise ValueError(f"Expected `exp_coords` to have shape (6,), or (N, 6), got {e.shape}.")
        _finite_rows(e.reshape(-1, 6), "exp_coords", "exponential coordinates")
        return cls._wrap(_q.pose_from_exp_coords(e, ctx=ctx), ctx)

    @classmethod
    def from_dual_quat(cls, dual_quat, *, scalar_first=False, ctx=None):
        """From dual quaternions (8,) or (N, 8) of any scale: the real part, then the dual part (x, y, z, w
        each; w, x, y, z with scalar_first=True). Normalised as scipy: r / |r|, and the dual part's
        component along r dropped; a zero real part is the identity rotation (scipy's rule)."""
        d = _floats(dual_quat, "dual_quat")
        if d.ndim not in (1, 2) or d.shape[-1] != 8:
            raise ValueError(f"Expected `dual_quat` to have shape (8,), or (N, 8), got {d.shape}.")
        _finite_rows(d.reshape(-1, 8), "dual_quat", "dual quaternion")
        zero = np.all(d.reshape(-1, 8)[:, :4] == 0, axis=1)
        if np.any(zero):
            d = np.array(d.reshape(-1, 8))
            d[zero, :4] = [1, 0, 0, 0] if scalar_first else [0, 0, 0, 1]
            d = d.reshape(np.shape(dual_quat))
        return cls._wrap(_q.pose_from_dual_quat(d, bool(scalar_first), ctx=ctx), ctx)

    @classmethod
    def identity(cls, num=None, *, ctx=None):
        """The identity transform, or num of them (num = 0: an empty batch)."""
        pose = np.zeros((1 if num is None else num, 7), np.float32)
        pose[:, 3] = 1
        return cls._wrap(pose, ctx, single=num is None)

    @classmethod
    def concatenate(cls, transforms):
        """One RigidTransform of all the given ones, in order (one RigidTransform: a copy of it)."""
        if isinstance(transforms, RigidTransform):
            return cls._wrap(transforms._pose.copy(), transforms._ctx, single=transforms._single)
        transforms = list(transforms)
        if not all(isinstance(x, RigidTransform) for x in transforms):
            raise TypeError("input must contain RigidTransform objects only")
        ctx = transforms[0]._ctx if transforms else None
        pose = np.concatenate([x._pose for x in transforms]) if transforms else np.zeros((0, 7), np.float32)
        return cls._wrap(pose, ctx, single=False)

    # ---- conversion -------------------------------------------------------------------------------------

    def as_matrix(self):
        """Homogeneous matrices (4, 4) or (N, 4, 4) [R t; 0 0 0 1], float32 (a new array)."""
        return _q.pose_to_matrix4(self._arg(), ctx=self._ctx)

    def as_components(self):
        """(translation (3,) or (N, 3), rotation): the transform is rotation, then translation."""
        return self.translation, self.rotation

    def as_exp_coords(self):
        """Exponential coordinates (6,) or (N, 6): the rotation vector (angle in [0, pi]), then
        J_l(rotvec)^-1 t (scipy's as_exp_coords)."""
        return _q.pose_to_exp_coords(self._arg(), ctx=self._ctx)

    def as_dual_quat(self, *, scalar_first=False):
        """Unit dual quaternions (8,) or (N, 8): the real part q (w >= 0), then 1/2 (t, 0) q; each
        x, y, z, w (w, x, y, z with scalar_first=True)."""
        return _q.pose_to_dual_quat(self._arg(), bool(scalar_first), ctx=self._ctx)

    @property
    def rotation(self):
        """The rotation part, a Rotation (single for a single transform; w >= 0)."""
        return Rotation._wrap(_s116.canonical(self._pose[:, :4]), self._ctx, single=self._single)

    @property
    def translation(self):
        """The translation part, (3,) or (N, 3) float32 (a new array)."""
        return self._out(self._pose[:, 4:].copy())

    @property
    def single(self):
        """Whether this holds one transform (unbatched) rather than a batch."""
        return self._single

    # ---- algebra -------------------------------------------------------------------------------------------

    def apply(self, vector, inverse=False):
        """Transformed vectors R v + t (R^T (v - t) with inverse=True): vector (3,) or (N, 3) with
        one transform, or N transforms with one vector or N vectors. The result is (3,) only for a
        single transform and a (3,) vector, else (N, 3)."""
        v = _floats(vector, "vector")
        if v.ndim not in (1, 2) or v.shape[-1] != 3:
            raise ValueError(f"Expected vector to have shape (N, 3), or (3,), got {v.shape}.")
        nv = 1 if v.ndim == 1 else len(v)
        nt = len(self._pose)
        if not (nt == 1 or nv == 1 or nt == nv):
            raise ValueError("Expected equal numbers of transforms and vectors, or a single transform, or a single "
                             f"vector, got {nt} transforms and {nv} vectors.")
        pose = self._arg()
        if not self._single:
            if nv == 1 and nt != 1:
                v = np.ascontiguousarray(np.broadcast_to(v.reshape(1, 3), (nt, 3)))
            elif v.ndim == 1:
                v = v.reshape(1, 3)
        fn = _q.pose_apply_inverse if inverse else _q.pose_apply
        return fn(pose, v, ctx=self._ctx)

    def inv(self):
        """The inverse transforms: rotation R^T, translation -R^T t."""
        return RigidTransform._wrap(_q.pose_inverse(self._arg(), ctx=self._ctx), self._ctx, single=self._single)

    def __mul__(self, other):
        """Composition: (p * q).apply(v) = p.apply(q.apply(v)); either side may hold one transform."""
        if not isinstance(other, RigidTransform):
            return NotImplemented
        n1, n2 = len(self._pose), len(other._pose)
        if not (n1 == 1 or n2 == 1 or n1 == n2):
            raise ValueError(_COUNT_MSG.format(n1, n2))
        pose = _q.pose_compose(self._pose, other._pose, ctx=self._ctx)
        # the product of two float32 unit quaternions is off the unit sphere by a few ulp; chains
        # (tf = tf * step) would compound it: normalised, as Rotation.__mul__ does
        pose[:, :4] = _q.normalize(pose[:, :4], ctx=self._ctx)
        return RigidTransform._wrap(pose, self._ctx, single=self._single and other._single)

    def __pow__(self, n, modulus=None):
        """The transform composed with itself n times, any real n, by screw motion:
        from_exp_coords(n * as_exp_coords()) (n = 0: identity, -1: inv(), 1: a copy), as scipy;
        quatvk.pose_pow for |n| <= 65536."""
        if modulus is not None:
            raise NotImplementedError("modulus not supported")
        p = _s116._exponent(n)
        if p is None:
            return NotImplemented
        if p == 0:
            pose = np.zeros_like(self._pose)
            pose[:, 3] = 1
        elif p == -1:
            return self.inv()
        elif p == 1:
            pose = self._pose.copy()
        elif abs(p) <= _MAX_POWER:
            pose = _q.pose_pow(self._pose, p, ctx=self._ctx)  # one batched call (screw motion)
        else:  # beyond pose_pow's range of t: the exponential coordinates scaled in float64
            e = _q.pose_to_exp_coords(self._pose, ctx=self._ctx).astype(np.float64)
            pose = _q.pose_from_exp_coords(e * p, ctx=self._ctx)
        return RigidTransform._wrap(pose, self._ctx, single=self._single)

    def mean(self, weights=None):
        """The mean transform (single): the rotation is Markley's mean of the rotations (as
        Rotation.mean(weights), w >= 0), the translation the weighted mean sum(w t) / sum(w) of the
        translations (in double): one call of quatvk.pose_mean. weights: (N,) >= 0, None = all 1.
        Not in scipy 1.16."""
        if not self._single and len(self._pose) == 0:
            raise ValueError("The mean of no transforms is undefined (the RigidTransform is empty).")
        n = len(self._pose)
        if weights is not None:
            weights = _rotation_real(weights, "weights")
            if weights.ndim != 1 or weights.shape[0] != n:
                raise ValueError(f"Expected `weights` to have shape ({n},), got {weights.shape}.")
            if np.any(weights < 0):
                raise ValueError("`weights` must be non-negative.")
        r = _q.pose_mean(self._pose, weights, ctx=self._ctx)  # weights finite and >= 0: ValueError
        if weights is not None and not weights.astype(np.float64).sum() > 0:
            raise ValueError("`weights` must have a positive sum.")
        return RigidTransform._wrap(r["pose"].astype(np.float32), self._ctx, single=True)

    def approx_equal(self, other, atol=None, rtol=None):
        """Whether the 4x4 matrices agree entry by entry within atol + rtol * |other's entry|
        (numpy.isclose's rule; defaults atol=1e-8, rtol=1e-5), compared in double from the float32
        matrices: bool for two single transforms, else (N,); either side may hold one transform.
        Two transforms computed separately differ by float32 rounding (about 1e-7), above the
        default atol: pass atol=1e-6 for those. Not in scipy 1.16."""
        if not isinstance(other, RigidTransform):
            raise TypeError(f"`other` must be a RigidTransform, got {type(other).__name__}")
        tols = []
        for name, value, default in (("atol", atol, 1e-8), ("rtol", rtol, 1e-5)):
            if value is None:
                tols.append(default)
                continue
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise TypeError(f"`{name}` must be a real number, got {type(value).__name__}")
            if not value >= 0:
                raise ValueError(f"`{name}` must be a non-negative number, got {value}")
            tols.append(float(value))
        n1, n2 = len(self._pose), len(other._pose)
        if not (n1 == 1 or n2 == 1 or n1 == n2):
            raise ValueError(_COUNT_MSG.format(n1, n2))
        a = _q.pose_to_matrix4(self._pose, ctx=self._ctx).astype(np.float64)
        b = _q.pose_to_matrix4(other._pose, ctx=self._ctx).astype(np.float64)
        result = np.all(np.abs(a - b) <= tols[0] + tols[1] * np.abs(b), axis=(1, 2))
        return bool(result[0]) if self._single and other._single else result

    # ---- container ------------------------------------------------------------------------------------------

    def __len__(self):
        if self._single:
            raise TypeError("Single transform has no len")
        return len(self._pose)

    def __getitem__(self, indexer):
        """tf[i] (a single transform), tf[slice], tf[boolean or integer array] (a batch): numpy's rules
        and IndexError."""
        if self._single:
            raise TypeError("Single transform is not subscriptable.")
        rows = np.arange(len(self._pose))[indexer]
        if rows.ndim > 1:
            raise ValueError(_MATRIX_SHAPE.format(rows.shape + (4, 4)))
        return RigidTransform._wrap(self._pose[rows], self._ctx, single=rows.ndim == 0)

    def __setitem__(self, indexer, value):
        """tf[indexer] = value (a RigidTransform; numpy's indexing and broadcasting). The poses are
        replaced by a modified copy: transforms that share them (copies) keep theirs."""
        if self._single:
            raise TypeError("Single transform is not subscriptable.")
        if not isinstance(value, RigidTransform):
            raise TypeError("value must be a RigidTransform object")
        pose = self._pose.copy()
        pose[indexer] = value._out(value._pose)
        self._pose = pose

    def __repr__(self):
        prefix = "quatvk.RigidTransform.from_matrix("
        m = repr(self.as_matrix()).splitlines()
        m[1:] = [" " * len(prefix) + line if line else line for line in m[1:]]
        return prefix + "\n".join(m) + ")"

    # Pickling keeps the poses (a Context cannot be pickled: the restored transform uses the default
    # context); copy.copy and copy.deepcopy keep the context (a device, shared, not copied).
    def __getstate__(self):
        return {"pose": self._pose, "single": self._single}

    def __setstate__(self, state):
        self._pose, self._single, self._ctx = state["pose"], state["single"], None

    def __copy__(self):
        return RigidTransform._wrap(self._pose, self._ctx, single=self._single)

    def __deepcopy__(self, memo):
        return RigidTransform._wrap(self._pose.copy(), self._ctx, single=self._single)
