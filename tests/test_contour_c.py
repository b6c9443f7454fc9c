"""The generated C of the §8.4.3 contour laws (codegen/contour_c.py) against the Python truth
(runtime/contour_control.py ContourController): random states, a MuJoCo closed loop, status codes,
``generate`` (strict flags, byte-identical regeneration, refusals)."""
from __future__ import annotations

import ctypes
import filecmp
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime.contour_binding import ContourControllerC
from roboadapt.runtime.contour_control import ContourController, ContourModel
from roboadapt.runtime.mechanism_sim import integrated
from roboadapt.runtime.cli import main

ROOT = Path(__file__).resolve().parents[1]
MECH = ROOT / "robots" / "mechanisms"
LAWS = [("computed-torque", {"K1": 20.0, "K2": 100.0}), ("adaptive", {"Lambda": 10.0, "Kd": 2.0, "Gamma": 20.0})]


@pytest.fixture(scope="module", params=["two_link_line", "two_link_circle"])
def cm(request):
    return ContourModel(integrated(str(MECH / f"{request.param}.yaml")))


@pytest.mark.parametrize("law, gains", LAWS, ids=[l for l, _ in LAWS])
@pytest.mark.parametrize("force", [{"epsilon0": 10.0, "k0": 20.0, "sensor": {"period": 3, "alpha": 0.5}},
                                   {"epsilon": 4.0, "k0": 5.0, "v_eps": 0.05}], ids=["eps0+sensor", "eps"])
def test_random_states_match_python(cm, law, gains, force):
    """τ, π̂, σ, F, ε, k₃ and δ̂ of the C step equal the Python reference's to 1e-12 on random states
    (off the wall and moving, so every term — friction with μ = 0.1 on the line, the bounce damping,
    the adaptive update, the sensor filter — is exercised)."""
    py = ContourController(cm, law, gains, force, 0.002)
    c = ContourControllerC(cm, law, gains, force, 0.002)
    rng = np.random.default_rng(7)
    q0 = cm.im.solve_q([0.5 * (cm.range[0] + cm.range[1]) + 0.1])
    for _ in range(25):
        q = q0 + rng.normal(0, 0.01, 2)
        qd = rng.normal(0, 0.5, 2)
        x = rng.normal(0, 0.3, 3)
        a, b = py.step(q, qd, *x), c.step(q, qd, *x)
        assert c.last_status == 0
        scale = max(1.0, np.abs(a).max())
        assert np.max(np.abs(a - b)) <= 1e-12 * scale
        assert np.max(np.abs(py.pi - c.pi)) <= 1e-12 * max(1.0, np.abs(py.pi).max())
        for k in ("sig", "Fx", "Fy", "eps", "k3", "m_y", "r_f", "y", "yd"):
            assert abs(py.last[k] - c.last[k]) <= 1e-12 * max(1.0, abs(py.last[k])), k
        rn = rng.normal(5, 1)
        py.sense(rn)
        c.sense(rn)
        assert abs(py.delta_hat - c.delta_hat) <= 1e-12 * max(1.0, abs(py.delta_hat))


def test_closed_loop_replay_against_mujoco():
    """Both controllers in the same MuJoCo loop (the circle, 1 cm approach and impact, adaptive law
    with an unknown payload): the torques stay equal to ~1e-12 along the whole run."""
    from roboadapt.runtime.mujoco_contour import run_contour
    from roboadapt.runtime.studies_contour import sinus

    cm = ContourModel(integrated(str(MECH / "two_link_circle.yaml")))
    pt = cm.pi_nominal.copy()
    names = [p.name for p in cm.model.params]
    pt[names.index("m_link2")] = 2.0
    law, gains = LAWS[1]
    force = {"epsilon0": 10.0, "k0": 20.0}
    kw = dict(duration=0.3, y0=-0.01, pi_true=pt)
    a = run_contour(cm, law, gains, force, sinus(0.5), **kw)
    ctl = ContourControllerC(cm, law, gains, force, 1.0 / 500)
    b = run_contour(cm, law, gains, force, sinus(0.5), controller=ctl, **kw)
    assert a.metrics["first_contact_time"] is not None
    assert np.max(np.abs(a.tau - b.tau)) < 1e-10 * np.abs(a.tau).max()
    assert np.max(np.abs(a.pi_hat - b.pi_hat)) < 1e-10
    assert ctl.rejected == 0


