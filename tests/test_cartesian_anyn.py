"""§3.7B for any n: the free-algebra proof of Ḣ_c − 2C_c skew (and that it can fail), the free algebra
against matrices and against sympy's non-commutative symbols, and variant B in twist form on the UR5
pose task (the law against H_c = J⁻ᵀHJ⁻¹ and C_c written out in numpy, Ḣ_c by finite differences,
the generated C against Python, and pose tracking with an unknown payload)."""
from __future__ import annotations

import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from roboadapt.runtime.cartesian_control import (CompiledCartesian, ReferenceCartesian, build_library, closed_loop,
                                                 default_config)
from roboadapt.symbolic.cartesian import CartesianModel, TaskError, _cartesian_alphabet, parse_task, prove_any_n
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.3])


# ------------------------------------------------------------------------------ the free-algebra proof


def test_any_n_proofs_hold():
    res = {r.name: r for r in prove_any_n()}
    for name in ("cartesian_law_Hc_Cc_any_n", "cartesian_skew_identity_any_n", "cartesian_Hcdot_minus_2Cc_skew_any_n"):
        assert res[name].holds is True and res[name].method == "exact", (name, res[name].detail)


def test_any_n_proof_catches_a_wrong_Cc():
    """C_c = J⁻ᵀCJ⁻¹ (the −J⁻ᵀHJ⁻¹J̇J⁻¹ term forgotten) and C_c = 0 fail the skew proof.  C_c with
    −Aᵀ in place of −A keeps Ḣ_c − 2C_c skew (they differ by the skew 2(A − Aᵀ)) but is not the
    dynamics: the identity and the law-form proofs refuse it."""
    al, L, NC = _cartesian_alphabet()
    KtCK = L("Kt") * L("C") * L("K")
    for wrong in (KtCK, NC(al, {})):
        res = {r.name: r for r in prove_any_n(Cc_override=wrong)}
        assert res["cartesian_Hcdot_minus_2Cc_skew_any_n"].holds is False
        assert res["cartesian_skew_identity_any_n"].holds is False
    At = L("Kt") * L("Jdt") * L("Kt") * L("H") * L("K")
    res = {r.name: r for r in prove_any_n(Cc_override=KtCK - At)}
    assert res["cartesian_Hcdot_minus_2Cc_skew_any_n"].holds is True
    assert res["cartesian_skew_identity_any_n"].holds is False and res["cartesian_law_Hc_Cc_any_n"].holds is False


def test_any_n_law_form_refuses_a_term_that_is_no_coefficient():
    """A law with an extra term that contains ẋ_r but does not end in it (ẋ_rᵀẋ_r·J⁻ᵀg, quadratic in
    ẋ_r) is neither H_c ẍ_r, C_c ẋ_r nor g_c: the law-form proof must refuse it (reviewer's case)."""
    from roboadapt.symbolic.cartesian import law_form_nc
    al, L, NC = _cartesian_alphabet()
    extra = L("X1").T * L("X1") * L("Kt") * L("G")
    res = {r.name: r for r in prove_any_n(law_override=law_form_nc() + extra)}
    assert res["cartesian_law_Hc_Cc_any_n"].holds is False
    assert {r.name: r for r in prove_any_n()}["cartesian_law_Hc_Cc_any_n"].holds is True


def _evaluate(x, vals):
    """Σ c_w Π_L vals[L] for an element of the free algebra (matrices in ``vals``)."""
    n = next(iter(vals.values())).shape[0]
    out = np.zeros((n, n))
    for w, c in x.terms.items():
        P = np.eye(n)
        for L in w:
            P = P @ vals[L]
        out += float(c) * P
    return out


