"""Runs scipy's own tests of Rotation, Slerp and RotationSpline against quatvk (see referee.py).

Usage: python3 run.py [pytest arguments]. The test files are the installed scipy's
(scipy/spatial/transform/tests/). The default context is used: QUATVK_DEVICE=cpu runs the same
tests on the CPU reference. Exit code 77 when there is no Vulkan device (CTest: skipped), unless
QUATVK_REQUIRE_DEVICE=1; a validation-layer message (QUATVK_VALIDATION=1) fails the run.
"""
import os
import sys
from pathlib import Path

import pytest
import scipy.spatial.transform

import quatvk

HERE = Path(__file__).resolve().parent
FILES = ("test_rotation.py", "test_rotation_spline.py", "test_rotation_groups.py")


def main(argv):
    tests = Path(scipy.spatial.transform.__file__).resolve().parent / "tests"
    missing = [f for f in FILES if not (tests / f).is_file()]
    if missing:
        sys.stderr.write(f"scipy {scipy.__version__} at {tests} lacks {', '.join(missing)}\n")
        return 1
    if os.environ.get("QUATVK_DEVICE", "") != "cpu":
        try:
            quatvk.Context()
        except (quatvk.NoDeviceError, quatvk.NoLoaderError) as e:
            if os.environ.get("QUATVK_REQUIRE_DEVICE", "") not in ("", "0"):
                raise
            sys.stderr.write(f"SKIPPED: no Vulkan device: {e}\n")
            return 77
    sys.path.insert(0, str(HERE))
    args = ["-p", "referee", "-p", "no:cacheprovider", f"--confcutdir={tests}", f"--rootdir={tests}", "-q", "-rxs"]
    rc = int(pytest.main(args + list(argv) + [str(tests / f) for f in FILES]))
    messages = quatvk._quatvk._validation_messages()
    if messages:
        sys.stderr.write(f"quatvk: {messages} validation message(s)\n")
        rc = rc or 1
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
