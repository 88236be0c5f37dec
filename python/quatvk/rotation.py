"""``quatvk.Rotation``, ``quatvk.Slerp`` and ``quatvk.RotationSpline``: scipy.spatial.transform's
classes (scipy 1.10 API) on quatvk's batched calls, so that ``from quatvk import Rotation, Slerp, RotationSpline`` can replace
``from scipy.spatial.transform import Rotation, Slerp, RotationSpline`` for batched work.

A Rotation holds a batch of float32 unit quaternions (x, y, z, w) and an optional Context; every
method is one batched library call (``apply(..., inverse=True)`` is two: conjugate, rotate;
``as_mrp``, item assignment and align_vectors' rmsd and sensitivity are host arithmetic).
Differences from scipy (see docs/guide/python.md):

- Data are float32 (scipy: float64); results carry float32 rounding, within the library's
  tolerances (2e-6 per quaternion or matrix component, 4e-6 rad per angle).
- ``from_matrix``, ``from_rotvec``, ``from_euler``, ``from_davenport``, ``mean``, ``align_vectors``
  and ``r ** p`` (p other than 0, 1, -1) give the canonical sign w >= 0; scipy's sign may differ
  (the same rotation). ``from_quat``, ``inv``, ``*`` and ``Slerp`` keep the signs as scipy does.
- ``from_matrix`` of a matrix that is not a rotation gives scipy's rotation of it (scipy 1.10's
  normalised quaternion of the raw entries), computed from the float32 matrix.
- Gimbal lock in ``as_euler`` is detected within 1e-6 rad (scipy: 1e-7), with scipy's warning
  and rule (third angle 0). Gimbal lock in ``as_davenport`` likewise; its axes check is
  |n1 . n2|, |n2 . n3| < 1e-7 (scipy 1.16 tests the signed dot products there).
- ``approx_equal`` compares in double from the stored float32 quaternions: two rotations computed
  separately differ by float32 rounding (about 1e-7 rad), above the default atol of 1e-8 rad.
- ``reduce`` gives w >= 0 (scipy: the product's sign); ties are broken by a rule of its own (the
  first pair in l-major order within 2e-6 of the largest |w|). ``create_group``'s elements come
  in an order of their own (the same rotations as scipy's).
- scipy 1.16's ``from_quat(scalar_first=)``, ``as_quat(canonical=, scalar_first=)``, ``r ** p``,
  ``approx_equal``, ``random(rng=)``, ``from_davenport`` and ``as_davenport`` are provided
  (python/quatvk/_scipy116.py).
- Not provided: ``RotationSpline.interpolator`` (a PPoly in scipy; quatvk keeps
  the fit in a RotationSplines).
- ``RotationSpline`` raises ValueError for a NaN query time (scipy returns NaN).
"""
import copy
import warnings

import numpy as np

from . import _groups
from ._angles import angle_rows
from . import _quatvk as _q
from . import _scipy116 as _s116
from ._align_stats import align_stats as _align_stats
from . import _mrp

__all__ = ["Rotation", "Slerp", "RotationSpline"]

_AXES = "xyz"


def _real(a, name, dtype=None):
    """np.asarray(a, dtype) that refuses complex data: numpy's cast to float drops the imaginary
    parts with only a warning (a wrong answer with success)."""
    arr = np.asarray(a)
    if arr.dtype.kind == "c":
        raise ValueError(f"`{name}` is complex (dtype {arr.dtype}); pass real numbers")
    return arr if dtype is None else np.asarray(arr, dtype=dtype)


def _check_seq(seq, need3=False):
    if not isinstance(seq, str) or not 1 <= len(seq) <= 3:
        raise ValueError(f"Expected axis specification to be a non-empty string of upto 3 characters, got {seq}")
    if need3 and len(seq) != 3:
        raise ValueError(f"Expected 3 axes, got {seq}.")
    if not (set(seq) <= set("xyz") or set(seq) <= set("XYZ")):
        raise ValueError(f"Expected axes from `seq` to be from ['x', 'y', 'z'] or ['X', 'Y', 'Z'], got {seq}")
    if any(a == b for a, b in zip(seq, seq[1:])):
        raise ValueError(f"Expected consecutive axes to be different, got {seq}")


