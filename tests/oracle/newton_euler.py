"""First-principles rigid-body dynamics oracle (numpy only, no Pinocchio).

Robot spec
----------
A plain dict::

    spec = {
      "gravity": [gx, gy, gz],     # gravitational acceleration in the base frame (m/s^2)
      "joints": [                   # topological order, joint i moves q[i]
        {"parent": -1,              # parent joint/body index, -1 = fixed base
         "xyz": [x, y, z],          # joint origin in the parent body frame
         "rpy": [r, p, y],          # URDF convention R = Rz(y) @ Ry(p) @ Rx(r)
         "axis": [ax, ay, az],      # joint axis in the joint frame (normalised here)
         "type": "revolute" | "prismatic",
         "mass": m,
         "com": [cx, cy, cz],       # centre of mass in the body frame
         "inertia": 3x3,            # inertia about the COM, body-frame axes
        }, ...]
    }

Body frame i = parent body frame . Trans(xyz) . Rot(rpy) . Motion(axis, q[i]).
The axis is normalised and the inertia symmetrised ((I + I^T) / 2), exactly as
:mod:`tests.oracle.pinocchio_model` does, so both oracles see the same robot.

Conventions
-----------
All spatial quantities are handled as pairs of 3-vectors expressed in the
*body* frame, with the body-frame origin as reference point:

* motion vector  (w, v)  -- angular velocity, linear velocity of the body point
  currently at the frame origin (Featherstone's spatial velocity);
* force vector   (n, f)  -- moment about the frame origin, force.

Every routine is written with only analytic operations (+, *, sin, cos), and
the working dtype is promoted from the inputs, so all functions accept complex
``q``. This is what makes complex-step differentiation of :func:`mass_matrix`
possible (see :func:`mass_matrix_partials`).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "forward_kinematics",
    "rnea",
    "mass_matrix",
    "gravity_torque",
    "coriolis_vector",
    "mass_matrix_partials",
    "mass_matrix_dot",
    "christoffel_coriolis_matrix",
    "slotine_li_torque",
    "rpy_to_matrix",
]

#: Imaginary step for complex-step differentiation. The complex-step derivative
#: Im f(x + i h) / h has truncation error O(h^2) and no subtractive
#: cancellation, so any tiny h gives derivatives exact to machine precision.
COMPLEX_STEP = 1e-30


# --------------------------------------------------------------------------
# small geometry helpers
# --------------------------------------------------------------------------
def _cross(a, b):
    return np.array(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def _skew(a):
    return np.array(
        [
            [0.0, -a[2], a[1]],
            [a[2], 0.0, -a[0]],
            [-a[1], a[0], 0.0],
        ]
    )


def rpy_to_matrix(rpy):
    """URDF roll-pitch-yaw to rotation matrix: R = Rz(yaw) @ Ry(pitch) @ Rx(roll)."""
    r, p, y = (float(x) for x in rpy)
    cr, sr = np.cos(r), np.sin(r)
    cp, sp = np.cos(p), np.sin(p)
    cy, sy = np.cos(y), np.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _axis_angle(axis, angle):
    """Rodrigues' formula; analytic in ``angle`` (works for complex angles)."""
    k = _skew(axis)
    c, s = np.cos(angle), np.sin(angle)
    return np.eye(3) * c + s * k + (1.0 - c) * np.outer(axis, axis)


# --------------------------------------------------------------------------
# spec parsing
# --------------------------------------------------------------------------
class _Body:
    __slots__ = ("parent", "p0", "R0", "axis", "revolute", "sw", "sv", "m", "mc", "Io")


