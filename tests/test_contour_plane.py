"""A contour that is a plane in space (thesis §8.4.3 with x ∈ R², y ∈ R): the document, the
integrated dynamics, the laws, the MuJoCo plant.

Truth used here, independent of roboadapt's symbolic code:

* the numpy Newton–Euler oracle (``tests/oracle/newton_euler.py``) of ``spatial_elbow`` transcribed
  by hand (``tests/test_serial_arms_vs_oracle.py``): its forward kinematics (the grip point, its
  Jacobian by complex step), mass matrix H and bias C q̇ + g;
* Z = ∂q/∂σ from the oracle's Jacobian (J_p Z = [a₁ a₂], and a finite difference of the oracle's
  own Newton solution q(σ)), so M = ZᵀHZ (eq. 8-3) and g_θ = Zᵀg are recomputed from scratch;
* the rigid contact solved as a constrained joint-space system with a Lagrange multiplier r_n
  (the second method): the laws' claims r_n = ε, σ̈ = u, ÿ + k₀ẏ = ε₀ off the surface, the
  adaptive law's V̇ = −K_d|s|², and the contact guarantee's bound attained by the worst disturbance;
* MuJoCo's contact force (a plant nobody here wrote) against eq. 8-32's prediction.
"""
from __future__ import annotations

import copy
import filecmp
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from roboadapt.runtime.cli import main
from roboadapt.runtime.contour_control import ContourConfigError
from roboadapt.runtime.contour_plane import PlaneContourController, PlaneContourModel, check_plane_guarantee
from roboadapt.symbolic.description import DescriptionError
from roboadapt.symbolic.integrated import build_integrated
from roboadapt.symbolic.mechanism import default_plane_axes, load, validate

try:  # rootdir on sys.path (python -m pytest)
    from tests.oracle import newton_euler as ne
    from tests.test_serial_arms_vs_oracle import SPATIAL_DH, spatial_elbow_physical, spatial_elbow_spec
except ImportError:  # pragma: no cover
    from oracle import newton_euler as ne
    from test_serial_arms_vs_oracle import SPATIAL_DH, spatial_elbow_physical, spatial_elbow_spec

ROOT = Path(__file__).resolve().parents[1]
MECH = ROOT / "robots" / "mechanisms" / "elbow_plane.yaml"
SCN = ROOT / "robots" / "scenarios" / "mechanisms" / "elbow_plane_force.yaml"
SPEC = spatial_elbow_spec(spatial_elbow_physical())
FV = np.array([0.1, 0.1, 0.05])          # the YAML's viscous friction (the oracle has none)


@pytest.fixture(scope="module")
def im():
    return build_integrated(load(MECH))


@pytest.fixture(scope="module")
def cm(im):
    return PlaneContourModel(im)


# ----------------------------------------------------------------------------- the oracle's geometry


def tip(q):
    """The forearm DH frame's origin (the grip point) from the oracle's kinematics (accepts complex q)."""
    R, p = ne.forward_kinematics(SPEC, q)[-1]
    return p + R @ np.array([SPATIAL_DH[-1][1], 0.0, SPATIAL_DH[-1][0]])


def tip_jac(q, h=1e-30):
    q = np.asarray(q, float)
    return np.column_stack([np.imag(tip(q + 1j * h * e)) / h for e in np.eye(3)])


def tip_jdot_qd(q, qd, h=1e-5):
    """J̇_p q̇ by a central difference of the complex-step Jacobian along q̇."""
    return (tip_jac(q + h * qd) - tip_jac(q - h * qd)) @ qd / (2 * h)


def oracle_q(target, seed):
    q = np.array(seed, float)
    for _ in range(60):
        r = np.real(tip(q)) - target
        if np.linalg.norm(r) < 1e-14:
            break
        q = q - np.linalg.solve(tip_jac(q), r)
    assert np.linalg.norm(np.real(tip(q)) - target) < 1e-12
    return q


def frame(k):
    pl = k.plane
    return pl["point"], np.column_stack([pl["axes"][0], pl["axes"][1], -pl["normal"]])


def oracle_dyn(q, qd):
    """(H, C q̇ + g + F_v q̇) of the oracle (the YAML's viscous friction added)."""
    return ne.mass_matrix(SPEC, q), ne.rnea(SPEC, q, qd, np.zeros(3)) + FV * qd


# ----------------------------------------------------------------------------- document


def test_bundled_document_dof_and_frame(im):
    mech = im.mech
    assert not mech.planar and mech.n1 == 2
    assert mech.dof_statement() == "3 (arm) - 1 (contact arm) = 2"
    p0, A = frame(mech.constraints[0])
    assert np.allclose(A.T @ A, np.eye(3), atol=1e-15)
    assert np.allclose(A[:, 2], [0, 0.6, -0.8])           # into the table: minus the document's normal


