"""Build the neutral robot ``spec`` (see :mod:`tests.oracle.newton_euler`) as a
Pinocchio model, and thin wrappers around Pinocchio's dynamics algorithms.

Joint placement / bodies
------------------------
Each spec joint i becomes a Pinocchio joint named ``"joint_<i>"`` whose
``jointPlacement`` (pose of the joint frame in the parent joint frame) is
SE3(R = Rz(yaw) Ry(pitch) Rx(roll), t = xyz) = Translation(xyz) . Rotation(rpy).
Joint types: ``JointModelRX/RY/RZ`` / ``JointModelPX/PY/PZ`` when the
(normalised) axis is exactly +x/+y/+z, otherwise
``JointModelRevoluteUnaligned`` / ``JointModelPrismaticUnaligned``. The body is
attached with ``appendBodyToJoint(jid, pin.Inertia(mass, com, I_com), SE3.Identity())``
(inertia symmetrised, as in the numpy oracle). ``model.gravity`` is
``pin.Motion(linear=spec["gravity"], angular=0)``.

Joint ordering (important for trees)
------------------------------------
Pinocchio's CRBA / Coriolis-matrix algorithms assume every subtree occupies a
contiguous range of velocity indices (depth-first ordering). A spec in merely
topological order need not satisfy this (e.g. parents ``[-1, -1, 0]``), and
``pin.crba`` then silently returns a wrong matrix. ``build_model`` therefore adds
the joints in depth-first pre-order (children in increasing spec index); when
the spec is already depth-first this is the identity. All wrapper functions
below take and return vectors/matrices in **spec order** and do the
permutation internally (recovered from the joint names, see
:func:`spec_to_model_index`). Models not built here (joint names not of the
form ``joint_<i>``) are used with the identity permutation.

Dynamic-parameter ordering
--------------------------
Verified against ``pin.Inertia.toDynamicParameters()`` on pin 4.1.0 (and by
``test_dynamic_parameter_ordering``): for each body, 10 numbers

    [m, m*cx, m*cy, m*cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]

where c is the centre of mass in the joint frame and I = I_com + m S(c)^T S(c)
is the inertia about the *joint-frame origin* (parallel-axis theorem), in
joint-frame axes. Note the lower-triangular ordering Ixx, Ixy, Iyy, Ixz, Iyz,
Izz (not Ixx, Iyy, Izz, ...). :func:`dynamic_parameters` stacks the bodies in
spec order and :func:`regressor` orders its 10-column blocks the same way, so
``regressor(model, q, qd, qdd) @ dynamic_parameters(model) == rnea(model, q, qd, qdd)``.
"""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin

__all__ = [
    "build_model",
    "spec_to_model_index",
    "forward_kinematics",
    "mass_matrix",
    "coriolis_matrix",
    "gravity_torque",
    "rnea",
    "regressor",
    "dynamic_parameters",
    "DYNAMIC_PARAMETER_NAMES",
]

#: Per-body ordering of Pinocchio's dynamic parameters (about the joint origin).
DYNAMIC_PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

_ALIGNED = {
    ("revolute", 0): pin.JointModelRX,
    ("revolute", 1): pin.JointModelRY,
    ("revolute", 2): pin.JointModelRZ,
    ("prismatic", 0): pin.JointModelPX,
    ("prismatic", 1): pin.JointModelPY,
    ("prismatic", 2): pin.JointModelPZ,
}

_NAME_RE = re.compile(r"^joint_(\d+)$")


def _joint_model(jtype, axis):
    kind = "prismatic" if jtype == "prismatic" else "revolute"
    for k in range(3):  # aligned joint types only for exactly +x / +y / +z
        e = np.zeros(3)
        e[k] = 1.0
        if np.array_equal(axis, e):
            return _ALIGNED[(kind, k)]()
    if kind == "revolute":
        return pin.JointModelRevoluteUnaligned(axis.copy())
    return pin.JointModelPrismaticUnaligned(axis.copy())


def _dfs_order(parents):
    children = {p: [] for p in range(-1, len(parents))}
    for i, p in enumerate(parents):
        children[p].append(i)
    order = []
    stack = list(reversed(children[-1]))
    while stack:
        i = stack.pop()
        order.append(i)
        stack.extend(reversed(children[i]))
    return order


