"""quatvk: batched quaternion math on Vulkan compute shaders, from numpy.

Conventions (as the C++ library and the CLI): quaternions x, y, z, w (scalar last); Hamilton
product, ``multiply(a, b)`` applies b first; column vectors, ``p' = R p``; Euler sequences named
as scipy names them (lower case extrinsic, upper case intrinsic); conversions that produce a
quaternion give the canonical sign w >= 0.

Every function takes numpy arrays shaped like scipy's ((N, 4) quaternions, (N, 3, 3) matrices,
(N, 3) vectors; a single (4,) input gives an unbatched result) and an optional keyword ``ctx=``
(a :class:`Context`); without it a per-process default context is created on first use.
float32 C-contiguous inputs are handed to the library in place, without a copy; other inputs
(float64, non-contiguous) are converted to float32 once. Outputs are new arrays. The GIL is
released during every library call.

``Rotation``, ``Slerp``, ``RotationSpline`` and ``RigidTransform`` mirror scipy.spatial.transform's;
``quatvk.dask`` applies the functions to Dask arrays chunk by chunk. See docs/guide/python.md.
"""

import importlib.util as _util
import os as _os

if _util.find_spec(__name__ + "._quatvk") is None:  # the compiled extension is missing (an unbuilt tree)
    raise ImportError(
        f"quatvk: the compiled extension quatvk._quatvk is not in {_os.path.dirname(__file__)}: the build is "
        "incomplete; build it with `cmake --build build --target quatvk_python` (or `bash scripts/quick.sh demo`)")
del _util, _os

from ._quatvk import (  # noqa: F401
    AlignResult,
    Context,
    DeviceLostError,
    ELEMENTWISE,
    MeanResult,
    NoDeviceError,
    NoLoaderError,
    OutOfMemoryError,
    VulkanError,
    align,
    align_groups,
    align_ransac,
    RansacResult,
    devices,
    mean,
    mean_groups,
    nlerp,
    RotationSplines,
    fit_rotation_splines,
    sample_rotation_splines,
    sample_tracks,
    slerp,
    to_davenport,
    validate,
)
from . import _quatvk
from ._quatvk import RobustAlignResult  # noqa: F401
from ._align_robust import align, align_groups  # noqa: F401,F811  (the native calls plus robust=)

# The element-wise functions: one per row of the library's catalog (ELEMENTWISE: name -> item
# shape of the output).
globals().update({_name: getattr(_quatvk, _name) for _name in ELEMENTWISE})

from ._quatvk import __version__  # noqa: F401  (CMake's project version, as `quatvk --version`)

__all__ = [
    "AlignResult", "Context", "DeviceLostError", "ELEMENTWISE", "MeanResult", "NoDeviceError", "NoLoaderError",
    "OutOfMemoryError", "RansacResult", "RobustAlignResult", "VulkanError", "align", "align_groups", "align_ransac",
    "devices", "mean", "mean_groups",
    "nlerp", "RotationSplines", "fit_rotation_splines", "sample_rotation_splines", "sample_tracks", "slerp",
    "to_davenport", "validate",
] + list(ELEMENTWISE)

from .rotation import Rotation, RotationSpline, Slerp  # noqa: E402,F401

__all__ += ["Rotation", "Slerp", "RotationSpline"]

from ._quatvk import reduce_rotations  # noqa: E402,F401
__all__ += ["reduce_rotations"]

from ._quatvk import skin  # noqa: E402,F401
__all__ += ["skin"]

from ._rigid import RigidTransform  # noqa: E402,F401
__all__ += ["RigidTransform"]

from ._quatvk import pose_mean, pose_pow, pose_sclerp  # noqa: E402,F401
__all__ += ["pose_mean", "pose_pow", "pose_sclerp"]

from ._quatvk import sample_rigid_tracks  # noqa: E402,F401
__all__ += ["sample_rigid_tracks"]