def test_default_axes_are_a_right_handed_orthonormal_completion():
    rng = np.random.default_rng(3)
    for nu in [np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), *rng.normal(size=(20, 3))]:
        nu = nu / np.linalg.norm(nu)
        a1, a2 = default_plane_axes(nu)
        F = np.column_stack([a1, a2, nu])
        assert np.allclose(F.T @ F, np.eye(3), atol=1e-14) and np.linalg.det(F) == pytest.approx(1.0)


def _doc():
    d = yaml.safe_load(MECH.read_text())
    d["robots"][0]["description"] = str(ROOT / "robots" / "spatial_elbow.yaml")
    return d


def _problems(d):
    with pytest.raises(DescriptionError) as err:
        validate(d, str(MECH))
    return err.value.problems


BAD = [
    ("planar mechanism", lambda d: d.update(planar=True), "constraints[0].plane", "planar: false"),
    ("line in space", lambda d: d["constraints"][0].update(plane=None, line={"point": [0, 0], "direction": [1, 0]}),
     "constraints[0].line", "spatial mechanism's contour is a 'plane'"),
    ("zero normal", lambda d: d["constraints"][0]["plane"].update(normal=[0, 0, 0]), "constraints[0].plane.normal",
     "zero normal"),
    ("normal 2", lambda d: d["constraints"][0]["plane"].update(normal=[0, 1]), "constraints[0].plane.normal",
     "expected 3 components"),
    ("axis off plane", lambda d: d["constraints"][0]["plane"].update(axes=[[1, 0, 0], [0, 0, 1]]),
     "constraints[0].plane.axes[1]", "not in the plane"),
    ("axes not orthogonal", lambda d: d["constraints"][0]["plane"].update(
        axes=[[1, 0, 0], [0.6, 0.64, 0.48]]), "constraints[0].plane.axes", "not orthogonal"),
    ("free_side", lambda d: d["constraints"][0].update(free_side="left"), "constraints[0].free_side",
     "given by its normal"),
    ("parameter in geometry", lambda d: (d.update(parameters={"h": {"nominal": 0.1}}),
                                         d["constraints"][0]["plane"].update(point=[0.45, 0, "h"])),
     "constraints[0].plane.point[2]", "must be known"),
    ("one coordinate", lambda d: d["coordinates"].pop(), "coordinates", "spatial, point contact on a plane"),
    ("three coordinates", lambda d: d["coordinates"].append({"name": "s3", "of": "table", "range": [0, 1]}),
     "coordinates[2].of", "already has its two coordinates"),
    ("unreachable", lambda d: d["constraints"][0]["plane"].update(point=[1.5, 0, 0.05]), "constraints[0].grip",
     "cannot reach the plane point"),
    ("singular inside box", lambda d: (d["constraints"][0]["plane"].update(point=[0.0, 0, 0.05]),
                                       d["robots"][0].update(q_seed=[0.0, 1.2, -2.4])),
     "constraints[0].grip", "singular"),     # the box crosses the shoulder axis: a branch jump or singular Φ_q
    ("crank in space", lambda d: d["constraints"].append(
        {"type": "crank", "name": "c", "pivot": [0, 0], "radius": 0.1, "inertia": 1, "grips": []}),
     "constraints[1].type", "crank in a spatial mechanism"),
]


@pytest.mark.parametrize("edit, where, why", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_refusals_name_the_field(edit, where, why):
    d = _doc()
    edit(d)
    probs = _problems(d)
    assert any(p == where and why in r for p, r in probs), probs


def test_planar_robot_on_a_plane_refused():
    d = _doc()
    d["robots"][0]["description"] = str(ROOT / "robots" / "two_link_gravity.yaml")
    d["robots"][0]["q_seed"] = [0.2, 1.3]
    d["gravity"] = [0, -9.81, 0]
    d["constraints"][0]["grip"] = {"robot": "arm", "body": "link2", "point": [1.0, 0, 0]}
    probs = _problems(d)
    assert any(p == "robots[0]" and "2 joint(s)" in r and "determines exactly 3" in r for p, r in probs), probs


def test_check_cli_refuses_with_exit_2_and_path(tmp_path, capsys):
    d = _doc()
    d["constraints"][0]["plane"]["normal"] = [0, 0, 0]
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(d))
    assert main(["check", str(p)]) == 2
    assert "constraints[0].plane.normal: zero normal" in capsys.readouterr().err


# ----------------------------------------------------------------------------- dynamics


def test_oracle_is_the_bundled_robot(cm):
    """The hand transcription describes the same robot as the roboadapt model (H at random q)."""
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 3)
        assert np.allclose(np.array(cm.model.function("H")(q, cm.pi_nominal)), ne.mass_matrix(SPEC, q), atol=1e-12)


