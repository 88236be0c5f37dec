"""Interpreter exit while daemon threads are inside library calls: the process ends with the main
thread's exit status, never "terminate called without an active exception" (status 134), never a
hang; atexit handlers that run after the module's own may still call the library."""
import os
import subprocess
import sys
import textwrap

import pytest

# Each daemon thread loops on one large call, so that at exit it is inside a call (or coming back
# from one) nearly all of the time. The main thread leaves once every thread has finished a call.
_SCRIPT = textwrap.dedent("""
    import atexit, sys, threading
    import numpy as np
    import quatvk

    status = int(sys.argv[1])
    q = np.random.default_rng(0).standard_normal((1 << 21, 4)).astype(np.float32)
    cpu = quatvk.Context("cpu")
    calls = [
        lambda: quatvk.slerp(q, q[::-1], np.float32(0.3)),
        lambda: quatvk.to_matrix(q),
        lambda: quatvk.to_matrix(q[: 1 << 18], ctx=cpu),
    ]
    done = [threading.Event() for _ in calls]

    def loop(call, ev):
        while True:
            call()
            ev.set()

    for call, ev in zip(calls, done):
        threading.Thread(target=loop, args=(call, ev), daemon=True).start()
    for ev in done:
        ev.wait()
    sys.stdout.write("main leaves\\n")
    sys.stdout.flush()
    sys.exit(status)
""")

# An atexit handler registered before quatvk is imported runs after quatvk's own handler: calls
# from the exiting thread itself still work (they are not stopped like the daemon threads' calls).
_LATE_ATEXIT = textwrap.dedent("""
    import atexit, sys, threading

    def late():
        import numpy as np
        m = quatvk.to_matrix(np.array([0, 0, 0, 1], np.float32))
        sys.stdout.write(f"late call {m[0, 0]:.0f}\\n")
        sys.stdout.flush()

    atexit.register(late)
    import numpy as np
    import quatvk
    q = np.random.default_rng(0).standard_normal((1 << 21, 4)).astype(np.float32)
    started = threading.Event()

    def loop():
        while True:
            quatvk.slerp(q, q[::-1], np.float32(0.3))
            started.set()

    threading.Thread(target=loop, daemon=True).start()
    started.wait()
""")


def _run(script, *args):
    env = dict(os.environ)
    env.pop("QUATVK_SYNC_VALIDATION", None)
    return subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.parametrize("status", [0, 3])
def test_exit_with_daemon_threads_in_calls(status):
    for attempt in range(4):
        r = _run(_SCRIPT, str(status))
        assert "terminate called" not in r.stderr, (attempt, r.stderr)
        assert r.returncode == status, (attempt, r.returncode, r.stdout, r.stderr[-2000:])
        assert r.stdout == "main leaves\n"
        assert "validation" not in r.stderr, r.stderr[-2000:]


def test_atexit_call_after_the_module_handler():
    for attempt in range(2):
        r = _run(_LATE_ATEXIT)
        assert r.returncode == 0, (attempt, r.returncode, r.stdout, r.stderr[-2000:])
        assert r.stdout == "late call 1\n"