def _parse(spec):
    bodies = []
    for i, js in enumerate(spec["joints"]):
        b = _Body()
        b.parent = int(js.get("parent", i - 1))
        if not (-1 <= b.parent < i):
            raise ValueError(f"joint {i}: parent {b.parent} is not an earlier joint")
        b.p0 = np.asarray(js.get("xyz", [0.0, 0.0, 0.0]), dtype=float).reshape(3)
        b.R0 = rpy_to_matrix(js.get("rpy", [0.0, 0.0, 0.0]))
        axis = np.asarray(js["axis"], dtype=float).reshape(3)
        nrm = np.linalg.norm(axis)
        if nrm == 0.0:
            raise ValueError(f"joint {i}: zero axis")
        b.axis = axis / nrm
        jtype = js.get("type", "revolute")
        if jtype not in ("revolute", "prismatic", "continuous"):
            raise ValueError(f"joint {i}: unsupported type {jtype!r}")
        b.revolute = jtype != "prismatic"
        zero = np.zeros(3)
        # Motion subspace S = (sw, sv), constant in the body frame for both
        # joint kinds (a rotation about `axis` leaves `axis` invariant).
        b.sw, b.sv = (b.axis, zero) if b.revolute else (zero, b.axis)
        m = float(js["mass"])
        c = np.asarray(js.get("com", [0.0, 0.0, 0.0]), dtype=float).reshape(3)
        ic = np.asarray(js["inertia"], dtype=float).reshape(3, 3)
        ic = 0.5 * (ic + ic.T)
        b.m = m
        b.mc = m * c
        # parallel-axis theorem: inertia about the body-frame origin
        b.Io = ic + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        bodies.append(b)
    return bodies


def _n(spec):
    return len(spec["joints"])


def _vec(x, n, name):
    a = np.asarray(x)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.iscomplexobj(a):
        a = a.astype(float)
    return a


def _joint_transform(b, qi):
    """Pose (R, p) of body frame in parent body frame for joint coordinate qi."""
    if b.revolute:
        return b.R0 @ _axis_angle(b.axis, qi), b.p0 + 0.0 * qi
    return b.R0 + 0.0 * qi, b.p0 + b.R0 @ (b.axis * qi)


# --------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------
def forward_kinematics(spec, q):
    """World pose of every body frame.

    Returns a list, one entry per joint, of ``(R_world_body (3,3), p_world_body (3,))``.
    """
    bodies = _parse(spec)
    q = _vec(q, len(bodies), "q")
    out = []
    for i, b in enumerate(bodies):
        R, p = _joint_transform(b, q[i])
        if b.parent < 0:
            out.append((R, p))
        else:
            Rp, pp = out[b.parent]
            out.append((Rp @ R, pp + Rp @ p))
    return out