def test_M_and_g_against_the_oracle_congruence(im):
    """M(σ) = ZᵀHZ (eq. 8-3) and g_θ = Zᵀg with H, g, the grip point and Z all from the oracle."""
    k = im.mech.constraints[0]
    p0, A = frame(k)
    rng = np.random.default_rng(1)
    fM, fg = im.function("M"), im.function("g")
    for _ in range(8):
        th = rng.uniform(-0.12, 0.12, 2)
        q = im.solve_q(th)
        qo = oracle_q(p0 + A[:, :2] @ th, q + 1e-3)
        assert np.allclose(q, qo, atol=1e-10)
        Z = np.linalg.solve(tip_jac(qo), A[:, :2])
        h = 1e-6      # and Z is indeed ∂q/∂σ of the oracle's closure solution
        Zfd = np.column_stack([(oracle_q(p0 + A[:, :2] @ (th + h * e), qo) - oracle_q(p0 + A[:, :2] @ (th - h * e), qo))
                               / (2 * h) for e in np.eye(2)])
        assert np.allclose(Z, Zfd, atol=1e-7)
        H, g = ne.mass_matrix(SPEC, qo), ne.gravity_torque(SPEC, qo)
        assert np.allclose(np.array(fM(q, th, im.pi_nominal)), Z.T @ H @ Z, rtol=1e-10, atol=1e-12)
        assert np.allclose(np.array(fg(q, th, im.pi_nominal)).ravel(), Z.T @ g, rtol=1e-10, atol=1e-10)


def test_plane_model_partitions_on_the_surface(cm, im):
    """On the table, the law's M₁₁ is the integrated M(σ) and b₁ = C_θσ̇ + g_θ + F_θ."""
    rng = np.random.default_rng(2)
    for _ in range(5):
        th = rng.uniform(-0.1, 0.1, 2)
        thd = rng.normal(size=2)
        q = im.solve_q(th)
        qd = np.array(im.function("Z")(q, th)) @ thd
        M, b, J, Cx = cm.quantities(q, qd, cm.pi_nominal)
        assert np.allclose(M[:2, :2], np.array(im.function("M")(q, th, im.pi_nominal)), atol=1e-12)
        rhs = (np.array(im.function("C")(q, th, thd, im.pi_nominal)) @ thd
               + np.array(im.function("g")(q, th, im.pi_nominal)).ravel()
               + np.array(im.function("Ffr")(q, th, thd, im.pi_nominal)).ravel())
        assert np.allclose(b[:2], rhs, atol=1e-10)
        sig, y, sigd, yd = cm.measure(q, qd)
        assert np.allclose(sig, th, atol=1e-12) and abs(y) < 1e-12 and np.allclose(sigd, thd) and abs(yd) < 1e-12


def test_check_on_the_bundled_plane(im, monkeypatch):
    """`roboadapt check`'s identities on elbow_plane: exact where the fragment allows (the arm is a
    trigonometric polynomial and the plane's frame rational): Z, M symmetric, skew, Coriolis.  The
    exact budgets are raised so that a loaded machine cannot turn the proof into its sampled fallback
    (about 20 s of normal forms when idle; timing belongs in bench/)."""
    from roboadapt.symbolic import mechanism_checks
    from roboadapt.symbolic.mechanism_checks import check_mechanism
    monkeypatch.setattr(mechanism_checks, "EXACT_BUDGET_MECHANISM", 900.0)
    monkeypatch.setattr(mechanism_checks, "EXACT_BUDGET_PER_CHECK", 600.0)
    res = {r.name: r for r in check_mechanism(im.mech, im)}
    assert all(r.holds for r in res.values()), [r.name for r in res.values() if not r.holds]
    for name in ("Z_solves_closure_arm", "M_symmetric", "Mdot_minus_2C_skew_symmetric", "C_thetad_equals_b"):
        assert res[name].method == "exact", (name, res[name].method)
    assert "spatial" in res["degrees_of_freedom"].detail
    assert res["closure_scan"].method == "sampled" and "1681" in res["closure_scan"].detail


# ----------------------------------------------------------------------------- laws: the rigid second method


def _surface_state(im, cm, rng, speed=0.3):
    k = im.mech.constraints[0]
    p0, A = frame(k)
    th = rng.uniform(-0.1, 0.1, 2)
    q = oracle_q(p0 + A[:, :2] @ th, im.solve_q(th))
    v = rng.normal(size=2)
    thd = speed * v / np.linalg.norm(v)
    qd = np.linalg.solve(tip_jac(q), A[:, :2] @ thd)
    return th, thd, q, qd, A


def rigid(q, qd, tau, A, mu=0.0):
    """The constrained joint-space dynamics with the Lagrange multiplier r_n (the table pushes the
    robot with −n r_n, and Coulomb friction −μ r_n v̂ opposes the sliding velocity): (q̈, r_n)."""
    H, bias = oracle_dyn(q, qd)
    Jp = tip_jac(q)
    n = A[:, 2]
    v = A[:, :2] @ (A[:, :2].T @ (Jp @ qd))
    vh = v / np.linalg.norm(v) if np.linalg.norm(v) > 0 else np.zeros(3)
    K = np.zeros((4, 4))
    K[:3, :3] = H
    K[:3, 3] = Jp.T @ (n + mu * vh)
    K[3, :3] = n @ Jp
    rhs = np.concatenate([tau - bias, [-n @ tip_jdot_qd(q, qd)]])
    sol = np.linalg.solve(K, rhs)
    return sol[:3], sol[3]