@pytest.mark.parametrize("n", [2, 5, 7])
def test_free_algebra_derivative_matches_matrices(n):
    """The algebra's Ḣ_c (Leibniz, d/dt J⁻¹ = −J⁻¹J̇J⁻¹) against a central difference of
    J(t)⁻ᵀH(t)J(t)⁻¹ for random n×n J(t) = J₀ + tJ₁, H(t) = H₀ + tH₁ (symmetric)."""
    al, L, NC = _cartesian_alphabet()
    rng = np.random.default_rng(n)
    J0, J1 = rng.normal(size=(n, n)) + 3 * np.eye(n), rng.normal(size=(n, n))
    H0, H1 = (lambda A: A + A.T)(rng.normal(size=(n, n))), (lambda A: A + A.T)(rng.normal(size=(n, n)))
    K = np.linalg.inv(J0)
    vals = {"K": K, "Kt": K.T, "Jd": J1, "Jdt": J1.T, "H": H0, "Hd": H1}
    Hc = L("Kt") * L("H") * L("K")
    h = 1e-6
    Hc_t = lambda t: np.linalg.inv(J0 + t * J1).T @ (H0 + t * H1) @ np.linalg.inv(J0 + t * J1)  # noqa: E731
    fd = (Hc_t(h) - Hc_t(-h)) / (2 * h)
    assert np.allclose(_evaluate(Hc.rate(), vals), fd, rtol=1e-6, atol=1e-6)
    # and transposition: (Kt H K Jd K)ᵀ evaluates to the matrix transpose
    A = L("Kt") * L("H") * L("K") * L("Jd") * L("K")
    assert np.allclose(_evaluate(A.T, vals), _evaluate(A, vals).T, atol=1e-12)
    # a skew letter: Nᵀ = −N
    N = rng.normal(size=(n, n))
    N = N - N.T
    vals["N"] = N
    assert np.allclose(_evaluate((L("Kt") * L("N") * L("K")).T, vals), (K.T @ N @ K).T, atol=1e-12)


def test_identity_by_sympy_noncommutative_symbols():
    """Second method: the expansion written out by hand with sympy's non-commutative symbols
    (Ḣ_c = −J⁻ᵀJ̇ᵀJ⁻ᵀHJ⁻¹ + J⁻ᵀḢJ⁻¹ − J⁻ᵀHJ⁻¹J̇J⁻¹), expanded by sympy."""
    import sympy as sp
    K, Kt, H, Hd, C, Jd, Jdt = sp.symbols("K Kt H Hd C Jd Jdt", commutative=False)
    Hc_dot = -Kt * Jdt * Kt * H * K + Kt * Hd * K - Kt * H * K * Jd * K
    Cc = Kt * C * K - Kt * H * K * Jd * K
    A, At = Kt * H * K * Jd * K, Kt * Jdt * Kt * H * K       # Aᵀ with Hᵀ = H
    assert sp.expand(Hc_dot - 2 * Cc - (Kt * (Hd - 2 * C) * K + A - At)) == 0
    assert sp.expand(Hc_dot - 2 * (Kt * C * K) - (Kt * (Hd - 2 * C) * K + A - At)) != 0
    # and the free algebra's own Ḣ_c is the same sum
    al, L, NC = _cartesian_alphabet()
    mine = (L("Kt") * L("H") * L("K")).rate()
    assert mine.terms == {("Kt", "Jdt", "Kt", "H", "K"): Fraction(-1), ("Kt", "Hd", "K"): Fraction(1),
                          ("Kt", "H", "K", "Jd", "K"): Fraction(-1)}


# ------------------------------------------------------------------------------ UR5, variant B in twist form


@pytest.fixture(scope="module")
def ur5():
    r = load(ROOT / "robots" / "ur5.yaml")
    return CartesianModel(build_model(r), parse_task(r, "load:pose"))


def test_joint_space_premise_for_n6(ur5):
    res = {r.name: r for r in prove_any_n(ur5)}
    r = res["Hdot_minus_2C_skew_symmetric"]
    assert r.holds is True and "n = 6" in r.detail


def _rod(u, th):
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _eo(R, Rd):
    """Quaternion vector of R R_dᵀ with η ≥ 0, by scipy (independent of orientation_error)."""
    qx, qy, qz, qw = Rotation.from_matrix(R @ Rd.T).as_quat()
    return np.sign(qw if qw != 0 else 1.0) * np.array([qx, qy, qz])


def _pose_state(cm, rng):
    kin = cm.kinematics()
    q, qd = Q0 + rng.uniform(-0.5, 0.5, 6), rng.normal(size=6)
    x = np.array(kin(q, qd)[0]).ravel()
    Rd = x[3:].reshape(3, 3) @ _rod(rng.normal(size=3), rng.uniform(0, 2.5))
    p_d = x[:3] + rng.normal(scale=0.05, size=3)
    return q, qd, p_d, Rd, rng.normal(size=6), rng.normal(size=6)