# --------------------------------------------------------------------------
# recursive Newton-Euler
# --------------------------------------------------------------------------
def _rnea(bodies, q, qd, qdd, gravity):
    n = len(bodies)
    dtype = np.result_type(q, qd, qdd, float)
    g = np.asarray(gravity, dtype=float).reshape(3)

    w = [None] * n
    v = [None] * n
    pose = [None] * n
    fn = [None] * n  # moment about body origin (body frame)
    ff = [None] * n  # force (body frame)

    base_w = np.zeros(3, dtype=dtype)
    base_v = np.zeros(3, dtype=dtype)
    base_dw = np.zeros(3, dtype=dtype)
    base_dv = -g.astype(dtype)  # gravity modelled as a fictitious base acceleration
    dw = [None] * n
    dv = [None] * n

    # ---- outward pass: velocities and (spatial) accelerations
    for i, b in enumerate(bodies):
        R, p = _joint_transform(b, q[i])
        pose[i] = (R, p)
        if b.parent < 0:
            wp, vp, dwp, dvp = base_w, base_v, base_dw, base_dv
        else:
            j = b.parent
            wp, vp, dwp, dvp = w[j], v[j], dw[j], dv[j]
        Rt = R.T
        # change of reference point parent origin -> child origin, then rotate
        wi = Rt @ wp + b.sw * qd[i]
        vi = Rt @ (vp + _cross(wp, p)) + b.sv * qd[i]
        sqd_w = b.sw * qd[i]
        sqd_v = b.sv * qd[i]
        # a_i = X a_parent + S qdd + v_i x (S qd)
        dwi = Rt @ dwp + b.sw * qdd[i] + _cross(wi, sqd_w)
        dvi = (
            Rt @ (dvp + _cross(dwp, p))
            + b.sv * qdd[i]
            + _cross(wi, sqd_v)
            + _cross(vi, sqd_w)
        )
        w[i], v[i], dw[i], dv[i] = wi, vi, dwi, dvi

        # f = I a + v x* (I v), spatial inertia about the body origin:
        #   I (w, v) = (Io w + mc x v,  m v - mc x w)
        h_ang = b.Io @ wi + _cross(b.mc, vi)
        h_lin = b.m * vi - _cross(b.mc, wi)
        Ia_ang = b.Io @ dwi + _cross(b.mc, dvi)
        Ia_lin = b.m * dvi - _cross(b.mc, dwi)
        # (w, v) x* (n, f) = (w x n + v x f,  w x f)
        fn[i] = Ia_ang + _cross(wi, h_ang) + _cross(vi, h_lin)
        ff[i] = Ia_lin + _cross(wi, h_lin)

    # ---- inward pass: project onto the joint axis, accumulate into parents
    tau = np.zeros(n, dtype=dtype)
    for i in range(n - 1, -1, -1):
        b = bodies[i]
        tau[i] = b.sw @ fn[i] + b.sv @ ff[i]
        if b.parent >= 0:
            R, p = pose[i]
            f_par = R @ ff[i]
            fn[b.parent] = fn[b.parent] + R @ fn[i] + _cross(p, f_par)
            ff[b.parent] = ff[b.parent] + f_par
    return tau


def rnea(spec, q, qd, qdd):
    """Inverse dynamics tau = H(q) qdd + C(q, qd) qd + g(q) by recursive Newton-Euler.

    Outward pass propagates spatial velocity/acceleration with gravity as a
    base acceleration ``-gravity``; inward pass accumulates spatial forces and
    projects each onto its joint's motion subspace (torque about the axis for
    revolute joints, force along the axis for prismatic joints).
    """
    bodies = _parse(spec)
    n = len(bodies)
    return _rnea(bodies, _vec(q, n, "q"), _vec(qd, n, "qd"), _vec(qdd, n, "qdd"), spec["gravity"])


def _mass_matrix(bodies, q):
    n = len(bodies)
    dtype = np.result_type(q, float)
    H = np.zeros((n, n), dtype=dtype)
    zero = np.zeros(n)
    eye = np.eye(n)
    for j in range(n):
        H[:, j] = _rnea(bodies, q, zero, eye[j], (0.0, 0.0, 0.0))
    return H


def mass_matrix(spec, q):
    """Joint-space inertia matrix H(q): column j = rnea(q, 0, e_j) with zero gravity."""
    bodies = _parse(spec)
    return _mass_matrix(bodies, _vec(q, len(bodies), "q"))


def gravity_torque(spec, q):
    """Generalized gravity g(q) = rnea(q, 0, 0)."""
    n = _n(spec)
    z = np.zeros(n)
    return rnea(spec, q, z, z)


def coriolis_vector(spec, q, qd):
    """Coriolis/centrifugal vector C(q, qd) qd = rnea(q, qd, 0) - g(q)."""
    bodies = _parse(spec)
    n = len(bodies)
    q = _vec(q, n, "q")
    qd = _vec(qd, n, "qd")
    z = np.zeros(n)
    return _rnea(bodies, q, qd, z, spec["gravity"]) - _rnea(bodies, q, z, z, spec["gravity"])