def xi_ddot(q, qd, qdd, A):
    return A.T @ (tip_jac(q) @ qdd + tip_jdot_qd(q, qd))


@pytest.mark.parametrize("mu", [0.0, 0.3])
def test_computed_torque_gives_rn_eps_and_sigma_ddot_u(im, cm, mu):
    rng = np.random.default_rng(4)
    c2 = copy.copy(cm)
    c2.mu = mu
    for _ in range(4):
        th, thd, q, qd, A = _surface_state(im, c2, rng)
        ctl = PlaneContourController(c2, "computed-torque", {"K1": 20.0, "K2": 100.0}, {"epsilon0": 10.0, "k0": 20.0},
                                     0.002)
        xd, xdd, xddd = th + [0.01, -0.02], thd + [0.05, 0.1], np.array([0.3, -0.7])
        tau = ctl.step(q, qd, xd, xdd, xddd)
        qdd, rn = rigid(q, qd, tau, A, mu)
        u = xddd - 20.0 * (thd - xdd) - 100.0 * (th - xd)
        acc = xi_ddot(q, qd, qdd, A)
        assert rn == pytest.approx(ctl.last["eps"], rel=1e-7)
        assert np.allclose(acc[:2], u, atol=1e-6) and abs(acc[2]) < 1e-6
        # ε = m_y ε₀ with m_y the Schur complement of the oracle's Cartesian inertia
        Jinv = np.linalg.inv(A.T @ tip_jac(q))
        Mx = Jinv.T @ ne.mass_matrix(SPEC, q) @ Jinv
        my = Mx[2, 2] - Mx[2, :2] @ np.linalg.solve(Mx[:2, :2], Mx[:2, 2])
        assert ctl.last["eps"] == pytest.approx(10.0 * my, rel=1e-10)


def test_off_the_surface_the_normal_motion_is_ydd_plus_k0_yd_eq_eps0(im, cm):
    """Free flight (eq. 8-28): ÿ + k₀ẏ = ε₀, and σ̈ = u − M₁₁⁻¹M₁₂ ÿ (the coupling the thesis bounds)."""
    rng = np.random.default_rng(5)
    k = im.mech.constraints[0]
    p0, A = frame(k)
    for _ in range(4):
        th = rng.uniform(-0.1, 0.1, 2)
        q = oracle_q(p0 + A @ np.array([th[0], th[1], -0.01]), im.solve_q(th))
        qd = rng.normal(scale=0.3, size=3)
        ctl = PlaneContourController(cm, "computed-torque", {"K1": 20.0, "K2": 100.0}, {"epsilon0": 10.0, "k0": 20.0},
                                     0.002)
        tau = ctl.step(q, qd, th, [0, 0], [0, 0])
        H, bias = oracle_dyn(q, qd)
        qdd = np.linalg.solve(H, tau - bias)
        acc = xi_ddot(q, qd, qdd, A)
        xid = A.T @ tip_jac(q) @ qd
        assert acc[2] + 20.0 * xid[2] == pytest.approx(10.0, abs=1e-6)
        u = -20.0 * xid[:2] - 100.0 * (ctl.last["sig"] - th)
        assert np.allclose(acc[:2], u - ctl.last["ratio"] * acc[2], atol=1e-6)


def test_adaptive_law_with_the_true_parameters_gives_Vdot_eq_minus_Kd_s2(im, cm):
    """With π̂ = π (Γ = 0) on the surface, V = ½sᵀM₁₁s has V̇ = −K_d|s|²: the law's C₁₁ factorization
    (Ṁ₁₁ − 2C₁₁ skew) checked against the rigid motion and an oracle Ṁ₁₁ (finite difference of ZᵀHZ)."""
    rng = np.random.default_rng(6)
    k = im.mech.constraints[0]
    p0, A = frame(k)

    def M_or(s):
        qq = oracle_q(p0 + A[:, :2] @ s, im.solve_q(s))
        Z = np.linalg.solve(tip_jac(qq), A[:, :2])
        return Z.T @ ne.mass_matrix(SPEC, qq) @ Z
    for _ in range(3):
        th, thd, q, qd, A = _surface_state(im, cm, rng)
        lam, Kd = 5.0, 20.0
        ctl = PlaneContourController(cm, "adaptive", {"Lambda": lam, "Kd": Kd, "Gamma": 0.0},
                                     {"epsilon0": 10.0, "k0": 20.0}, 0.002)
        xd, xdd, xddd = th + [0.01, -0.02], thd + [0.05, 0.1], np.array([0.3, -0.7])
        tau = ctl.step(q, qd, xd, xdd, xddd)
        qdd, rn = rigid(q, qd, tau, A)
        acc = xi_ddot(q, qd, qdd, A)[:2]
        e, ed = th - xd, thd - xdd
        s = ed + lam * e
        sdot = (acc - xddd) + lam * ed
        h = 1e-6
        M11 = M_or(th)
        Mdot = (M_or(th + h * thd) - M_or(th - h * thd)) / (2 * h)
        Vdot = s @ M11 @ sdot + 0.5 * s @ Mdot @ s
        assert Vdot == pytest.approx(-Kd * s @ s, rel=1e-5)
        assert rn == pytest.approx(ctl.last["eps"], rel=1e-7)


