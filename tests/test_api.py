"""The documented Python API (``roboadapt.load`` …) against independent truth: the thesis's
closed forms of §3.4.1 typed in by hand (tests/test_thesis_closed_forms.py), finite
differences of the positions for the Jacobian, and a hand-computed elbow position."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import roboadapt
from roboadapt.symbolic.description import DescriptionError

from test_thesis_closed_forms import FOURBAR_NOMINAL, L1, fourbar_C, fourbar_H, fourbar_thesis_a, fourbar_Y

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fourbar():
    return roboadapt.load(ROOT / "robots" / "fourbar_arm.yaml")


def test_bundled_path_is_the_same_robot(fourbar):
    other = roboadapt.load("bundled:fourbar_arm")
    assert other.name == fourbar.name and other.standard_parameters == fourbar.standard_parameters


def test_dynamics_functions_match_eq_3_19_to_3_21(fourbar):
    rng = np.random.default_rng(3)
    a = fourbar_thesis_a(FOURBAR_NOMINAL)
    pi = fourbar.pi_nominal
    for _ in range(5):
        q, qd, qdr, qddr = rng.normal(size=(4, 2))
        assert np.allclose(np.array(fourbar.H(q, pi)), fourbar_H(q, a), atol=1e-12)
        assert np.allclose(np.array(fourbar.C(q, qd, pi)), fourbar_C(q, qd, a), atol=1e-12)
        Y, tau0 = fourbar.Y(q, qd, qdr, qddr)
        assert np.allclose(np.array(Y), fourbar_Y(q, qd, qdr, qddr), atol=1e-12)
        assert np.allclose(np.array(tau0), 0.0)


def test_base_parameters_are_the_reference_set(fourbar):
    bp = fourbar.base_parameters
    assert fourbar.m == len(bp) == 4
    assert np.allclose([p.nominal for p in bp], fourbar_thesis_a(FOURBAR_NOMINAL), atol=1e-12)
    assert all(p.expression and p.name for p in bp)


def test_position_and_jacobian(fourbar):
    rng = np.random.default_rng(4)
    q = rng.uniform(-np.pi, np.pi, 2)
    # link2's frame origin is the elbow, at l1 (cos q1, sin q1) (README: four-bar description)
    elbow = np.array(fourbar.position("link2")(q)).ravel()
    assert np.allclose(elbow, [L1 * np.cos(q[0]), L1 * np.sin(q[0]), 0.0], atol=1e-12)
    point = [0.3, -0.17, 0.0]
    pos, jac = fourbar.position("link2", point), fourbar.jacobian("link2", point)
    J = np.array(jac(q))
    h = 1e-6
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        fd = (np.array(pos(q + dq)).ravel() - np.array(pos(q - dq)).ravel()) / (2 * h)
        assert np.allclose(J[:, j], fd, atol=1e-8)
    R = np.array(fourbar.rotation("link2")(q))
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12)
    with pytest.raises(KeyError):
        fourbar.position("no_such_body")


def test_check_and_generate(fourbar, tmp_path):
    results = fourbar.check()
    assert results and all(r.holds for r in results)
    files = fourbar.generate("slotine-li", "gradient", tmp_path / "out")
    assert any(f.name == "fourbar_arm_slotine_li_gradient.c" for f in files)


def test_load_reports_bad_input(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = (ROOT / "robots" / "one_link.yaml").read_text()
    bad.write_text(text.replace("name: one_link", "name: 1bad", 1))
    assert "name: 1bad" in bad.read_text()
    with pytest.raises(DescriptionError) as err:
        roboadapt.load(bad)
    assert any(path == "name" for path, _ in err.value.problems)


def test_bundled_names_stay_inside():
    with pytest.raises(ValueError, match="bundled"):
        roboadapt.load("bundled:../../pyproject")


def test_simulate(tmp_path):
    c = roboadapt.simulate("bundled:scenarios/fourbar_slotine_li", engine="c")
    res = roboadapt.simulate("bundled:scenarios/fourbar_slotine_li")
    assert c.metrics == res.metrics          # the C loop is the Python loop, bit for bit
    # thesis §3.4.4 (joints as in docs/thesis-notes.md note 9): adaptive peaks about −3.1°, −0.7°
    peaks = res.metrics["peak_error_deg"]
    assert abs(peaks[0] - (-3.1)) < 0.31 and abs(peaks[1] - (-0.7)) < 0.07
