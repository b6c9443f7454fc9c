"""Kinetic and potential energy, inertia matrix H and gravity vector g (thesis §2.1).

Every body contributes, with its standard parameters π_b (see
:mod:`roboadapt.symbolic.parameters`) and body-frame linear velocity v and angular
velocity ω of its frame origin,

    T_b = ½ m vᵀv + (m c)·(v × ω) + ½ ωᵀ I_o ω,        G_b = −gᵀ (m p + R (m c)),

so T = ½ q̇ᵀ H(q) q̇ and G(q) are linear in the standard parameters.
"""
from __future__ import annotations

import casadi as ca

from .description import Robot
from .kinematics import Kinematics


def body_velocities(kin: Kinematics, qd: ca.SX, body: str):
    """(v, ω) of a body frame, both in that body's frame: v = Rᵀṗ, [ω]× = RᵀṘ."""
    R, p = kin.R[body], kin.p[body]
    pd = ca.jtimes(p, kin.q, qd)
    Rd = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), kin.q, qd), 3, 3)
    W = ca.mtimes(R.T, Rd)
    omega = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
    return ca.mtimes(R.T, pd), omega


def energies(robot: Robot, kin: Kinematics, qd: ca.SX, pi: dict):
    """Kinetic energy T(q, q̇) and potential G(q) (§2.1), linear in the parameters.

    ``pi[body][kind]`` is the SX of each standard parameter (missing kinds are 0).
    """
    T, G = ca.SX(0), ca.SX(0)
    g = ca.vertcat(*[kin.constants.get(float(x)) for x in robot.gravity])
    for body in robot.bodies:
        par = pi[body.name]
        get = lambda k: par.get(k, ca.SX(0))  # noqa: E731
        m = get("m")
        mc = ca.vertcat(get("mx"), get("my"), get("mz"))
        Io = ca.vertcat(ca.horzcat(get("Ixx"), get("Ixy"), get("Ixz")),
                        ca.horzcat(get("Ixy"), get("Iyy"), get("Iyz")),
                        ca.horzcat(get("Ixz"), get("Iyz"), get("Izz")))
        v, w = body_velocities(kin, qd, body.name)
        T += 0.5 * m * ca.dot(v, v) + ca.dot(mc, ca.cross(v, w)) + 0.5 * ca.dot(w, ca.mtimes(Io, w))
        if robot.gravity.any():
            G -= ca.dot(g, m * kin.p[body.name] + ca.mtimes(kin.R[body.name], mc))
    return T, G


def inertia_matrix(T: ca.SX, qd: ca.SX) -> ca.SX:
    """H = ∂²T/∂q̇² (T = ½ q̇ᵀHq̇, §2.1)."""
    H, _ = ca.hessian(T, qd)
    return H


def gravity_vector(G: ca.SX, q: ca.SX) -> ca.SX:
    """g = ∂G/∂q (§2.1)."""
    return ca.gradient(G, q)
