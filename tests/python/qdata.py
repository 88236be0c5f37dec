"""Test data shared by the Python tests: random and edge-case rotations, comparisons."""
import numpy as np

SEQS = [s for base in ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "xyx", "xzx", "yxy", "yzy", "zxz", "zyz")
        for s in (base, base.upper())]


def edge_quats():
    """0 and 180 degrees about axes and diagonals, tiny angles, near 180, q and -q, non-unit."""
    s2, s3 = 1 / np.sqrt(2), 1 / np.sqrt(3)
    base = [
        (0, 0, 0, 1), (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0),
        (s2, s2, 0, 0), (0, s2, s2, 0), (s3, s3, s3, 0), (s3, -s3, s3, 0),
        (np.sin(0.5e-7), 0, 0, np.cos(0.5e-7)), (0, np.sin(0.5e-6), 0, np.cos(0.5e-6)),
        (s3 * np.sin(1e-3), s3 * np.sin(1e-3), s3 * np.sin(1e-3), np.cos(1e-3)),
        (0, 0, 1, 1e-7), (s2, 0, s2, 1e-6), (0.5, 0.5, 0.5, 0.5), (s2, 0, 0, s2), (0, 0, s2, s2),
    ]
    q = np.array(base, dtype=np.float64)
    q = np.concatenate([q, -q, 3.5 * q, 0.25 * q[::-1]])
    return q.astype(np.float32)


def random_quats(n, seed=1, unit=False):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    if unit:
        q /= np.linalg.norm(q, axis=1, keepdims=True)
    else:
        q *= rng.uniform(0.5, 2.0, size=(n, 1))
    return q.astype(np.float32)


def mixed_quats(n=2000, seed=1):
    return np.concatenate([edge_quats(), random_quats(n, seed)])


def unit64(q):
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_err(a, b):
    """Max component error up to the sign of each quaternion (q and -q are the same rotation)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    return float(np.max(np.minimum(np.abs(a - b).max(axis=1), np.abs(a + b).max(axis=1)), initial=0))


def rot_angle_err(a, b):
    """Angle of the rotation a^-1 b in radians, per quaternion pair (sign-invariant)."""
    a, b = unit64(np.reshape(a, (-1, 4))), unit64(np.reshape(b, (-1, 4)))
    # 2 acos(d) is badly conditioned near d = 1; use the norm of the difference instead.
    diff = np.minimum(np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1))
    return 4 * np.arcsin(np.clip(diff / 2, 0, 1))
