"""The angle shapes scipy accepts for a sequence of k axes (Euler and Davenport angles)."""


def angle_rows(a, k):
    """(a as (N, k), single) for scipy's shapes: a float, (N,) or (N, 1) for one axis, (k,) or
    (N, k) for k axes; None for any other shape (the caller raises its own message)."""
    if k == 1 and a.ndim <= 1:
        return a.reshape(-1, 1), a.ndim == 0
    if a.ndim == 1 and a.shape[0] == k:
        return a.reshape(1, k), True
    if a.ndim == 2 and a.shape[1] == k:
        return a, False
    return None
