"""Modified Rodrigues parameters for ``Rotation.from_mrp`` / ``Rotation.as_mrp`` (scipy 1.10): the
library's ``from_mrp`` / ``to_mrp`` (canonical sign, w >= 0), with scipy's signs put back."""

from . import _quatvk as _q


def quat_from_mrp(mrp, ctx):
    """Quaternions of MRPs (3,) or (N, 3) with scipy's sign: (2p, 1 - |p|^2) / (1 + |p|^2), whose
    xyz points along p (w < 0 for |p| > 1, a rotation beyond 180 degrees)."""
    if mrp.ndim not in (1, 2) or mrp.shape[-1] != 3:
        raise ValueError(f"Expected `mrp` to have shape (3,) or (N, 3), got {mrp.shape}")
    return _q.from_mrp(mrp, scipy_sign=True, ctx=ctx)


def mrp_of(quat, ctx, checked=False):
    """MRPs (|p| <= 1) of quaternions (4,) or (N, 4) as scipy's as_mrp gives them: of the sign with
    w >= 0; at w == 0 (180 degrees, p and -p the same rotation) xyz as stored (to_mrp's canonical
    rule may pick -xyz there)."""
    return _q.to_mrp(quat, scipy_sign=True, ctx=ctx, _checked=checked)