# --------------------------------------------------------------------------
# exact derivatives of H by complex-step differentiation
# --------------------------------------------------------------------------
def _mass_matrix_partials(bodies, q):
    n = len(bodies)
    q = np.asarray(q, dtype=float)
    D = np.zeros((n, n, n))
    for k in range(n):
        qc = q.astype(complex)
        qc[k] += 1j * COMPLEX_STEP
        D[k] = _mass_matrix(bodies, qc).imag / COMPLEX_STEP
    return D


def mass_matrix_partials(spec, q):
    """D[k] = dH/dq_k, shape (n, n, n), by complex-step differentiation.

    Method: H(q) is a real-analytic function of q built only from +, *, sin
    and cos, and :func:`mass_matrix` evaluates it with complex arithmetic.
    For a real-analytic f, f(q + i h e_k) = f(q) + i h df/dq_k - h^2/2 f'' + ...,
    so Im f(q + i h e_k) / h = df/dq_k + O(h^2). There is no subtraction of
    nearly equal numbers, so with h = 1e-30 the result is exact to machine
    precision (unlike finite differences, whose truncation/round-off trade-off
    caps accuracy at ~1e-8).
    """
    bodies = _parse(spec)
    q = np.asarray(q, dtype=float)
    if q.shape != (len(bodies),):
        raise ValueError(f"q must have shape ({len(bodies)},)")
    return _mass_matrix_partials(bodies, q)


def mass_matrix_dot(spec, q, qd):
    """dH/dt = sum_k dH/dq_k qd_k, via one complex-step directional derivative along qd."""
    bodies = _parse(spec)
    n = len(bodies)
    q = np.asarray(q, dtype=float).reshape(n)
    qd = np.asarray(qd, dtype=float).reshape(n)
    return _mass_matrix(bodies, q + 1j * COMPLEX_STEP * qd).imag / COMPLEX_STEP


def _christoffel_from_partials(D, qd):
    # C_ij = 1/2 sum_k (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) qd_k,  D[k, i, j] = dH_ij/dq_k
    t1 = np.einsum("kij,k->ij", D, qd)
    t2 = np.einsum("jik,k->ij", D, qd)
    t3 = np.einsum("ijk,k->ij", D, qd)
    return 0.5 * (t1 + t2 - t3)


def christoffel_coriolis_matrix(spec, q, qd):
    """Christoffel-symbol Coriolis matrix C(q, qd), shape (n, n).

    C_ij = 1/2 sum_k (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) qd_k, where all
    partials dH/dq_k are obtained exactly (to machine precision) by
    complex-step differentiation of :func:`mass_matrix`; see
    :func:`mass_matrix_partials`. No finite differences are used.
    This C satisfies C qd = :func:`coriolis_vector` and dH/dt - 2C skew.
    """
    bodies = _parse(spec)
    n = len(bodies)
    q = np.asarray(q, dtype=float).reshape(n)
    qd = np.asarray(qd, dtype=float).reshape(n)
    return _christoffel_from_partials(_mass_matrix_partials(bodies, q), qd)


def slotine_li_torque(spec, q, qd, qd_r, qdd_r):
    """Slotine-Li reference torque H(q) qdd_r + C(q, qd) qd_r + g(q).

    C is the Christoffel-symbol Coriolis matrix of
    :func:`christoffel_coriolis_matrix` (dH/dq_k by complex-step
    differentiation, exact to machine precision). With qd_r = qd and
    qdd_r = qdd this reduces to :func:`rnea`.
    """
    bodies = _parse(spec)
    n = len(bodies)
    q = np.asarray(q, dtype=float).reshape(n)
    qd = np.asarray(qd, dtype=float).reshape(n)
    qd_r = np.asarray(qd_r, dtype=float).reshape(n)
    qdd_r = np.asarray(qdd_r, dtype=float).reshape(n)
    H = _mass_matrix(bodies, q)
    C = _christoffel_from_partials(_mass_matrix_partials(bodies, q), qd)
    z = np.zeros(n)
    g = _rnea(bodies, q, z, z, spec["gravity"])
    return H @ qdd_r + C @ qd_r + g
