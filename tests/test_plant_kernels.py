"""The plant's forward-dynamics kernel ``<robot>_plant_fd`` (codegen/kernels.py).

* The articulated-body kernel (Featherstone's algorithm, symbolic/articulated_body.py) against
  the Cholesky kernel (H and the bias of the model, factorized) at random states and random
  physical parameters on the Panda, the UR5, the spatial elbow, two planar arms and a
  revolute–prismatic arm with a merged payload, to 1e-12;
  and against Pinocchio's ``aba`` (the URDF models for the Panda and the UR5, the hand-made
  oracle spec for the spatial elbow), skipped when Pinocchio is not installed.
* Its pivots (the articulated inertias D_i) decide positive definiteness as the Cholesky
  pivots do: all > 0 iff H's eigenvalues are all > 0, on parameters that make H indefinite.
* The rule (``plant_algorithm``) and the generated plant: the kernel the plant is built with.
* The shared-trigonometry rebuild is exact: the four-bar's kernel with two sin/cos calls gives
  the doubles of the kernel with four.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.codegen import kernels
from roboadapt.symbolic import articulated_body
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
_MODELS: dict = {}


#: a revolute joint, then a prismatic slider with a payload at a rotated offset (a fixed body
#: merged into the slider), gravity in the plane: a robot no bundled file covers
SLIDER = """
name: rp_slider_fd
gravity: [0, -9.81, 0]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], friction: {viscous: 0.2}}
  - {name: d2, type: prismatic, limits: [0, 1]}
bodies:
  - {name: link1, parent: base, joint: {type: revolute, axis: [0, 0, 1], position: q1},
     mass: 1.0, com: [0.2, 0, 0], inertia: {ixx: 0.01, iyy: 0.02, izz: 0.02}}
  - {name: slider, parent: link1, joint: {type: prismatic, axis: [1, 0, 0], position: d2},
     mass: 0.5, com: [0, 0.05, 0], inertia: {ixx: 0.002, iyy: 0.01, izz: 0.01}}
payloads:
  - {name: pl, body: slider, origin: {xyz: [0.1, 0, 0.02], rpy: [0.3, 0, 0.5]}, mass: 0.7,
     com: [0.02, 0, 0], inertia: {ixx: 0.001, iyy: 0.002, izz: 0.003}}
"""


def model_of(name, tmp_path_factory=None):
    if name not in _MODELS:
        if name == "rp_slider":
            path = tmp_path_factory.mktemp("slider") / "rp_slider.yaml"
            path.write_text(SLIDER)
        else:
            path = ROOT / "robots" / f"{name}.yaml"
        _MODELS[name] = build_model(load(path))
    return _MODELS[name]


def random_physical_pi(model, rng):
    """Nominal π with every body's mass scaled and its inertia about the origin grown by a
    random positive-definite matrix (so the spatial inertias stay physical)."""
    pi = np.array(model.pi_nominal, dtype=float)
    names = [p.kind for p in model.params]
    owners = [p.owner for p in model.params]
    for owner in set(owners):
        idx = {k: i for i, (k, o) in enumerate(zip(names, owners)) if o == owner}
        if "m" not in idx:
            continue
        s = rng.uniform(0.5, 2.0)
        for k in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz"):
            if k in idx:
                pi[idx[k]] *= s
        A = rng.normal(size=(3, 3)) * 0.01
        extra = A @ A.T
        for k, (r, c) in {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixy": (0, 1), "Ixz": (0, 2),
                          "Iyz": (1, 2)}.items():
            if k in idx:
                pi[idx[k]] += extra[r, c]
    return pi


def evaluate(f, *args):
    return [np.asarray(v, dtype=float).ravel() for v in f(*args)]


ARMS = ["panda", "ur5", "spatial_elbow", "planar_3link", "two_link_gravity", "rp_slider"]


@pytest.mark.parametrize("name", ARMS)
def test_articulated_body_equals_cholesky(name, tmp_path_factory):
    model = model_of(name, tmp_path_factory)
    assert articulated_body.applicable(model.robot)
    aba, chol = kernels.plant_forward_dynamics_aba(model), kernels.plant_forward_dynamics(model)
    rng = np.random.default_rng(11)
    n = model.n
    worst = 0.0
    for k in range(60):
        pi = model.pi_nominal if k < 20 else random_physical_pi(model, rng)
        args = [rng.uniform(-np.pi, np.pi, n), rng.normal(size=n) * 2, rng.normal(size=n) * 10, pi,
                rng.uniform(0, 1, n), rng.uniform(0, 1, n)]
        (x1, p1), (x0, p0) = evaluate(aba, *args), evaluate(chol, *args)
        assert np.all(p1 > 0) and np.all(p0 > 0)
        worst = max(worst, np.abs(x1 - x0).max() / max(1.0, np.abs(x0).max()))
    assert worst <= 1e-12, worst


@pytest.mark.parametrize("name", ["panda", "spatial_elbow"])
def test_articulated_body_pivots_decide_definiteness(name):
    """Parameters pushed until H is sometimes indefinite: the articulated inertias are all > 0
    exactly when H's eigenvalues are (the leaf-to-root elimination of H)."""
    model = model_of(name)
    aba = kernels.plant_forward_dynamics_aba(model)
    fH = model.function("plant_H")
    rng = np.random.default_rng(5)
    n, npi = model.n, len(model.params)
    seen = {True: 0, False: 0}
    for _ in range(200):
        pi = np.array(model.pi_nominal) + rng.normal(size=npi) * rng.choice([0.0, 0.02, 0.2])
        q = rng.uniform(-np.pi, np.pi, n)
        eig = np.linalg.eigvalsh(np.asarray(fH(q, pi)))
        if np.min(np.abs(eig)) < 1e-9:          # too close to singular to call
            continue
        _, piv = evaluate(aba, q, np.zeros(n), np.zeros(n), pi, np.zeros(n), np.zeros(n))
        pd = bool(np.all(eig > 0))
        assert bool(np.all(piv > 0)) == pd
        seen[pd] += 1
    assert seen[True] >= 10 and seen[False] >= 10, seen


