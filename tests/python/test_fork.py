"""fork: a Context created before a fork cannot be used in the child (VulkanError, never a
crash or a hang); the per-process default context is created afresh in the child."""
import os
import time

import numpy as np
import pytest

import quatvk
from qdata import random_quats


def _wait(pid, timeout=120):
    end = time.time() + timeout
    while time.time() < end:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return status
        time.sleep(0.05)
    os.kill(pid, 9)
    os.waitpid(pid, 0)
    pytest.fail("the forked child did not finish")


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork on this platform")
def test_context_after_fork(gpu):
    q = random_quats(1000)
    ref = quatvk.to_matrix(q)  # the default context now exists in the parent
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: report through the pipe, never return into pytest
        code = 0
        try:
            os.close(r)
            try:
                quatvk.to_matrix(q, ctx=gpu)
                code |= 1
            except quatvk.VulkanError as e:
                if "forked" not in str(e):
                    code |= 2
            if not np.array_equal(quatvk.to_matrix(q), ref):  # a fresh default context
                code |= 4
            if not np.array_equal(quatvk.to_matrix(q, ctx=quatvk.Context()), ref):
                code |= 8
        except BaseException:
            code |= 16
        os.write(w, bytes([code]))
        os._exit(0)
    os.close(w)
    status = _wait(pid)
    got = os.read(r, 1)
    os.close(r)
    assert os.WIFEXITED(status) and got == b"\x00", (status, got)
    # the parent's contexts still work
    assert np.array_equal(quatvk.to_matrix(q, ctx=gpu), ref) and np.array_equal(quatvk.to_matrix(q), ref)