def _next_axis(low):
    last = low[-1]
    for a in _AXES:
        if a != last and a not in low:
            return a
    return next(a for a in _AXES if a != last)


def _pad(seq):
    """A 1- or 2-axis sequence as a 3-axis one whose extra angles are 0 (the same rotation)."""
    low = seq.lower()
    while len(low) < 3:
        low += _next_axis(low)
    return low.upper() if seq.isupper() else low


def _checked(r):
    """Whether r's quaternions are known finite and non-zero (see Rotation._wrap)."""
    return getattr(r, "_checked", False)


class Rotation:
    """Rotations in 3 dimensions, a batch of float32 unit quaternions (scipy 1.10's API).

    Rotation(quat, normalize=True, copy=True, *, ctx=None): quat (4,) or (N, 4), x, y, z, w.
    ``ctx`` (a quatvk.Context, None = the default) is used by this rotation's methods and passed
    on to the rotations they return.
    """

    def __init__(self, quat, normalize=True, copy=True, *, ctx=None):
        self._ctx = ctx
        q = _real(quat, "quat")
        if q.ndim not in (1, 2) or q.shape[-1] != 4:
            raise ValueError(f"Expected `quat` to have shape (4,) or (N x 4), got {q.shape}.")
        self._single = q.ndim == 1
        if normalize:
            q = _q.normalize(q, ctx=ctx)  # ValueError for zero, NaN or infinite quaternions
        else:
            q = np.array(q, dtype=np.float32, copy=copy, order="C")
        self._quat = q.reshape(-1, 4)
        self._checked = bool(normalize)  # see _wrap

    @classmethod
    def _wrap(cls, quat, ctx, single=None, checked=True):
        """A Rotation around a float32 array the library wrote (no copy, no normalisation). checked:
        the quaternions are known finite and non-zero (written by the library from checked input, or
        taken from a checked Rotation); the library's functions then skip their value scan of them
        (_checked=True). False where they may hold what Rotation(q, normalize=False) was given."""
        r = cls.__new__(cls)
        r._ctx = ctx
        r._checked = checked
        r._single = quat.ndim == 1 if single is None else single
        r._quat = quat.reshape(-1, 4)
        return r

    def _out(self, arr):
        """An unbatched result for a single rotation."""
        return arr[0] if self._single else arr

    def _arg(self):
        return self._quat[0] if self._single else self._quat

    # ---- construction ---------------------------------------------------------------------------

    @classmethod
    def from_quat(cls, quat, *, scalar_first=False, ctx=None):
        """From quaternions (4,) or (N, 4), scalar last (w, x, y, z if scalar_first); normalised (the sign
        is kept)."""
        return _s116.from_quat(cls, quat, scalar_first, ctx)

    @classmethod
    def from_matrix(cls, matrix, *, ctx=None):
        """From matrices (3, 3) or (N, 3, 3) (w >= 0): scipy's rotation of any finite matrix (a
        rotation's own, else scipy 1.10's normalised Shepperd quaternion of the raw entries; see
        quatvk.from_matrix(any_matrix=True)). NaN or infinite entries raise ValueError."""
        m = np.asarray(matrix)
        if m.ndim not in (2, 3) or m.shape[-2:] != (3, 3):
            raise ValueError(f"Expected `matrix` to have shape (3, 3), or (N, 3, 3), got {m.shape}")
        return cls._wrap(_q.from_matrix(m, any_matrix=True, ctx=ctx), ctx)

    @classmethod
    def from_rotvec(cls, rotvec, degrees=False, *, ctx=None):
        """From rotation vectors (3,) or (N, 3), radians unless degrees=True (w >= 0)."""
        v = np.asarray(rotvec)
        if v.ndim not in (1, 2) or v.shape[-1] != 3:
            raise ValueError(f"Expected `rot_vec` to have shape (3,) or (N, 3), got {v.shape}")
        return cls._wrap(_q.from_rotvec(v, degrees=degrees, ctx=ctx), ctx)

    @classmethod
    def from_mrp(cls, mrp, *, ctx=None):
        """From modified Rodrigues parameters (3,) or (N, 3), any finite p; scipy's sign (w < 0
        beyond 180 degrees, |p| > 1). NaN or infinity raise ValueError."""
        return cls._wrap(_mrp.quat_from_mrp(_real(mrp, "mrp"), ctx), ctx)

    @classmethod
    def from_euler(cls, seq, angles, degrees=False, *, ctx=None):
        """From Euler angles, scipy's sequences: 1 to 3 axes, 'xyz' extrinsic, 'XYZ' intrinsic
        (w >= 0). angles: float / (N,) / (N, 1) for one axis, (k,) or (N, k) for k axes."""
        _check_seq(seq)
        k = len(seq)
        a = _real(angles, "angles")
        if a.dtype != np.float32:
            a = a.astype(np.float64)
        rows = angle_rows(a, k)
        if rows is None:
            raise ValueError(f"Expected angles to have shape (N, {k}) or ({k},) for a {k}-axis sequence, got {a.shape}.")
        a, single = rows
        if k < 3:
            a = np.concatenate([a, np.zeros((a.shape[0], 3 - k), a.dtype)], axis=1)
            seq = _pad(seq)
        q = _q.from_euler(a, seq, degrees=degrees, ctx=ctx)
        return cls._wrap(q[0] if single else q, ctx)

    @classmethod
    def identity(cls, num=None, *, ctx=None):
        """The identity rotation, or num of them."""
        q = np.zeros((1 if num is None else num, 4), np.float32)
        q[:, 3] = 1
        return cls._wrap(q[0] if num is None else q, ctx)

    @classmethod
    def random(cls, num=None, random_state=None, *, rng=None, ctx=None):
        """Uniformly distributed random rotations (normal samples of R^4, normalised, as scipy:
        the same random_state (a seed or RandomState) or rng (a numpy Generator, or a seed for
        numpy.random.default_rng) gives scipy's rotations, in float32). Give one of the two."""
        return _s116.random(cls, num, random_state, rng, ctx)

    @classmethod
    def from_davenport(cls, axes, order, angles, degrees=False, *, ctx=None):
        """From Davenport angles about axes (3,) or (k, 3), k = 1..3 (axes[1] orthogonal to axes[0] and
        axes[2]; any length), order 'e'/'extrinsic' or 'i'/'intrinsic' (w >= 0)."""
        return _s116.from_davenport(cls, axes, order, angles, degrees, ctx)

    @classmethod
    def create_group(cls, group, axis="Z", *, ctx=None):
        """The rotation group "I" (60), "O" (24), "T" (12), "Cn" or "Dn" (n >= 1, about `axis`), as
        scipy's (w >= 0; the elements' order may differ). See quatvk/_groups.py."""
        return cls._wrap(_groups.group_quats(group, axis), ctx, single=False)

    @classmethod
    def concatenate(cls, rotations):
        """One Rotation of all the given ones, in order."""
        rotations = list(rotations)
        if not all(isinstance(r, Rotation) for r in rotations):
            raise TypeError("input must contain Rotation objects only")
        ctx = rotations[0]._ctx if rotations else None
        q = np.concatenate([r._quat for r in rotations]) if rotations else np.zeros((0, 4), np.float32)
        return cls._wrap(q, ctx, single=False, checked=all(_checked(r) for r in rotations))

    @classmethod
    def align_vectors(cls, a, b, weights=None, return_sensitivity=False, *, ctx=None):
        """The rotation that best maps the vectors b onto a (scipy's meaning: minimises
        1/2 sum w |a_i - R b_i|^2, no translation) and scipy's rmsd = sqrt(2 * minimum loss)
        = sqrt(sum w |a - R b|^2); with return_sensitivity=True also scipy's sensitivity matrix
        mean(w) / zeta * (kappa I + B B^T) (B = sum w a b^T, s its singular values, sign-corrected as
        in Kabsch's algorithm: zeta = (s0 + s1)(s1 + s2)(s2 + s0), kappa = s0 s1 + s1 s2 + s2 s0).

        The rotation is one call of quatvk.align on the vectors and their negatives (centroid 0:
        Horn's fit then has no translation and the same optimum); rmsd and sensitivity are computed
        in double on the host. Warns as scipy where the rotation is not unique.
        """
        a = _real(a, "a")
        b = _real(b, "b")
        if a.ndim != 2 or a.shape[-1] != 3:
            raise ValueError(f"Expected input `a` to have shape (N, 3), got {a.shape}")
        if b.ndim != 2 or b.shape[-1] != 3:
            raise ValueError(f"Expected input `b` to have shape (N, 3), got {b.shape}.")
        if a.shape != b.shape:
            raise ValueError(f"Expected inputs `a` and `b` to have same shapes, got {a.shape} and {b.shape} respectively.")
        w = None
        if weights is not None:
            weights = _real(weights, "weights")
            if weights.ndim != 1:
                raise ValueError(f"Expected `weights` to be 1 dimensional, got shape {weights.shape}.")
            if weights.shape[0] != b.shape[0]:
                raise ValueError("Expected `weights` to have number of values equal to number of input vectors, got "
                                 f"{weights.shape[0]} values and {b.shape[0]} vectors.")
            if np.any(weights < 0):
                raise ValueError("`weights` may not contain negative values")
            w = np.concatenate([weights, weights]).astype(np.float32)
        src = np.concatenate([b, -b]).astype(np.float32)
        dst = np.concatenate([a, -a]).astype(np.float32)
        r = _q.align(src, dst, w, ctx=ctx)
        if r.flags & 2:
            warnings.warn("Optimal rotation is not uniquely or poorly defined for the given sets of vectors.",
                          UserWarning, stacklevel=2)
        est = cls._wrap(r.quat.astype(np.float32), ctx)
        return (est,) + _align_stats(r.quat, a, b, weights, return_sensitivity)

    # ---- conversion -------------------------------------------------------------------------------

    def as_quat(self, canonical=False, *, scalar_first=False):
        """Quaternions (4,) or (N, 4), x, y, z, w (w, x, y, z if scalar_first), float32 (a copy);
        canonical: w > 0, or for w == 0 the first non-zero component positive."""
        return _s116.as_quat(self, canonical, scalar_first)

    def as_matrix(self):
        """Rotation matrices (3, 3) or (N, 3, 3), column vectors."""
        return _q.to_matrix(self._arg(), ctx=self._ctx)

    def as_rotvec(self, degrees=False):
        """Rotation vectors (3,) or (N, 3), angle in [0, pi] (degrees if degrees=True)."""
        return _q.to_rotvec(self._arg(), degrees=degrees, ctx=self._ctx)

    def as_mrp(self):
        """Modified Rodrigues parameters (3,) or (N, 3), |p| <= 1 (scipy's as_mrp)."""
        return _mrp.mrp_of(self._arg(), self._ctx, _checked(self))

    def as_euler(self, seq, degrees=False):
        """Euler angles (3,) or (N, 3) in a 3-axis sequence, scipy's ranges; at gimbal lock the
        third angle is 0 and a UserWarning is issued, as scipy does."""
        _check_seq(seq, need3=True)
        angles, lock = _q.to_euler(self._arg(), seq, degrees=degrees, ctx=self._ctx)
        if np.any(lock):
            warnings.warn("Gimbal lock detected. Setting third angle to zero since it is not possible to uniquely "
                          "determine all angles.", UserWarning, stacklevel=2)
        return angles

    def as_davenport(self, axes, order, degrees=False):
        """Davenport angles (3,) or (N, 3) about axes (3, 3) (axes[1] orthogonal to axes[0] and axes[2]),
        order 'e'/'extrinsic' or 'i'/'intrinsic': scipy's ranges and gimbal-lock rule and warning."""
        return _s116.as_davenport(self, axes, order, degrees)

    def magnitude(self):
        """Rotation angles in radians, in [0, pi]: a float32 scalar (single rotation, as scipy's
        scalar) or (N,)."""
        m = _q.to_axis_angle(self._arg(), ctx=self._ctx)[1]
        return m[()] if m.ndim == 0 else m

    # ---- algebra -------------------------------------------------------------------------------------

    def apply(self, vectors, inverse=False):
        """Rotated vectors R v (R^T v if inverse): vectors (3,) or (N, 3) with one rotation, or N
        rotations with one vector or N vectors. The result is (3,) only for one rotation and one
        (3,) vector."""
        v = np.asarray(vectors)
        if v.ndim not in (1, 2) or v.shape[-1] != 3:
            raise ValueError(f"Expected input of shape (3,) or (P, 3), got {v.shape}.")
        nv = 1 if v.ndim == 1 else v.shape[0]
        nr = len(self._quat)
        if not (self._single or nr == 1 or nv == 1 or nr == nv):
            raise ValueError("Expected equal numbers of rotations and vectors , or a single rotation, or a single "
                             f"vector, got {nr} rotations and {nv} vectors.")
        q = self._arg()
        if inverse:
            q = _q.conjugate(q, ctx=self._ctx)
        if not self._single and v.ndim == 1:
            v = v.reshape(1, 3)
        return _q.rotate(q, v, ctx=self._ctx)

    def inv(self):
        """The inverse rotations with scipy's sign: (x, y, z, -w) (= -conjugate, the same rotation)."""
        q = _q.conjugate(self._arg(), ctx=self._ctx)
        np.negative(q, out=q)
        return Rotation._wrap(q, self._ctx, checked=_checked(self))

    def __mul__(self, other):
        """Composition: (p * q).apply(v) = p.apply(q.apply(v)). Either side may hold one rotation.
        The product is normalised, as scipy's (two calls: multiply, normalize)."""
        if not isinstance(other, Rotation):
            return NotImplemented
        n1, n2 = len(self._quat), len(other._quat)
        if not (n1 == 1 or n2 == 1 or n1 == n2):
            raise ValueError("Expected equal number of rotations in both or a single rotation in either object, got "
                             f"{n1} rotations in first and {n2} rotations in second object.")
        # normalised as scipy's: a product of float32 unit quaternions is off the unit sphere by a few
        # ulp, and chains (r = r * dr, rs *= q * rs) would compound it
        q = _q.normalize(_q.multiply(self._arg(), other._arg(), ctx=self._ctx), ctx=self._ctx)
        return Rotation._wrap(q, self._ctx)

    def __pow__(self, n, modulus=None):
        """The rotation about the same axis by n times the angle (n = 0: identity, -1: inv(), 1: a copy;
        scipy's principal angle in [0, pi], at a half turn the stored axis)."""
        return _s116.power(self, n, modulus)

    def approx_equal(self, other, atol=None, degrees=False):
        """Whether other * self.inv() turns by less than atol (default 1e-8 rad): bool for two single
        rotations, else (N,); either side may hold one rotation."""
        return _s116.approx_equal(self, other, atol, degrees)

    def mean(self, weights=None):
        """Markley's mean rotation (w >= 0), optionally weighted (N,) >= 0."""
        q = self._quat
        if weights is not None:
            weights = _real(weights, "weights")
            if weights.ndim != 1 or weights.shape[0] != len(q):
                raise ValueError(f"Expected `weights` to have shape ({len(q)},), got {weights.shape}.")
            if np.any(weights < 0):
                raise ValueError("`weights` must be non-negative.")
        r = _q.mean(q, weights, ctx=self._ctx, _checked=_checked(self))
        return Rotation._wrap(r.quat.astype(np.float32), self._ctx)

    def reduce(self, left=None, right=None, return_indices=False):
        """For each rotation p, l * p * r with the pair of `left` x `right` (Rotations; None: the
        identity) that maximises |w| (one batched call, quatvk.reduce_rotations; w >= 0; ties: the
        first pair in l-major order within 2e-6 of the largest |w|). return_indices: also the indices
        into left and right (scipy's: both None when both sides are None, zeros for the side that is)."""
        return _groups.reduce(self, left, right, return_indices)

    # ---- container ----------------------------------------------------------------------------------

    @property
    def single(self):
        """Whether this holds one rotation (unbatched) rather than a batch."""
        return self._single

    def __len__(self):
        if self._single:
            raise TypeError("Single rotation has no len().")
        return len(self._quat)

    def __getitem__(self, indexer):
        if self._single:
            raise TypeError("Single rotation is not subscriptable.")
        q = self._quat[indexer]
        return Rotation._wrap(np.ascontiguousarray(q), self._ctx, checked=_checked(self))

    def __setitem__(self, indexer, value):
        """r[indexer] = value (a Rotation; numpy's indexing and broadcasting). The quaternions are
        replaced by a modified copy: rotations that share them (slices, copies, a Slerp) keep theirs."""
        if self._single:
            raise TypeError("Single rotation is not subscriptable.")
        if not isinstance(value, Rotation):
            raise TypeError("value must be a Rotation object")
        q = self._quat.copy()
        q[indexer] = value._out(value._quat)
        self._quat = q
        self._checked = _checked(self) and _checked(value)

    def __bool__(self):
        """Always True, as scipy's (an empty Rotation too)."""
        return True

    def __repr__(self):
        return f"quatvk.Rotation.from_quat({self._out(self._quat).tolist()!r})"

    # Pickling keeps the quaternions (a Context cannot be pickled: the restored rotation uses the
    # default context); copy.copy and copy.deepcopy keep the context (a device, shared, not copied).
    def __getstate__(self):
        return {"quat": self._quat, "single": self._single}

    def __setstate__(self, state):
        self._quat, self._single, self._ctx = state["quat"], state["single"], None
        self._checked = False  # any pickle: the library checks the quaternions when it reads them

    def __copy__(self):
        return Rotation._wrap(self._quat, self._ctx, single=self._single, checked=_checked(self))

    def __deepcopy__(self, memo):
        return Rotation._wrap(self._quat.copy(), self._ctx, single=self._single, checked=_checked(self))


