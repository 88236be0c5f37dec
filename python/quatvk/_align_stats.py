"""scipy 1.10's rmsd and sensitivity matrix of Rotation.align_vectors, in double on the host, for
the rotation quatvk.align found (the fit itself is the library's)."""
import numpy as np


def _matrix(q):
    """The rotation matrix of the quaternion q (x, y, z, w), in double (q normalised first)."""
    x, y, z, w = np.asarray(q, np.float64) / np.linalg.norm(np.asarray(q, np.float64))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def align_stats(quat, a, b, weights, return_sensitivity):
    """(rmsd,) or (rmsd, sensitivity) as scipy 1.10 defines them.

    rmsd = sqrt(2 * minimum loss) = sqrt(sum w |a - C b|^2), summed directly over the residuals
    (scipy's sqrt(max(sum w (|a|^2 + |b|^2) - 2 sum s, 0)) is the same number at the optimum; the
    direct sum does not cancel). sensitivity = mean(w) / zeta * (kappa I + B B^T), B = sum w a b^T,
    s the singular values of B with the last one negated where det(B) < 0 (Kabsch's correction),
    zeta = (s0 + s1)(s1 + s2)(s2 + s0), kappa = s0 s1 + s1 s2 + s2 s0: scipy's estimate of the
    covariance of the rotation vector error (inf or nan where zeta is 0, as scipy's).
    """
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    w = np.ones(len(b)) if weights is None else np.asarray(weights, np.float64)
    res = a - b @ _matrix(quat).T
    rmsd = float(np.sqrt(np.sum(w * np.sum(res * res, axis=1))))
    if not return_sensitivity:
        return (rmsd,)
    B = (w[:, None] * a).T @ b
    s = np.linalg.svd(B, compute_uv=False)
    if np.linalg.det(B) < 0:
        s[-1] = -s[-1]
    zeta = (s[0] + s[1]) * (s[1] + s[2]) * (s[2] + s[0])
    kappa = s[0] * s[1] + s[1] * s[2] + s[2] * s[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        sensitivity = np.mean(w) / zeta * (kappa * np.eye(3) + B @ B.T)
    return rmsd, sensitivity