def build_model(spec):
    """Return a ``pin.Model`` equivalent to ``spec`` (joints added depth-first)."""
    joints = spec["joints"]
    parents = []
    for i, js in enumerate(joints):
        parent = int(js.get("parent", i - 1))
        if not (-1 <= parent < i):
            raise ValueError(f"joint {i}: parent {parent} is not an earlier joint")
        parents.append(parent)

    model = pin.Model()
    model.name = "oracle"
    jid_of = {}
    for i in _dfs_order(parents):
        js = joints[i]
        parent_id = 0 if parents[i] < 0 else jid_of[parents[i]]
        axis = np.asarray(js["axis"], dtype=float).reshape(3)
        axis = axis / np.linalg.norm(axis)
        jtype = js.get("type", "revolute")
        if jtype not in ("revolute", "prismatic", "continuous"):
            raise ValueError(f"joint {i}: unsupported type {jtype!r}")
        r, p, y = (float(a) for a in js.get("rpy", [0.0, 0.0, 0.0]))
        placement = pin.SE3(
            pin.rpy.rpyToMatrix(r, p, y),  # Rz(y) @ Ry(p) @ Rx(r)
            np.asarray(js.get("xyz", [0.0, 0.0, 0.0]), dtype=float).reshape(3),
        )
        jid = model.addJoint(parent_id, _joint_model(jtype, axis), placement, f"joint_{i}")
        ic = np.asarray(js["inertia"], dtype=float).reshape(3, 3)
        ic = 0.5 * (ic + ic.T)
        inertia = pin.Inertia(
            float(js["mass"]),
            np.asarray(js.get("com", [0.0, 0.0, 0.0]), dtype=float).reshape(3),
            ic,
        )
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        jid_of[i] = jid
    n = len(joints)
    if model.nq != n or model.nv != n:
        raise RuntimeError("unexpected Pinocchio model dimensions")
    for jid in range(1, model.njoints):
        if model.idx_qs[jid] != jid - 1 or model.idx_vs[jid] != jid - 1:
            raise RuntimeError("joint index mismatch")
    model.gravity = pin.Motion(np.asarray(spec["gravity"], dtype=float).reshape(3), np.zeros(3))
    return model


def spec_to_model_index(model):
    """Array ``pos`` with ``pos[i]`` = Pinocchio velocity index of spec joint i
    (Pinocchio joint id ``pos[i] + 1``). Identity for non-``build_model`` models."""
    n = model.njoints - 1
    pos = np.full(n, -1, dtype=int)
    for jid in range(1, model.njoints):
        mt = _NAME_RE.match(model.names[jid])
        if mt is None or model.joints[jid].nv != 1:
            return np.arange(n)
        i = int(mt.group(1))
        if not (0 <= i < n) or pos[i] != -1:
            return np.arange(n)
        pos[i] = jid - 1
    return pos


def _to_model(x, pos):
    """spec-ordered vector -> Pinocchio-ordered vector."""
    x = np.asarray(x, dtype=float).reshape(len(pos))
    out = np.empty_like(x)
    out[pos] = x
    return out


def _vec_out(y, pos):
    return np.asarray(y, dtype=float).reshape(len(pos))[pos].copy()


def _mat_out(M, pos):
    n = len(pos)
    return np.asarray(M, dtype=float).reshape(n, n)[np.ix_(pos, pos)].copy()


def forward_kinematics(model, q):
    """List (spec order) of (R_world_body, p_world_body) per joint."""
    pos = spec_to_model_index(model)
    data = model.createData()
    pin.forwardKinematics(model, data, _to_model(q, pos))
    return [(data.oMi[int(k) + 1].rotation.copy(), data.oMi[int(k) + 1].translation.copy()) for k in pos]


def mass_matrix(model, q):
    """``pin.crba`` symmetrised (crba fills only the upper triangle), spec order."""
    pos = spec_to_model_index(model)
    data = model.createData()
    M = np.array(pin.crba(model, data, _to_model(q, pos)), copy=True).reshape(model.nv, model.nv)
    M = np.triu(M) + np.triu(M, 1).T
    return _mat_out(M, pos)


def coriolis_matrix(model, q, qd):
    """``pin.computeCoriolisMatrix``: C(q, qd), spec order."""
    pos = spec_to_model_index(model)
    data = model.createData()
    C = pin.computeCoriolisMatrix(model, data, _to_model(q, pos), _to_model(qd, pos))
    return _mat_out(C, pos)


def gravity_torque(model, q):
    """``pin.computeGeneralizedGravity``, spec order."""
    pos = spec_to_model_index(model)
    data = model.createData()
    return _vec_out(pin.computeGeneralizedGravity(model, data, _to_model(q, pos)), pos)


def rnea(model, q, qd, qdd):
    """``pin.rnea`` inverse dynamics (includes ``model.gravity``), spec order."""
    pos = spec_to_model_index(model)
    data = model.createData()
    tau = pin.rnea(model, data, _to_model(q, pos), _to_model(qd, pos), _to_model(qdd, pos))
    return _vec_out(tau, pos)


def regressor(model, q, qd, qdd):
    """``pin.computeJointTorqueRegressor`` -> Y (n, 10 n) with Y @ dynamic_parameters(model) = rnea.

    Rows are joints and 10-column blocks are bodies, both in spec order; each
    block is [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the joint
    origin (see module docstring). Gravity (``model.gravity``) is included.
    """
    pos = spec_to_model_index(model)
    n = len(pos)
    data = model.createData()
    Y = pin.computeJointTorqueRegressor(model, data, _to_model(q, pos), _to_model(qd, pos), _to_model(qdd, pos))
    # the Eigen->numpy converter turns a 1 x N matrix into a 1-D array: restore 2-D
    Y = np.array(Y, copy=True).reshape(n, 10 * n)
    cols = (10 * pos[:, None] + np.arange(10)[None, :]).ravel()
    return Y[np.ix_(pos, cols)].copy()


def dynamic_parameters(model):
    """Stacked ``model.inertias[jid].toDynamicParameters()`` in spec order."""
    pos = spec_to_model_index(model)
    return np.concatenate([np.asarray(model.inertias[int(k) + 1].toDynamicParameters()) for k in pos])
