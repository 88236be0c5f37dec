"""The build backend of `pip install .` (PEP 517): builds the Python module through the project's CMake.

Standard library only, and no build requirements (pyproject.toml: requires = []), so that pip's
build isolation has nothing to download: `python3 -m pip install .` works offline. The wheel holds
the package quatvk exactly as the CMake target quatvk_python lays it out in <build>/python/quatvk
(the compiled _quatvk extension, the pure-Python files, _quatvk.pyi, py.typed).

The build runs in a fresh temporary folder (Release, tests and benchmarks off), removed afterwards:
nothing is written into the source tree and no earlier build is reused. The C and C++ compilers
and the generator are CMake's usual ones (CC, CXX, CMAKE_GENERATOR; Ninja when installed; a
compiler launcher such as ccache through CMAKE_CXX_COMPILER_LAUNCHER); CMAKE_ARGS adds arguments
to the configure step, CMAKE_BUILD_PARALLEL_LEVEL sets the number of jobs (default: all cores).
The module is built for the interpreter that runs pip, which must see numpy (a venv made with
--system-site-packages sees Debian's python3-numpy).
"""

import base64
import hashlib
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile

# Python writes this module's bytecode into the source tree while importing it (before running it):
# remove it, so that `pip install .` leaves the tree as it was, and write no more.
try:
    _pyc = importlib.util.cache_from_source(__file__)
    if os.path.exists(_pyc):
        os.remove(_pyc)
        os.rmdir(os.path.dirname(_pyc))  # only when empty (OSError otherwise)
except OSError:
    pass
sys.dont_write_bytecode = True

_SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_NAME = "quatvk"