def test_status_codes_hold_the_last_good_torque():
    cm = ContourModel(integrated(str(MECH / "two_link_line.yaml")))
    c = ContourControllerC(cm, "computed-torque", LAWS[0][1], {"epsilon0": 10.0, "k0": 20.0}, 0.002)
    q = cm.im.solve_q([0.1])
    good = c.step(q, np.zeros(2), 0.1, 0.0, 0.0)
    pi0 = c.pi
    code, tau = c.step_status([np.nan, q[1]], np.zeros(2), 0.1, 0.0, 0.0)
    assert code == -1 and np.array_equal(tau, good)
    code, tau = c.step_status(q, np.zeros(2), np.inf, 0.0, 0.0)
    assert code == -1 and np.array_equal(tau, good)
    # the arm stretched out (q2 = 0): J_p, hence J = A⁻¹J_p, is singular
    code, tau = c.step_status([0.0, 0.0], np.zeros(2), 0.1, 0.0, 0.0)
    assert code == -4 and np.array_equal(tau, good) and np.all(np.isfinite(tau))
    assert np.array_equal(c.pi, pi0)


@pytest.mark.parametrize("field, value, code", [("dt", 0.0, -1), ("g1", -1.0, -3), ("g2", np.nan, -2),
                                                ("k0", -1.0, -7), ("v_eps", 0.0, -8), ("mu", -0.1, -9),
                                                ("eps_is_eps0", 2, -6), ("singular_tol", 1.0, -11)])
def test_init_validates(field, value, code):
    cm = ContourModel(integrated(str(MECH / "two_link_line.yaml")))
    c = ContourControllerC(cm, "adaptive", LAWS[1][1], {"epsilon0": 10.0, "k0": 20.0}, 0.002)
    cfg = type(c._cfg).from_buffer_copy(c._cfg)
    setattr(cfg, field, value)
    st = ctypes.create_string_buffer(len(c._state))
    assert c._fn("init")(st, ctypes.byref(cfg), None) == code


def test_generate_compiles_strict_and_regenerates_identically(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert main(["--quiet", "generate", str(MECH / "two_link_circle.yaml"), "--law", "contour-computed-torque",
                     "--out", str(out)]) == 0
    names = sorted(p.name for p in a.iterdir())
    assert "two_link_circle_contour_computed_torque.c" in names and "MANIFEST.txt" in names
    assert [n for n in names if not filecmp.cmp(a / n, b / n, shallow=False)] == []
    if shutil.which("make") and shutil.which("cc"):
        r = subprocess.run(["make", "-s"], cwd=a, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "-Werror" in (a / "Makefile").read_text() and (a / "libtwo_link_circle.so").exists()


def test_generate_refusals(tmp_path, capsys):
    out = tmp_path / "g"
    assert main(["--quiet", "generate", str(MECH / "two_link_line.yaml"), "--law", "theta-adaptive",
                 "--out", str(out)]) == 2
    assert "--law: 'theta-adaptive' is not a contour law" in capsys.readouterr().err and not out.exists()
    assert main(["--quiet", "generate", str(MECH / "two_link_line.yaml"), "--law", "contour-adaptive",
                 "--adaptation", "gradient", "--out", str(out)]) == 2
    assert "--adaptation" in capsys.readouterr().err and not out.exists()


def test_newton_failure_and_the_centre_of_the_circle():
    """On the circle: a grip point that jumps a quarter turn about the centre between two samples
    makes the foot-point Newton from the previous σ fail (ERR_NEWTON, where the Python reference
    silently keeps its 50th iterate); at the centre of the circle the contour frame A = [r′ + y n′, n]
    is singular (ERR_SINGULAR).  Both hold the last good torque; the next good sample works."""
    cm = ContourModel(integrated(str(MECH / "two_link_circle.yaml")))
    c = ContourControllerC(cm, "computed-torque", LAWS[0][1], {"epsilon0": 10.0, "k0": 20.0}, 0.002)
    q0 = cm.im.solve_q([0.0])
    good = c.step(q0, np.zeros(2), 0.0, 0.0, 0.0)
    jump = cm.point_q(np.pi / 2, 0.0, cm.im.solve_q([np.pi / 2]))
    code, tau = c.step_status(jump, np.zeros(2), 0.0, 0.0, 0.0)
    assert code == -3 and np.array_equal(tau, good)
    centre = cm.point_q(0.0, -0.3, q0)       # y = −R: the grip point on the centre (1.0, 0.5)
    assert np.allclose(np.array(cm.f_meas(centre, 0.0)[1]).ravel(), [1.0, 0.5])
    code, tau = c.step_status(centre, np.zeros(2), 0.0, 0.0, 0.0)
    assert code == -4 and np.array_equal(tau, good)
    assert np.allclose(c.step(q0, np.zeros(2), 0.0, 0.0, 0.0), good) and c.last_status == 0