def test_contact_guarantee_is_tight_and_refuses_below_it(im, cm):
    """ε ≥ D_y + ‖M₁₁⁻¹M₁₂‖D_x: at the worst point the worst admissible disturbance (d_y = −D_y, d_x of norm
    D_x along M₁₁⁻¹M₁₂) leaves exactly the margin as contact force (rigid solve); just below, refused."""
    force = {"epsilon0": 1.0, "k0": 20.0, "D_x": 2.0, "D_y": 0.5}
    g = check_plane_guarantee(cm, force)
    assert g["margin"] > 0
    k = im.mech.constraints[0]
    p0, A = frame(k)
    th = np.array(g["at"])
    q = oracle_q(p0 + A[:, :2] @ th, im.solve_q(th))
    ctl = PlaneContourController(cm, "computed-torque", {"K1": 20.0, "K2": 100.0}, force, 0.002)
    tau = ctl.step(q, np.zeros(3), th, [0, 0], [0, 0])
    w = ctl.last["ratio"]
    dx = 2.0 * w / np.linalg.norm(w)
    J = A.T @ tip_jac(q)
    _, rn = rigid(q, np.zeros(3), tau + J.T @ np.array([dx[0], dx[1], -0.5]), A)
    assert rn == pytest.approx(g["margin"], abs=1e-7)
    need = g["needed"] / (g["epsilon"] / 1.0)                 # the ε₀ that makes the margin zero, there
    with pytest.raises(ContourConfigError) as err:
        check_plane_guarantee(cm, {**force, "epsilon0": 0.95 * need})
    assert err.value.path == "contour.epsilon0" and "contact guarantee" in err.value.reason


def test_friction_compensation_is_along_the_velocity(im, cm):
    c2 = copy.copy(cm)
    c2.mu = 0.4
    rng = np.random.default_rng(8)
    th, thd, q, qd, A = _surface_state(im, c2, rng)
    ctl = PlaneContourController(c2, "computed-torque", {"K1": 20.0, "K2": 100.0}, {"epsilon": 5.0}, 0.002)
    ctl.step(q, qd, th, thd, [0, 0])
    assert np.allclose(ctl.last["r_f"], 0.4 * 5.0 * thd / np.linalg.norm(thd))


# ----------------------------------------------------------------------------- MuJoCo


def test_simulate_bundled_plane_scenario_against_mujoco(tmp_path, capsys):
    """Approach from 1 cm, impact, sliding on a circle: MuJoCo's normal force equals eq. 8-32's
    prediction (ε + d_y − M₂₁M₁₁⁻¹d_x, with the plant's heavier forearm known to computed torque)
    within the soft contact's per-sample bound; the disturbance shifts r_n away from ε."""
    d = yaml.safe_load(SCN.read_text())
    d["mechanism"] = str((SCN.parent / d["mechanism"]).resolve())
    d["duration"], d["tail"] = 1.2, 0.4
    p = tmp_path / SCN.name
    p.write_text(yaml.safe_dump(d))
    js, lg, pl = tmp_path / "m.json", tmp_path / "l.npz", tmp_path / "p.png"
    code = main(["--quiet", "simulate", str(p), "--json", str(js), "--log", str(lg), "--plot", str(pl)])
    out = capsys.readouterr().out
    assert code == 0, out
    m, log = json.loads(js.read_text()), np.load(lg)
    assert "on the plane of elbow_plane" in out and pl.read_bytes()[:4] == b"\x89PNG"
    assert log["sigma_err"].shape == (600, 2) and m["x_err_peak"] == pytest.approx(
        np.linalg.norm(log["sigma_err"], axis=1).max())
    w = log["t"] >= m["force_window_start"] - 1e-12
    assert np.all(np.abs(log["rn"][w] - log["rn_theory"][w]) <= log["force_bound"][w] + 1e-3)
    assert m["rn_minus_theory_max"] < 1e-2 and m["contact_fraction"] == 1.0
    assert 0.02 < m["first_contact_time"] < 0.1 and m["contact_losses_after_first"] <= 1
    assert m["rn_minus_eps_mean"] > 0.5            # the disturbance's eq. 8-32 shift is seen by the plant
    assert m["x_err_tail_max"] < 5e-3 and 0 < m["max_penetration"] < 1e-3


def test_plane_scenario_refusals(tmp_path, capsys):
    d = yaml.safe_load(SCN.read_text())
    d["mechanism"] = str((SCN.parent / d["mechanism"]).resolve())
    for key, val, where in [("plant", {"disturbance": [0.1, 0.2]}, "plant.disturbance: expected 3 values"),
                            ("trajectory", {"type": "circle", "center": [0, 0], "radius": 0.3},
                             "trajectory: σ_d (s1) leaves the coordinate range"),
                            ("contour", {"epsilon0": 0.05, "k0": 20, "D_x": 5.0, "D_y": 1.0},
                             "contour.epsilon0: below the contact guarantee")]:
        bad = {**d, key: val}
        p = tmp_path / "bad.yaml"
        p.write_text(yaml.safe_dump(bad, allow_unicode=True))
        out = tmp_path / "o.json"
        assert main(["--quiet", "simulate", str(p), "--json", str(out)]) == 2
        assert where in capsys.readouterr().err and not out.exists()


