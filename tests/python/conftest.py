"""pytest setup for the quatvk Python tests (run by CTest, see tests/python/CMakeLists.txt).

- No Vulkan device (or loader): the run exits with code 77, which CTest reports as skipped
  (never passed), unless QUATVK_REQUIRE_DEVICE=1 (CI), where it is a failure.
- Under QUATVK_VALIDATION=1 every validation-layer message counted by the binding fails the test
  that produced it, and a message at teardown (destroying the contexts) fails the session.
"""
import os
import re
import sys
from pathlib import Path

import pytest

import quatvk

ROOT = Path(__file__).resolve().parents[2]


def _require_device():
    v = os.environ.get("QUATVK_REQUIRE_DEVICE", "")
    return v not in ("", "0")


def pytest_sessionstart(session):
    try:
        quatvk.Context()
    except (quatvk.NoDeviceError, quatvk.NoLoaderError) as e:
        if _require_device():
            raise
        sys.stderr.write(f"SKIPPED: no Vulkan device: {e}\n")
        sys.stderr.flush()
        os._exit(77)


def pytest_sessionfinish(session, exitstatus):
    before = quatvk._quatvk._validation_messages()
    quatvk._quatvk._reset_default_context()
    import gc
    gc.collect()
    n = quatvk._quatvk._validation_messages()
    if n:
        sys.stderr.write(f"FAILED: {n} Vulkan validation message(s) ({n - before} at teardown), see above\n")
        session.exitstatus = 1


@pytest.fixture(autouse=True)
def no_validation_messages():
    before = quatvk._quatvk._validation_messages()
    yield
    after = quatvk._quatvk._validation_messages()
    assert after == before, f"{after - before} Vulkan validation message(s) during this test (see stderr)"


@pytest.fixture(scope="session")
def gpu():
    return quatvk.Context()


@pytest.fixture(scope="session")
def cpu():
    return quatvk.Context("cpu")


def _constants():
    """The library's tolerances, read from its headers (one source of truth)."""
    out = {}
    for rel in ("host/include/quatvk/tolerances.hpp", "host/include/quatvk/slerp.hpp",
                "host/include/quatvk/align.hpp"):
        text = (ROOT / rel).read_text()
        for name, value in re.findall(r"inline constexpr double (k\w+) = ([0-9.eE+-]+);", text):
            out[name] = float(value)
    return out


TOL = _constants()


@pytest.fixture(scope="session")
def tol():
    return TOL