def test_rule_and_generated_plant(tmp_path):
    """ABA where it applies, Cholesky for the four-bar's coupled absolute angles; the plant's
    kernel is the rule's."""
    assert kernels.plant_algorithm(model_of("panda")) == "articulated-body"
    assert kernels.plant_algorithm(model_of("one_link")) == "articulated-body"
    fourbar = model_of("fourbar_arm")
    assert not articulated_body.applicable(fourbar.robot)
    assert kernels.plant_algorithm(fourbar) == "cholesky"
    with pytest.raises(ValueError, match="one joint per coordinate"):
        kernels.plant_forward_dynamics_aba(fourbar)
    rng = np.random.default_rng(2)
    for name, ref in (("spatial_elbow", kernels.plant_forward_dynamics_aba), ("fourbar_arm",
                                                                             kernels.plant_forward_dynamics)):
        model = model_of(name)
        f, g = kernels.kernel_functions(model)["plant_fd"], ref(model)
        for _ in range(5):
            args = [rng.uniform(-3, 3, model.n), rng.normal(size=model.n), rng.normal(size=model.n),
                    model.pi_nominal, np.zeros(model.n), np.zeros(model.n)]
            assert all(np.array_equal(a, b) for a, b in zip(evaluate(f, *args), evaluate(g, *args)))


def _trig_calls(f):
    return sum(f.instruction_id(k) in (ca.OP_SIN, ca.OP_COS) for k in range(f.n_instructions()))


def test_shared_trig_is_exact(monkeypatch):
    model = model_of("fourbar_arm")
    shared = kernels.plant_forward_dynamics(model)
    monkeypatch.setattr(kernels, "_shared_trig", lambda inputs, outputs: outputs)
    plain = kernels.plant_forward_dynamics(model)
    assert _trig_calls(plain) == 4 and _trig_calls(shared) == 2
    rng = np.random.default_rng(7)
    for _ in range(300):
        args = [rng.uniform(-4, 4, 2), rng.normal(size=2) * 3, rng.normal(size=2) * 5, model.pi_nominal,
                rng.uniform(0, 1, 2), rng.uniform(0, 1, 2)]
        # bit patterns, so that a signed zero would count (the docstring's one exception needs q₁ = q₂)
        assert all(np.array_equal(np.asarray(a, float).view(np.uint64), np.asarray(b, float).view(np.uint64))
                   for a, b in zip(evaluate(shared, *args), evaluate(plain, *args)))


# ------------------------------------------------------------------ Pinocchio

@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_articulated_body_matches_pinocchio_urdf(name):
    pin = pytest.importorskip("pinocchio")
    try:
        from test_urdf_pinocchio import CASES, friction, order, pin_model, share
        _, rel, lock, payload = CASES[name]
        pm = pin_model(share(rel), lock, payload)
    except (ImportError, FileNotFoundError) as exc:     # example-robot-data missing
        pytest.skip(f"URDF models not available: {exc}")
    model = model_of(name)
    robot = model.robot
    idx = order(pm, robot)
    data = pm.createData()
    aba = kernels.plant_forward_dynamics_aba(model)
    rng = np.random.default_rng(3)
    n = model.n
    for _ in range(20):
        q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n) * 10
        fv, fc = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
        Q, V, T = np.zeros(pm.nq), np.zeros(pm.nv), np.zeros(pm.nv)
        Q[idx], V[idx] = q, qd
        T[idx] = tau - friction(robot, qd) - fv * qd - fc * np.sign(qd)
        ref = pin.aba(pm, data, Q, V, T)[idx]
        qdd, _ = evaluate(aba, q, qd, tau, model.pi_nominal, fv, fc)
        assert np.abs(qdd - ref).max() <= 1e-10 * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("which", ["nominal", "random"])
def test_articulated_body_matches_pinocchio_spatial_elbow(which):
    pin = pytest.importorskip("pinocchio")
    try:
        from tests.oracle import pinocchio_model as pmod
    except ImportError:
        from oracle import pinocchio_model as pmod
    from test_serial_arms_vs_oracle import case
    model, spec, _, pi_f = case("spatial_elbow", which)
    pm = pmod.build_model(spec)
    data = pm.createData()
    aba = kernels.plant_forward_dynamics_aba(model)
    fv_model = np.array([0.1, 0.1, 0.05])           # the friction pi_f carries (FRICTION there)
    rng = np.random.default_rng(8)
    for _ in range(20):
        q, qd, tau = rng.uniform(-np.pi, np.pi, 3), rng.normal(size=3), rng.normal(size=3) * 10
        ref = pin.aba(pm, data, q, qd, tau - fv_model * qd)
        qdd, _ = evaluate(aba, q, qd, tau, pi_f, np.zeros(3), np.zeros(3))
        assert np.abs(qdd - ref).max() <= 1e-10 * max(1.0, np.abs(ref).max())
