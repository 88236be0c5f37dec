"""pytest plugin: scipy's own tests of Rotation, Slerp and RotationSpline, run against quatvk.

The test files are the ones Debian's python3-scipy installs (scipy/spatial/transform/tests/),
run unmodified. This plugin does two things and nothing else:

1. After collection, it binds the names the test modules imported from scipy.spatial.transform
   (Rotation, Slerp, RotationSpline) to quatvk's classes.
2. It widens the float tolerances of numpy.testing's assert_allclose and
   assert_array_almost_equal to the library's float32 contract:
   atol = max(given, 4e-6 * max(1, M / pi)), M the largest finite magnitude compared.
   A module's own float tolerance constant (test_rotation_groups.py's TOL = 1e-12, compared
   with distances of points of magnitude <= 2) is widened the same way, to 4e-6.
   Exact assertions (assert_equal, ==, pytest.raises) stay as they are.

The tests that exercise only scipy's private helpers (no Rotation in them) are skipped by name,
visibly (SKIPS below). Tests that quatvk does not pass yet are listed in KNOWN_FAILURES and marked
xfail(strict=True): each shows in the summary, and one that starts passing fails the run until it
is taken off the list.
"""
import math

import numpy as np
import numpy.testing as npt
import pytest

import quatvk

FLOAT32_CONTRACT = 4e-6

# Tests of scipy's private helpers only: nothing of Rotation, Slerp or RotationSpline runs in them.
SKIPS = {
    "test_rotation_spline.py::test_angular_rate_to_rotvec_conversions",
    "test_rotation_spline.py::test_angular_rate_nonlinear_term",
    "test_rotation_spline.py::test_create_block_3_diagonal_matrix",
}

# Tests quatvk does not pass yet (file::name, parametrised cases by their full id or by the bare
# name for all of them). Each is reported as XFAIL; one that passes is an error (strict).
KNOWN_FAILURES = set()  # every test passes on the default device and on the CPU reference


def _magnitude(*arrays):
    m = 0.0
    for a in arrays:
        a = np.asarray(a)
        if a.dtype.kind not in "fiuc" or a.size == 0:
            continue
        a = np.abs(a[np.isfinite(a)])
        if a.size:
            m = max(m, float(a.max()))
    return m


def _atol(given, *arrays):
    return max(given, FLOAT32_CONTRACT * max(1.0, _magnitude(*arrays) / math.pi))


def assert_allclose(actual, desired, rtol=1e-7, atol=0, equal_nan=True, err_msg="", verbose=True):
    npt.assert_allclose(actual, desired, rtol=rtol, atol=_atol(atol, actual, desired), equal_nan=equal_nan,
                        err_msg=err_msg, verbose=verbose)


def assert_array_almost_equal(x, y, decimal=6, err_msg="", verbose=True):
    # numpy's criterion is |x - y| < 1.5 * 10**-decimal
    npt.assert_allclose(x, y, rtol=0, atol=_atol(1.5 * 10.0 ** (-decimal), x, y), err_msg=err_msg,
                        verbose=verbose)


_NAMES = {
    "Rotation": quatvk.Rotation,
    "Slerp": quatvk.Slerp,
    "RotationSpline": quatvk.RotationSpline,
    "assert_allclose": assert_allclose,
    "assert_array_almost_equal": assert_array_almost_equal,
}


def _key(item):
    return f"{item.path.name}::{item.name}"


def pytest_collection_modifyitems(session, config, items):
    for item in items:
        module = item.module
        if not getattr(module, "_quatvk_bound", False):
            for name, value in _NAMES.items():
                if hasattr(module, name):
                    setattr(module, name, value)
            if isinstance(getattr(module, "TOL", None), float):
                module.TOL = max(module.TOL, FLOAT32_CONTRACT)
            # Every test module uses Rotation: one still holding scipy's would test scipy itself.
            if getattr(module, "Rotation", None) is not quatvk.Rotation:
                raise pytest.UsageError(f"{item.path.name}: Rotation is not bound to quatvk's")
            module._quatvk_bound = True
        key = _key(item)
        bare = f"{item.path.name}::{item.originalname}"
        if key in SKIPS or bare in SKIPS:
            item.add_marker(pytest.mark.skip(reason="tests only scipy's private helpers"))
        elif key in KNOWN_FAILURES or bare in KNOWN_FAILURES:
            item.add_marker(pytest.mark.xfail(strict=True, reason="not yet conformant"))


def pytest_report_header(config):
    return (f"quatvk {quatvk.__version__} bound as scipy.spatial.transform's Rotation, Slerp, RotationSpline; "
            f"float tolerances widened to {FLOAT32_CONTRACT:g} * max(1, M/pi)")
