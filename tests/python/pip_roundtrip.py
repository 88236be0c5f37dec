#!/usr/bin/env python3
"""`pip install <source>` and `pip uninstall quatvk` as a user runs them, in a temporary folder.

    pip_roundtrip.py SOURCE_DIR

A copy of the source tree (its git files, committed or not; no build folders), a venv made with
--system-site-packages (numpy from the system), `python -m pip install --no-index <copy>` with pip's
default build isolation (offline: no index, pip's environment variables and user configuration
ignored), `import quatvk` from a folder outside the tree with one checked call, then
`pip uninstall -y quatvk`: the import fails again and the venv's site-packages holds exactly the
files it held before the install. The copy of the source is unchanged file for file. With ccache
on PATH the build uses it (CCACHE_BASEDIR at the temporary folder: a second run compiles little).
Prints the time of each step. Exit status 0 when every check holds, 1 otherwise.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time


def fail(msg):
    print(f"FAILED: {msg}", flush=True)
    sys.exit(1)


def source_files(src):
    """Relative paths of the tree's files: git's (tracked and untracked, not ignored), else a walk without build folders."""
    try:
        out = subprocess.run(["git", "-C", src, "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             check=True, capture_output=True).stdout
        names = [n for n in out.decode().split("\0") if n]
        return sorted(n for n in names if os.path.isfile(os.path.join(src, n)))
    except (OSError, subprocess.CalledProcessError):
        pass
    names = []
    for root, dirs, files in os.walk(src):
        rel = os.path.relpath(root, src)
        if rel == ".":
            dirs[:] = [d for d in dirs if d != ".git" and not d.startswith(("build", "install"))]
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        names += [os.path.normpath(os.path.join(rel, f)) for f in files]
    return sorted(names)


def tree(path):
    """Every file, folder and link under path, relative."""
    out = set()
    for root, dirs, files in os.walk(path):
        for n in dirs + files:
            out.add(os.path.relpath(os.path.join(root, n), path))
    return out


def run(cmd, env, cwd, what, check=True):
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    print(f"{what}: {dt:.1f} s (exit {p.returncode})", flush=True)
    if check and p.returncode != 0:
        print(p.stdout[-6000:], p.stderr[-6000:], sep="\n")
        fail(f"{what}: {' '.join(cmd)} exited with {p.returncode}")
    return p


CHECK = r"""
import os, sys
import numpy as np
import quatvk
site = sys.argv[1]
assert os.path.realpath(quatvk.__file__).startswith(os.path.realpath(site) + os.sep), quatvk.__file__
try:
    ctx = quatvk.Context()
except (quatvk.NoDeviceError, quatvk.NoLoaderError) as e:
    if os.environ.get("QUATVK_REQUIRE_DEVICE", "") not in ("", "0"):
        raise
    print("no Vulkan device, the CPU reference instead:", e)
    ctx = quatvk.Context("cpu")
q = np.random.default_rng(7).normal(size=(1000, 4)).astype(np.float32)
m = quatvk.to_matrix(q, ctx=ctx)
u = q.astype(np.float64) / np.linalg.norm(q.astype(np.float64), axis=1, keepdims=True)
x, y, z, w = u.T
ref = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1).reshape(-1, 3, 3)
err = float(np.abs(m - ref).max())
assert m.shape == (1000, 3, 3) and m.dtype == np.float32, (m.shape, m.dtype)
assert err < 2e-6, err
assert quatvk._quatvk._validation_messages() == 0, "Vulkan validation messages (see above)"
print(f"quatvk {quatvk.__version__} from {os.path.dirname(quatvk.__file__)}: to_matrix of 1000 on "
      f"{ctx.device['name']}, max error {err:.1e}")
"""


def main():
    if len(sys.argv) != 2:
        fail("usage: pip_roundtrip.py SOURCE_DIR")
    source = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory(prefix="quatvk-pip-") as tmp:
        t_all = time.perf_counter()
        src = os.path.join(tmp, "src")
        names = source_files(source)
        for n in names:
            os.makedirs(os.path.dirname(os.path.join(src, n)), exist_ok=True)
            shutil.copy2(os.path.join(source, n), os.path.join(src, n))
        before_src = tree(src)

        # The environment of a user's shell: no PYTHONPATH to a build, bytecode written as usual,
        # temporary files (pip's and the backend's build folder) inside tmp.
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE", "PYTHONHOME")}
        env["TMPDIR"] = os.path.join(tmp, "t")
        os.makedirs(env["TMPDIR"])
        # ccache (unless another launcher is set): paths relative to tmp, the same in every run
        launcher = env.get("CMAKE_CXX_COMPILER_LAUNCHER", "ccache")
        if os.path.basename(launcher) == "ccache" and shutil.which(launcher):
            env.update(CMAKE_C_COMPILER_LAUNCHER=launcher, CMAKE_CXX_COMPILER_LAUNCHER=launcher, CCACHE_BASEDIR=tmp)

        venv = os.path.join(tmp, "venv")
        run([sys.executable, "-m", "venv", "--system-site-packages", venv], env, tmp, "venv")
        py = os.path.join(venv, "bin", "python")
        site = run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], env, tmp,
                   "site-packages").stdout.strip()
        before_site = tree(site)
        outside = os.path.join(tmp, "elsewhere")
        os.makedirs(outside)

        pip = [py, "-m", "pip", "--isolated", "--disable-pip-version-check", "--no-input"]
        p = run(pip + ["install", "--no-index", "--no-cache-dir", src], env, outside, "pip install (builds the module)")
        if "Successfully installed quatvk" not in p.stdout:
            fail(f"pip install did not report installing quatvk:\n{p.stdout[-3000:]}")
        p = run([py, "-c", CHECK, site], env, outside, "import quatvk and to_matrix")
        print(p.stdout.strip())
        if tree(src) != before_src:
            fail(f"pip install changed the source tree: new {sorted(tree(src) - before_src)[:20]}, "
                 f"gone {sorted(before_src - tree(src))[:20]}")
        leftovers = os.listdir(env["TMPDIR"])
        if leftovers:
            fail(f"the build left temporary files: {leftovers}")

        run(pip + ["uninstall", "-y", "quatvk"], env, outside, "pip uninstall")
        p = run([py, "-c", "import quatvk"], env, outside, "import after uninstall", check=False)
        if p.returncode == 0 or "No module named 'quatvk'" not in p.stderr:
            fail(f"quatvk still imports after pip uninstall (exit {p.returncode}): {p.stderr[-2000:]}")
        after_site = tree(site)
        if after_site != before_site:
            fail(f"pip uninstall left files in {site}: {sorted(after_site - before_site)[:20]} "
                 f"(and removed {sorted(before_site - after_site)[:20]})")
        print(f"round trip: {time.perf_counter() - t_all:.1f} s; ok", flush=True)


if __name__ == "__main__":
    main()