def _numpy_parts(cm, q, qd, pi):
    m, kin = cm.model, cm.kinematics()
    H = np.array(m.function("plant_H")(q, pi))
    C = np.array(m.function("C")(q, qd, pi))
    g = np.array(m.function("g")(q, pi)).ravel()
    F = np.array(m.function("F")(qd, pi)).ravel()
    x, J, _ = (np.array(v) for v in kin(q, qd))
    return H, C, g, F, x.ravel(), J


def test_variant_B_twist_law_is_Hc_Cc_gc_on_the_UR5(ur5):
    """τ = Jᵀ(H_c v̇_r + C_c v_r + g_c + f_c − K_d s), everything here in numpy: H_c = J⁻ᵀHJ⁻¹,
    C_c = J⁻ᵀ(C − HJ⁻¹J̇)J⁻¹ with J̇ by central differences, v_r = v_d − Λx̃ with scipy's quaternion,
    v̇_r by central differences of v_r along (q + tq̇, x_d(t), v_d + ta_d), R_d(t) = exp(t[ω_d×])R_d."""
    from scipy.linalg import expm
    cm, m = ur5, ur5.model
    fb, kin = cm.law("b"), cm.kinematics()
    rng = np.random.default_rng(7)
    for _ in range(8):
        q, qd, p_d, Rd, vd, ad = _pose_state(cm, rng)
        a = m.base.nominal * rng.uniform(0.5, 2, m.m)
        pi_hat = np.array(m.pi_of(a)).ravel()
        Lam = np.diag(rng.uniform(1, 10, 6))
        Kd = np.diag(rng.uniform(1, 10, 6))
        H, C, g, F, x, J = _numpy_parts(cm, q, qd, pi_hat)

        def vr(t):
            xt_ = np.array(kin(q + t * qd, qd)[0]).ravel()
            Rdt = expm(t * _skew(vd[3:])) @ Rd
            err = np.concatenate([xt_[:3] - (p_d + t * vd[:3]), _eo(xt_[3:].reshape(3, 3), Rdt)])
            return (vd + t * ad) - Lam @ err
        h = 1e-6
        Jdot = (np.array(kin(q + h * qd, qd)[1]) - np.array(kin(q - h * qd, qd)[1])) / (2 * h)
        vdr = (vr(h) - vr(-h)) / (2 * h)
        Ki = np.linalg.inv(J)
        Hc = Ki.T @ H @ Ki
        Cc = Ki.T @ (C - H @ Ki @ Jdot) @ Ki
        s = J @ qd - vr(0.0)
        Fc = Hc @ vdr + Cc @ vr(0.0) + Ki.T @ (g + F) - Kd @ s
        tau = np.array(fb(q, qd, np.concatenate([p_d, Rd.ravel()]), vd, ad, a, Lam, Kd, 0.0, 0.0,
                          np.ones(6))[0]).ravel()
        assert np.allclose(tau, J.T @ Fc, rtol=1e-5, atol=1e-5 * max(1.0, np.abs(tau).max()))


def test_Hc_dot_minus_2Cc_is_skew_along_trajectories_on_the_UR5(ur5):
    """Ḣ_c by central differences of J⁻ᵀHJ⁻¹ along q + tq̇, C_c from the model's C: (Ḣ_c − 2C_c) + (…)ᵀ ≈ 0
    (numerically, at random states and parameters), while J⁻ᵀCJ⁻¹ alone fails by a wide margin."""
    cm, m = ur5, ur5.model
    kin = cm.kinematics()
    rng = np.random.default_rng(8)
    h = 1e-6
    for _ in range(8):
        q, qd = Q0 + rng.uniform(-0.8, 0.8, 6), rng.normal(size=6)
        pi = m.pi_nominal * rng.uniform(0.5, 1.5, m.pi_nominal.size)

        def Hc(t):
            J = np.array(kin(q + t * qd, qd)[1])
            Ki = np.linalg.inv(J)
            return Ki.T @ np.array(m.function("plant_H")(q + t * qd, pi)) @ Ki
        Hcd = (Hc(h) - Hc(-h)) / (2 * h)
        H, C, g, F, x, J = _numpy_parts(cm, q, qd, pi)
        Jdot = (np.array(kin(q + h * qd, qd)[1]) - np.array(kin(q - h * qd, qd)[1])) / (2 * h)
        Ki = np.linalg.inv(J)
        N = Hcd - 2 * Ki.T @ (C - H @ Ki @ Jdot) @ Ki
        scale = np.abs(Hcd).max()
        assert np.abs(N + N.T).max() < 1e-5 * scale
        Nw = Hcd - 2 * Ki.T @ C @ Ki
        assert np.abs(Nw + Nw.T).max() > 1e-3 * scale


