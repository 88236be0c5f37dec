"""The Python side of the catalog of element-wise operations (host/src/catalog/elementwise.def):
quatvk.ELEMENTWISE against the catalog file, the module's functions and stubs, and quatvk.dask."""
import re

import numpy as np

import quatvk
import quatvk.dask as qd

from conftest import ROOT

DEF = ROOT / "host" / "src" / "catalog" / "elementwise.def"


def _catalog_rows():
    rows = re.findall(r"^QVK_ELEMENTWISE\((\w+),\s*(\w+),\s*(\w+),", DEF.read_text(), re.M)
    return [snake for _id, _api, snake in rows]


def test_table_is_the_catalog_in_order():
    assert list(quatvk.ELEMENTWISE) == _catalog_rows()
    ops_h = re.findall(r"^#define QVK_OP_(\w+) (\d+)$", (ROOT / "shaders" / "ops.h").read_text(), re.M)
    ids = [name.lower() for name, _ in ops_h if name != "COUNT"]
    assert ids == list(quatvk.ELEMENTWISE)


def test_every_row_is_exported_with_a_stub():
    stubs = (ROOT / "python" / "quatvk" / "_quatvk.pyi").read_text()
    for name in quatvk.ELEMENTWISE:
        assert callable(getattr(quatvk, name)), name
        assert name in quatvk.__all__, name
        assert re.search(rf"^def {name}\(", stubs, re.M), name


def _one_input(name):
    q = np.array([[0.1, -0.2, 0.3, 0.9]], np.float32)
    q /= np.linalg.norm(q)
    if name.startswith("from_matrix"):
        return (quatvk.to_matrix(q),)
    if name in ("from_rotvec", "from_euler", "from_mrp"):
        return (np.array([[0.1, 0.2, 0.3]], np.float32),) + (("xyz",) if name == "from_euler" else ())
    if name == "from_axis_angle":
        return (np.array([[1, 0, 0, 0.5]], np.float32),)
    if name == "rotate":
        return (q, np.array([[1, 2, 3]], np.float32))
    if name == "multiply":
        return (q, q)
    if name == "to_euler":
        return (q, "xyz")
    if name.startswith("pose_"):
        pose = np.concatenate([q, np.array([[1, -2, 0.5]], np.float32)], axis=1)
        return {"pose_apply": (pose, np.array([[1, 2, 3]], np.float32)),
                "pose_apply_inverse": (pose, np.array([[1, 2, 3]], np.float32)),
                "pose_compose": (pose, pose),
                "pose_from_matrix4": (quatvk.pose_to_matrix4(pose),),
                "pose_from_exp_coords": (quatvk.pose_to_exp_coords(pose),),
                "pose_from_dual_quat": (quatvk.pose_to_dual_quat(pose),)}.get(name, (pose,))
    return (q,)


def test_item_shapes_are_the_functions_outputs():
    for name, shape in quatvk.ELEMENTWISE.items():
        out = getattr(quatvk, name)(*_one_input(name))
        if isinstance(out, tuple):  # to_axis_angle (axis, angle), to_euler (angles, gimbal): packed by dask
            width = sum(1 if o.ndim == 1 else o.shape[1] for o in out)
            assert (name, (width,)) in (("to_axis_angle", shape), ("to_euler", (shape[0] + 1,))), name
        else:
            assert out.shape[1:] == shape, name


def test_dask_has_a_helper_for_every_row():
    for name, shape in quatvk.ELEMENTWISE.items():
        assert callable(getattr(qd, name)), name
        assert name in qd.__all__, name
        if name not in ("to_axis_angle", "to_euler"):
            assert qd._ITEM[name] == shape, name
    assert set(qd._ITEM) == (set(quatvk.ELEMENTWISE) - {"to_axis_angle", "to_euler"}) | {"slerp", "nlerp"}