# ----------------------------------------------------------------------------- generated C


C_LAWS = [("computed-torque", {"K1": 20.0, "K2": 100.0}), ("adaptive", {"Lambda": 10.0, "Kd": 2.0, "Gamma": 20.0})]


@pytest.mark.parametrize("law, gains", C_LAWS, ids=[l for l, _ in C_LAWS])
@pytest.mark.parametrize("force", [{"epsilon0": 10.0, "k0": 20.0, "sensor": {"period": 3, "alpha": 0.5},
                                    "D_x": 1.0, "D_y": 1.0},
                                   {"epsilon": 4.0, "k0": 5.0, "v_eps": 0.05}], ids=["eps0+sensor+bounds", "eps"])
def test_c_random_states_match_python(cm, law, gains, force):
    """τ, π̂, σ, F, ε, k₃, the guarantee margin and δ̂ of the generated C step equal the Python reference's
    to 1e-12 (relative) on random states off the table and moving, friction μ = 0.2 (every term is used)."""
    from roboadapt.runtime.contour_plane_binding import PlaneContourControllerC
    c2 = copy.copy(cm)
    c2.mu = 0.2
    py = PlaneContourController(c2, law, gains, force, 0.002)
    c = PlaneContourControllerC(c2, law, gains, force, 0.002)
    rng = np.random.default_rng(7)
    q0 = cm.im.solve_q([0.02, -0.01])
    for _ in range(25):
        q, qd, x = q0 + rng.normal(0, 0.01, 3), rng.normal(0, 0.5, 3), rng.normal(0, 0.1, 6)
        a, b = py.step(q, qd, x[:2], x[2:4], x[4:]), c.step(q, qd, x[:2], x[2:4], x[4:])
        assert c.last_status in (0, 1)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.abs(a).max())
        assert np.max(np.abs(py.pi - c.pi)) <= 1e-12 * max(1.0, np.abs(py.pi).max())
        for k in ("sig", "Fx", "Fy", "eps", "k3", "m_y", "r_f", "y", "yd", "ratio") + (("margin",) if "D_x" in force
                                                                                      else ()):
            ref = np.asarray(py.last[k])
            assert np.max(np.abs(ref - np.asarray(c.last[k]))) <= 1e-12 * max(1.0, np.abs(ref).max()), k
        rn = rng.normal(5, 1)
        py.sense(rn)
        c.sense(rn)
        assert abs(py.delta_hat - c.delta_hat) <= 1e-12 * max(1.0, abs(py.delta_hat))


def test_c_closed_loop_replay_against_mujoco(cm):
    """Both controllers in the same MuJoCo loop (1 cm approach, impact, the circle; adaptive law with a
    heavier forearm in the plant): the torques stay equal to ~1e-10 along the whole run."""
    from roboadapt.runtime.contour_plane_binding import PlaneContourControllerC
    from roboadapt.runtime.contour_plane_scenario import circle_trajectory
    from roboadapt.runtime.mujoco_contour_space import run_plane_contour
    pt = cm.pi_nominal.copy()
    names = [p.name for p in cm.model.params]
    pt[names.index("m_forearm")] = 1.5
    law, gains = C_LAWS[1]
    force = {"epsilon0": 10.0, "k0": 20.0}
    traj = circle_trajectory([-0.05, 0.0], 0.05, 2.0)
    kw = dict(duration=0.3, y0=-0.01, pi_true=pt)
    a = run_plane_contour(cm, law, gains, force, traj, **kw)
    ctl = PlaneContourControllerC(cm, law, gains, force, 1.0 / 500)
    b = run_plane_contour(cm, law, gains, force, traj, controller=ctl, **kw)
    assert a.metrics["first_contact_time"] is not None
    assert np.max(np.abs(a.tau - b.tau)) < 1e-10 * np.abs(a.tau).max()
    assert np.max(np.abs(a.pi_hat - b.pi_hat)) < 1e-10
    assert ctl.rejected == 0


