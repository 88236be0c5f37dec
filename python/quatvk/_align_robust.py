"""quatvk.align and quatvk.align_groups with the robust keywords (the native plain calls otherwise).

robust=None (the default) calls the plain fit and returns today's result unchanged (an AlignResult /
its dict); a threshold needs a robust loss. With robust in "huber", "cauchy", "geman_mcclure",
"tls" the fit is iteratively reweighted least squares (see quatvk/align_robust.hpp):
threshold in the data's units (None: k * 1.4826 * the median residual norm of the plain fit).
"""
from . import _quatvk

_LOSSES = ("huber", "cauchy", "geman_mcclure", "tls")


def _check(fn, robust, threshold, max_iterations):
    if robust is None:
        if threshold is not None:
            raise ValueError(f"{fn}: threshold needs a robust loss (robust='huber', 'cauchy', 'geman_mcclure' "
                             "or 'tls')")
        return
    if not isinstance(robust, str) or robust not in _LOSSES:
        raise ValueError(f"{fn}: robust must be None, 'huber', 'cauchy', 'geman_mcclure' or 'tls', got {robust!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int) or max_iterations < 1:
        raise ValueError(f"{fn}: max_iterations must be an integer >= 1, got {max_iterations!r}")


def align(src, dst, weights=None, scale=False, *, robust=None, threshold=None, max_iterations=50, ctx=None):
    """Horn's absolute orientation: the rotation R (never a reflection), translation t and scale s
    (1 unless scale=True) minimising sum w |dst - (s R src + t)|^2, or with robust= a robust loss of
    the residual norms (IRLS).

    src, dst: (N, 3); weights: None or (N,) >= 0. robust: None, "huber", "cauchy", "geman_mcclure"
    or "tls"; threshold: the loss's scale c in the data's units (None: estimated from the plain
    fit's residuals); max_iterations: refits per phase (tls: a Huber warm start, then tls).
    Returns an AlignResult; with robust a RobustAlignResult, which adds inliers (bool (N,):
    residual <= threshold under the final fit), weights (float64 (N,): the final IRLS weights) and
    threshold. Raises ValueError for shapes, NaN/infinity, negative weights, an unknown loss, a
    threshold <= 0 or not finite, and (robust) fewer than 3 points or every point rejected.
    """
    _check("align", robust, threshold, max_iterations)
    if robust is None:
        return _quatvk.align(src, dst, weights, scale, ctx=ctx)
    return _quatvk._align_robust(src, dst, weights, scale, robust, threshold, max_iterations, ctx)


def align_groups(src, dst, offsets, weights=None, scale=False, *, robust=None, threshold=None, max_iterations=50,
                 ctx=None):
    """Independent alignments of ragged groups in one call: group g is points offsets[g] .. offsets[g+1]-1.

    As quatvk.align per group. Returns a dict of arrays: quat (G, 4), translation (G, 3), scale (G,),
    rmsd (G,), covariance (G, 6, 6), flags (G,) uint32; with robust also inliers (N,) bool and
    weights (N,) float64. A group without a robust fit (fewer than 3 points, every point rejected)
    gets flag 32 and the plain fit, weights 0 and inliers False (no exception).
    """
    _check("align_groups", robust, threshold, max_iterations)
    if robust is None:
        return _quatvk.align_groups(src, dst, offsets, weights, scale, ctx=ctx)
    return _quatvk._align_groups_robust(src, dst, offsets, weights, scale, robust, threshold, max_iterations, ctx)
