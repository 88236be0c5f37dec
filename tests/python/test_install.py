"""cmake --install puts the package into the prefix's site-packages; it imports from there."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT


def _build_dir():
    b = os.environ.get("QUATVK_BINARY_DIR")
    if b:
        return Path(b)
    b = ROOT / "build"
    if not (b / "CMakeCache.txt").exists():
        pytest.skip("set QUATVK_BINARY_DIR to the build directory (CTest does)")
    return b


def test_install_layout(tmp_path):
    build = _build_dir()
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", str(build), "--prefix", str(prefix)], check=True, capture_output=True)
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    pkg = site / "quatvk"
    for name in ("__init__.py", "rotation.py", "dask.py", "py.typed", "_quatvk.pyi"):
        assert (pkg / name).is_file(), name
    assert list(pkg.glob("_quatvk*.so"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    code = ("import quatvk, numpy as np; print(quatvk.__file__); "
            "m = quatvk.to_matrix(np.array([0, 0, 0, 1], np.float32), ctx=quatvk.Context('cpu')); "
            "assert (m == np.eye(3)).all(); print(quatvk.Rotation.identity(3).as_matrix().shape)")
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path, check=True, capture_output=True, text=True)
    assert out.stdout.splitlines()[0] == str(pkg / "__init__.py")
    assert out.stdout.splitlines()[1] == "(3, 3, 3)"


def test_configured_but_unbuilt_tree_names_the_missing_extension(tmp_path):
    """After configuring alone (as after a build of the CLI only), build/python/quatvk is not an
    empty namespace package (whose quatvk.to_matrix was an AttributeError): its import says what
    is missing and how to build it."""
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(ROOT), "-B", str(build), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                    "-DQUATVK_SANITIZE=OFF", "-DQUATVK_BUILD_TESTS=OFF", f"-DPython_EXECUTABLE={sys.executable}"],
                   check=True, capture_output=True, timeout=300)
    pkg = build / "python" / "quatvk"
    assert (pkg / "__init__.py").read_text() == (ROOT / "python" / "quatvk" / "__init__.py").read_text()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(build / "python")
    r = subprocess.run([sys.executable, "-c", "import quatvk; quatvk.to_matrix"], env=env, cwd=tmp_path,
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert "ImportError: quatvk: the compiled extension quatvk._quatvk is not in" in r.stderr, r.stderr
    assert "--target quatvk_python" in r.stderr


def test_quick_demo_builds_the_python_module():
    """scripts/quick.sh demo builds the Python module next to the CLI (the README's Python example
    follows its first command)."""
    text = (ROOT / "scripts" / "quick.sh").read_text()
    branch = text[text.index("    *)\n"):text.index("esac")]
    assert "--target quatvk_python" in branch and '$cmd == demo' in branch