def test_c_status_codes(cm):
    """Non-finite input and a singular J (the elbow stretched, q3 = 0) hold the last good torque and
    leave π̂ untouched; with stated bounds that the state violates (the guarantee not checked over the
    box: range_check=False) the step returns WARN_GUARANTEE with τ and the margin Python computes."""
    from roboadapt.runtime.contour_plane_binding import PlaneContourControllerC
    c = PlaneContourControllerC(cm, "adaptive", C_LAWS[1][1], {"epsilon0": 10.0, "k0": 20.0}, 0.002)
    q = cm.im.solve_q([0.0, 0.0])
    z = np.zeros(2)
    good = c.step(q, np.zeros(3), z, z, z)
    pi0 = c.pi
    code, tau = c.step_status([np.nan, q[1], q[2]], np.zeros(3), z, z, z)
    assert code == -1 and np.array_equal(tau, good)
    code, tau = c.step_status(q, np.zeros(3), [np.inf, 0], z, z)
    assert code == -1 and np.array_equal(tau, good)
    code, tau = c.step_status([q[0], q[1], 0.0], np.zeros(3), z, z, z)
    assert code == -4 and np.array_equal(tau, good) and np.array_equal(c.pi, pi0)
    force = {"epsilon0": 1.0, "k0": 20.0, "D_x": 50.0, "D_y": 1.0}
    with pytest.raises(ContourConfigError):
        PlaneContourControllerC(cm, "computed-torque", C_LAWS[0][1], force, 0.002)
    w = PlaneContourControllerC(cm, "computed-torque", C_LAWS[0][1], force, 0.002, range_check=False)
    py = PlaneContourController(cm, "computed-torque", C_LAWS[0][1], {"epsilon0": 1.0, "k0": 20.0}, 0.002)
    code, tau = w.step_status(q, np.zeros(3), z, z, z)
    ref = py.step(q, np.zeros(3), z, z, z)
    margin = py.last["eps"] - (1.0 + np.linalg.norm(py.last["ratio"]) * 50.0)
    assert margin < 0 and code == 1 and np.allclose(tau, ref, rtol=1e-12)
    w.step(q, np.zeros(3), z, z, z)
    assert w.last["margin"] == pytest.approx(margin, rel=1e-12) and w.warnings == 1