class Slerp:
    """Spherical linear interpolation of rotations (scipy's Slerp): Slerp(times, rotations)(t).

    times: (K,) strictly increasing; rotations: a Rotation of K >= 2. Calling with a scalar or
    (M,) times in [times[0], times[-1]] returns a Rotation (one call of quatvk.sample_tracks).
    Times are float64, in the library too (long takes keep their precision).
    """

    def __init__(self, times, rotations):
        if not isinstance(rotations, Rotation):
            raise TypeError("`rotations` must be a `Rotation` instance.")
        if rotations.single or len(rotations) == 1:
            raise ValueError("`rotations` must be a sequence of rotations.")
        times = _real(times, "times", np.float64)
        if times.ndim != 1:
            raise ValueError(f"Expected times to be specified in a 1 dimensional array, got {times.ndim} dimensions.")
        if times.shape[0] != len(rotations):
            raise ValueError("Expected number of rotations to be equal to number of timestamps given, got "
                             f"{len(rotations)} rotations and {times.shape[0]} timestamps.")
        if np.any(np.diff(times) <= 0):
            raise ValueError("Times must be in strictly increasing order.")
        self.times = times
        self.timedelta = np.diff(times)
        self.rotations = rotations
        self._keys = rotations._quat
        self._keys_checked = _checked(rotations)
        self._offsets = np.array([0, len(times)], np.int64)

    def __call__(self, times):
        t = _real(times, "times", np.float64)
        if t.ndim > 1:
            raise ValueError("`times` must be at most 1-dimensional.")
        single = t.ndim == 0
        t = t.reshape(-1)
        if np.any(t < self.times[0]) or np.any(t > self.times[-1]):
            raise ValueError(f"Interpolation times must be within the range [{self.times[0]}, {self.times[-1]}], "
                             "both inclusive.")
        q = _q.sample_tracks(self._offsets, self.times, self._keys, np.array([0, len(t)], np.int64), t,
                             ctx=self.rotations._ctx, _checked=self._keys_checked)
        return Rotation._wrap(q[0] if single else q, self.rotations._ctx)


