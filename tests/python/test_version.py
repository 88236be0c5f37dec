"""quatvk.__version__ is the project version set once in CMakeLists.txt (project(quatvk VERSION ...))."""
import re

import quatvk
from conftest import ROOT


def test_version_is_the_cmake_project_version():
    m = re.search(r"project\(quatvk VERSION (\d+\.\d+\.\d+)", (ROOT / "CMakeLists.txt").read_text())
    assert m, "no project(quatvk VERSION x.y.z) in CMakeLists.txt"
    assert quatvk.__version__ == m.group(1)
    assert quatvk.__version__ == quatvk._quatvk.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", quatvk.__version__)