def test_c_generate_compiles_strict_and_regenerates_identically(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert main(["--quiet", "generate", str(MECH), "--law", "contour-adaptive", "--out", str(out)]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert "elbow_plane_contour_adaptive.c" in names and "MANIFEST.txt" in names
    assert [n for n in names if not filecmp.cmp(a / n, b / n, shallow=False)] == []
    src = (a / "elbow_plane_contour_adaptive.c").read_text()
    assert "malloc" not in src and "printf" not in src
    if shutil.which("make") and shutil.which("cc"):
        r = subprocess.run(["make", "-s"], cwd=a, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "-Werror" in (a / "Makefile").read_text() and (a / "libelbow_plane.so").exists()


def test_adaptive_law_on_the_plane_learns_a_heavier_forearm(cm):
    """MuJoCo plant with a forearm of 1.8 kg (nominal 1.2): with adaptation (Γ = 5) the in-plane error
    over the last second of a 6 s circle is below 2e-4 m; the same law with Γ = 0 stays above 1e-2 m."""
    from roboadapt.runtime.contour_plane_scenario import circle_trajectory
    from roboadapt.runtime.mujoco_contour_space import run_plane_contour
    pt = cm.pi_nominal.copy()
    pt[[p.name for p in cm.model.params].index("m_forearm")] = 1.8
    traj = circle_trajectory([-0.05, 0.0], 0.05, 2.0)
    tails = {}
    for gamma in (5.0, 0.0):
        r = run_plane_contour(cm, "adaptive", {"Lambda": 10.0, "Kd": 5.0, "Gamma": gamma},
                              {"epsilon0": 10.0, "k0": 20.0}, traj, 6.0, y0=-0.01, pi_true=pt)
        tails[gamma] = float(np.linalg.norm(r.e[-500:], axis=1).max())
        assert r.metrics["contact_losses_after_first"] <= 1
    assert tails[5.0] < 2e-4 and tails[0.0] > 1e-2


def test_finding_frictional_plane_in_mujoco(cm):
    """An open finding (docs/contour-control.md): with μ = 0.3 on the table and MuJoCo's default friction
    reference the contact opens and closes many times while the grip point slides (the planar line's
    dual-cone artefact); with the plant's own friction reference (the line's explicit pair) it stays
    closed and r_n follows eq. 8-32, but the friction force creeps below the cone.  The bundled scenario
    is frictionless.  If either behaviour changes, the docs must be updated."""
    from roboadapt.runtime.contour_plane_scenario import circle_trajectory
    from roboadapt.runtime.mujoco_contour_space import run_plane_contour
    c2 = copy.copy(cm)
    c2.mu = 0.3
    runs = {key: run_plane_contour(c2, "computed-torque", {"K1": 20.0, "K2": 100.0}, {"epsilon0": 10.0, "k0": 20.0},
                                   circle_trajectory([-0.05, 0.0], 0.05, 2.0), 1.5, y0=-0.01, plant_options=opt)
            for key, opt in (("mujoco_default", {"solreffriction": None}), ("ours", {}))}
    assert runs["mujoco_default"].metrics["contact_losses_after_first"] > 10
    r = runs["ours"]
    assert r.metrics["contact_losses_after_first"] <= 2
    late = np.asarray(r.t) > 0.5
    rn = np.asarray(r.rn)[late]
    assert np.median(np.abs(rn - np.asarray(r.rn_theory)[late])) < 0.2
    on = rn > 1e-6
    ratio = np.linalg.norm(np.asarray(r.rt)[late][on], axis=1) / rn[on]
    assert on.mean() > 0.95 and np.median(ratio) < 0.9 * c2.mu          # below the cone: creep, not Coulomb sliding


def test_base_pitch_against_gravity_refused():
    d = _doc()
    d["robots"][0]["base"]["rpy"] = [0, 0.2, 0]
    probs = _problems(d)
    assert any(p == "robots[0].description" and "differs from the mechanism's gravity" in r for p, r in probs), probs


def test_a_moved_base_with_the_plane_moved_alike_has_the_same_dynamics(im):
    """Base pose (xyz + rpy) handling: translating and yawing the robot and the table by the same rigid
    motion (gravity along z is invariant under it) leaves M(σ), g_θ and the joint solution unchanged."""
    from roboadapt.symbolic.mechanism import rot_rpy
    d = _doc()
    R, t = rot_rpy(0.0, 0.0, 0.7), np.array([0.1, -0.2, 0.0])
    pl = d["constraints"][0]["plane"]
    pl["point"] = (R @ np.array(pl["point"], float) + t).tolist()
    pl["normal"] = (R @ np.array(pl["normal"], float)).tolist()
    pl["axes"] = [(R @ np.array(a, float)).tolist() for a in pl["axes"]]
    d["robots"][0]["base"] = {"xyz": t.tolist(), "rpy": [0, 0, 0.7]}
    im2 = build_integrated(validate(d, str(MECH)))
    rng = np.random.default_rng(9)
    for _ in range(4):
        th = rng.uniform(-0.1, 0.1, 2)
        q, q2 = im.solve_q(th), im2.solve_q(th)
        assert np.allclose(q, q2, atol=1e-10)
        assert np.allclose(np.array(im.function("M")(q, th, im.pi_nominal)),
                           np.array(im2.function("M")(q2, th, im2.pi_nominal)), atol=1e-12)
        assert np.allclose(np.array(im.function("g")(q, th, im.pi_nominal)),
                           np.array(im2.function("g")(q2, th, im2.pi_nominal)), atol=1e-10)


def test_python_controller_holds_the_last_torque_at_a_singular_jacobian(cm):
    """At q = (0, 0.6, 0) det J ≈ 1e-17 and at q = 0 det J = 0 (reviewer's states): the Python
    controller returns the last good torque with ``status = "singular"`` and leaves π̂ untouched, as the
    generated step's ERR_SINGULAR does; it used to return 1e16 N·m or NaN."""
    ctl = PlaneContourController(cm, "adaptive", {"Lambda": 5.0, "Kd": 10.0, "Gamma": 1.0},
                                 {"epsilon0": 10.0, "k0": 20.0}, 0.002)
    xd = (np.array([-0.05, 0.0]), np.zeros(2), np.zeros(2))
    q_good = np.array(cm.im.solve_q(np.array([0.5 * (lo + hi) for lo, hi in cm.ranges])), float)
    tau_good = ctl.step(q_good, np.zeros(3), *xd)
    assert ctl.status == "ok" and np.all(np.isfinite(tau_good))
    pi_before = ctl.pi.copy()
    for q in (np.array([0.0, 0.6, 0.0]), np.zeros(3)):
        tau = ctl.step(q, np.array([0.1, -0.2, 0.3]), *xd)
        assert ctl.status == "singular"
        assert np.array_equal(tau, tau_good) and np.array_equal(ctl.pi, pi_before)
    assert ctl.singular_samples == 2
    ctl.step(q_good, np.zeros(3), *xd)
    assert ctl.status == "ok"


def test_predicted_normal_force_with_sensor_estimate_and_friction(im, cm):
    """Eq. 8-32 as the plane run reports it (``predicted_normal_force``) against the rigid Lagrange-
    multiplier solution, with a sensor estimate δ̂ = 2 N, μ = 0.3 and a disturbance: the model's friction
    uses ε, not ε_cmd (the form ε_cmd + (d_y − w·d_x)/(1 − w·μv̂) was off by ε·w·μv̂·δ̂/… here)."""
    from roboadapt.runtime.mujoco_contour_space import predicted_normal_force
    rng = np.random.default_rng(7)
    c2 = copy.copy(cm)
    c2.mu = 0.3
    dx, dy = np.array([0.4, -0.3]), -0.8
    for _ in range(4):
        th, thd, q, qd, A = _surface_state(im, c2, rng)
        ctl = PlaneContourController(c2, "computed-torque", {"K1": 20.0, "K2": 100.0}, {"epsilon0": 10.0, "k0": 20.0},
                                     0.002)
        ctl.delta_hat = 2.0
        tau = ctl.step(q, qd, th, thd, np.zeros(2))
        Jx = A.T @ tip_jac(q)
        _, rn = rigid(q, qd, tau + Jx.T @ np.array([dx[0], dx[1], dy]), A, 0.3)
        assert rn == pytest.approx(predicted_normal_force(ctl.last, dx, dy), rel=1e-7)