class RotationSpline:
    """Smooth rotation interpolation with continuous angular rate and acceleration (scipy 1.10's
    RotationSpline): RotationSpline(times, rotations)(t, order=0).

    times: (K,) strictly increasing; rotations: a Rotation of K >= 2. The spline is fitted once on
    the host in double (quatvk.fit_rotation_splines, scipy's algorithm); every call is one batched
    quatvk.sample_rotation_splines on the rotations' context (GPU float32, or the double reference
    on Context("cpu")). Calling with a scalar or (M,) times returns a Rotation (order=0), the
    angular rates (order=1, (M, 3) or (3,), rad/s) or the angular accelerations (order=2, rad/s^2),
    float64 arrays as scipy's. Times outside [times[0], times[-1]] extrapolate as scipy's do (the
    end segment's cubic continued, evaluated in double on either context) up to 65,536 end
    intervals past the ends; a time farther out, infinite or NaN raises ValueError (scipy returns
    rounding noise there, then NaN). Key spacings from 1e-99 to 1e99 s (beyond, ValueError).
    """

    def __init__(self, times, rotations):
        if not isinstance(rotations, Rotation):
            raise TypeError("`rotations` must be a `Rotation` instance.")
        if rotations.single:
            raise ValueError("`rotations` must be a sequence of rotations.")
        if len(rotations) == 1:
            raise ValueError("`rotations` must contain at least 2 rotations.")
        times = _real(times, "times", np.float64)
        if times.ndim != 1:
            raise ValueError("`times` must be 1-dimensional.")
        if len(times) != len(rotations):
            raise ValueError("Expected number of rotations to be equal to number of timestamps given, got "
                             f"{len(rotations)} rotations and {len(times)} timestamps.")
        if not np.all(np.isfinite(times)):
            raise ValueError("Values in `times` must be finite.")
        if np.any(np.diff(times) <= 0):
            raise ValueError("Values in `times` must be in a strictly increasing order.")
        self.times = times
        self.rotations = rotations
        self._splines = _q.fit_rotation_splines(np.array([0, len(times)], np.int64), times, rotations._quat)

    # Pickled as times and key rotations, fitted again when restored (the fit is deterministic: the
    # same spline); copies share the fit (read-only) and the context.
    def __getstate__(self):
        return {"times": self.times, "rotations": self.rotations}

    def __setstate__(self, state):
        self.__init__(state["times"], state["rotations"])

    def __copy__(self):
        s = RotationSpline.__new__(RotationSpline)
        s.__dict__.update(self.__dict__)
        return s

    def __deepcopy__(self, memo):
        s = RotationSpline.__new__(RotationSpline)
        s.times = self.times.copy()
        s.rotations = copy.deepcopy(self.rotations, memo)
        s._splines = self._splines
        return s

    def __call__(self, times, order=0):
        if order not in [0, 1, 2]:
            raise ValueError("`order` must be 0, 1 or 2.")
        t = _real(times, "times", np.float64)
        if t.ndim > 1:
            raise ValueError("`times` must be at most 1-dimensional.")
        single = t.ndim == 0
        t = np.ascontiguousarray(t.reshape(-1))
        res = _q.sample_rotation_splines(self._splines, np.array([0, len(t)], np.int64), t, order,
                                         extrapolate="extend", ctx=self.rotations._ctx)
        if order == 0:
            q = np.ascontiguousarray(res, dtype=np.float32)
            return Rotation._wrap(q[0] if single else q, self.rotations._ctx)
        out = np.asarray(res[order], dtype=np.float64)
        return out[0] if single else out