def test_pose_variant_B_C_matches_python_and_tracks_with_unknown_payload(ur5):
    cm, m = ur5, ur5.model
    lib = build_library(cm, laws=("cartesian-b",))
    cfg = default_config(cm, "cartesian-b", lam=5.0, kd=20.0, gamma=2.0, mu0=0.02, w_min=0.005)
    py = ReferenceCartesian(cm, "cartesian-b", cfg, m.base.nominal)
    c = CompiledCartesian(lib, cm, "cartesian-b", cfg, m.base.nominal)
    rng = np.random.default_rng(9)
    for _ in range(20):
        q, qd, p_d, Rd, vd, ad = _pose_state(cm, rng)
        xd = np.concatenate([p_d, Rd.ravel()])
        tp, tc = py.step(q, qd, xd, vd, ad), c.step(q, qd, xd, vd, ad)
        assert c.status == py.status
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12) and np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.s, py.s, rtol=1e-12, atol=1e-12)
    # a 10 cm circle at 1.5 rad/s while the tool rocks ±0.3 rad about z; the payload is 3 kg, the guess 2 kg
    kin = cm.kinematics()
    x0 = np.array(kin(Q0, np.zeros(6))[0]).ravel()
    R0, c0, z = x0[3:].reshape(3, 3), x0[:3], np.array([0.0, 0.0, 1.0])

    def traj(t):
        ph, th = 1.5 * t, 0.3 * np.sin(0.5 * t)
        p = c0 + 0.1 * np.array([np.cos(ph) - 1, np.sin(ph), 0])
        v = 0.15 * np.array([-np.sin(ph), np.cos(ph), 0])
        acc = -0.225 * np.array([np.cos(ph), np.sin(ph), 0])
        return (np.concatenate([p, (_rod(z, th) @ R0).ravel()]),
                np.concatenate([v, z * 0.15 * np.cos(0.5 * t)]), np.concatenate([acc, -z * 0.075 * np.sin(0.5 * t)]))
    pi = m.pi_nominal.copy()
    im = [p.name for p in m.params].index("m_load")
    pi[im] = 3.0
    ctl = CompiledCartesian(lib, cm, "cartesian-b", cfg, m.base.nominal)
    log = closed_loop(cm, ctl, traj, pi, 8.0, 1e-3, q0=Q0, every=10)
    pos, ori = np.linalg.norm(log.x_err[:, :3], axis=1), np.linalg.norm(log.x_err[:, 3:], axis=1)
    early, late = pos[log.t < 2].max(), pos[log.t > 6].max()
    assert early > 5e-3 and late < 1e-3 and late < early / 20, (early, late)
    assert ori[log.t > 6].max() < 1e-4
    mass = int(np.argmax(np.abs(log.a_true - m.base.nominal)))      # the only wrong guess: the payload mass
    assert abs(log.a_true[mass] - 3.0) < 1e-12
    assert abs(log.a_hat[-1, mass] - log.a_true[mass]) < 0.05 * abs(log.a_true[mass] - m.base.nominal[mass])
    assert np.all(log.status == 0)


def test_cli_generates_pose_variant_B(ur5, tmp_path):
    out = tmp_path / "ur5b"
    r = subprocess.run([sys.executable, "-m", "roboadapt", "generate", str(ROOT / "robots" / "ur5.yaml"),
                        "--law", "cartesian-b", "--task", "load:pose", "--out", str(out)],
                       cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    for name in ("cartesian_skew_identity_any_n", "cartesian_Hcdot_minus_2Cc_skew_any_n", "Hdot_minus_2C_skew_symmetric"):
        assert f"proof {name}: holds" in r.stderr
    assert (out / "ur5_cartesian_b.c").is_file()
    with pytest.raises(TaskError, match="ring proofs"):
        ur5.polynomial_forms()