def _project():
    """The [project] table of pyproject.toml and the version CMakeLists.txt sets (the one place)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        try:
            import tomli as tomllib
        except ImportError:
            raise RuntimeError("quatvk: building with pip needs Python 3.11 or later (tomllib), or the package tomli")
    with open(os.path.join(_SOURCE, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)["project"]
    with open(os.path.join(_SOURCE, "CMakeLists.txt"), encoding="utf-8") as f:
        m = re.search(r"^project\(\s*quatvk\s+VERSION\s+([0-9][0-9.]*)", f.read(), re.M)
    if not m:
        raise RuntimeError(f"quatvk: no `project(quatvk VERSION x.y.z)` in {_SOURCE}/CMakeLists.txt")
    project["version"] = m.group(1)
    return project


def _metadata(project):
    lines = ["Metadata-Version: 2.1", f"Name: {project['name']}", f"Version: {project['version']}"]
    if "description" in project:
        lines.append(f"Summary: {project['description']}")
    if "requires-python" in project:
        lines.append(f"Requires-Python: {project['requires-python']}")
    lines += [f"Requires-Dist: {d}" for d in project.get("dependencies", [])]
    return "\n".join(lines) + "\n"


def _tag():
    """The wheel tag of the running interpreter, e.g. cp311-cp311-linux_x86_64."""
    if sys.implementation.name != "cpython":
        raise RuntimeError(f"quatvk: building with pip needs CPython (this is {sys.implementation.name})")
    py = f"cp{sys.version_info.major}{sys.version_info.minor}"
    soabi = sysconfig.get_config_var("SOABI") or ""  # cpython-311-x86_64-linux-gnu, or cpython-311d-... (debug)
    m = re.match(r"cpython-(\d+[a-z]*)", soabi)
    abi = f"cp{m.group(1)}" if m else py
    plat = re.sub(r"[^A-Za-z0-9_]", "_", sysconfig.get_platform())
    return f"{py}-{abi}-{plat}"


def _wheel_file(tag):
    return f"Wheel-Version: 1.0\nGenerator: quatvk_build_backend\nRoot-Is-Purelib: false\nTag: {tag}\n"


def _dist_info(project):
    return f"{project['name']}-{project['version']}.dist-info"


def get_requires_for_build_wheel(config_settings=None):
    return []


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    project = _project()
    info = os.path.join(metadata_directory, _dist_info(project))
    os.makedirs(info, exist_ok=True)
    with open(os.path.join(info, "METADATA"), "w", encoding="utf-8") as f:
        f.write(_metadata(project))
    with open(os.path.join(info, "WHEEL"), "w", encoding="utf-8") as f:
        f.write(_wheel_file(_tag()))
    return os.path.basename(info)


def _run(cmd, env):
    print("quatvk:", " ".join(shlex.quote(c) for c in cmd), flush=True)
    subprocess.run(cmd, check=True, env=env)


def _build_env():
    """The environment for CMake: pip's build isolation hides the interpreter's own site-packages (numpy)
    behind a PYTHONPATH entry; CMake must see the interpreter as it will run the module."""
    env = dict(os.environ)
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    kept = [p for p in paths if "pip-build-env-" not in p]
    if len(kept) != len(paths):
        env.pop("PYTHONNOUSERSITE", None)
        if kept:
            env["PYTHONPATH"] = os.pathsep.join(kept)
        else:
            env.pop("PYTHONPATH", None)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


def _build(build_dir):
    """Configures and builds the target quatvk_python in build_dir; returns <build_dir>/python/quatvk."""
    if shutil.which("cmake") is None:
        raise RuntimeError("quatvk: building the Python module needs CMake (Debian: cmake) and a C++20 compiler")
    env = _build_env()
    configure = ["cmake", "-S", _SOURCE, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                 "-DQUATVK_BUILD_TESTS=OFF", "-DQUATVK_BUILD_BENCH=OFF", "-DQUATVK_BUILD_PYTHON=ON",
                 "-DQUATVK_SANITIZE=OFF", f"-DPython_EXECUTABLE={sys.executable}"]
    if "CMAKE_GENERATOR" not in env and shutil.which("ninja"):
        configure += ["-G", "Ninja"]
    configure += shlex.split(env.get("CMAKE_ARGS", ""))
    _run(configure, env)
    jobs = env.get("CMAKE_BUILD_PARALLEL_LEVEL") or str(os.cpu_count() or 1)
    _run(["cmake", "--build", build_dir, "--target", "quatvk_python", "-j", jobs], env)
    return os.path.join(build_dir, "python", _NAME)


def _package_files(package_dir):
    """The files of the package as the build lays them out: name -> path."""
    files = {}
    for name in sorted(os.listdir(package_dir)):
        path = os.path.join(package_dir, name)
        if os.path.isfile(path) and (name.endswith((".py", ".pyi")) or name == "py.typed"
                                     or (name.startswith("_quatvk.") and name.endswith(".so"))):
            files[name] = path
    if not any(n.startswith("_quatvk.") and n.endswith(".so") for n in files) or "__init__.py" not in files:
        raise RuntimeError(f"quatvk: the build left no compiled extension _quatvk or no __init__.py in {package_dir}")
    return files


def _record_line(arcname, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{arcname},sha256={digest},{len(data)}"


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    project = _project()
    tag = _tag()
    info = _dist_info(project)
    wheel_name = f"{project['name']}-{project['version']}-{tag}.whl"
    build_dir = tempfile.mkdtemp(prefix="quatvk-wheel-")
    try:
        files = _package_files(_build(os.path.join(build_dir, "build")))
        entries = [(f"{_NAME}/{name}", open(path, "rb").read(), os.stat(path).st_mode) for name, path in files.items()]
        entries.append((f"{info}/METADATA", _metadata(project).encode(), 0o644))
        entries.append((f"{info}/WHEEL", _wheel_file(tag).encode(), 0o644))
        record = [_record_line(name, data) for name, data, _ in entries] + [f"{info}/RECORD,,"]
        entries.append((f"{info}/RECORD", ("\n".join(record) + "\n").encode(), 0o644))
        # Written under a temporary name, renamed when complete: never a half-written wheel.
        os.makedirs(wheel_directory, exist_ok=True)
        partial = os.path.join(wheel_directory, wheel_name + ".part")
        try:
            with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as z:
                for name, data, mode in entries:
                    zi = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                    zi.external_attr = (mode & 0o777 | 0o100000) << 16
                    zi.compress_type = zipfile.ZIP_DEFLATED
                    z.writestr(zi, data)
            os.replace(partial, os.path.join(wheel_directory, wheel_name))
        except BaseException:
            if os.path.exists(partial):
                os.remove(partial)
            raise
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)
    return wheel_name
