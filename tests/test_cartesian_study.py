"""The §3.7 study (runtime/studies_cartesian.py) at reduced duration: its claims hold on the real
runs; the parameter claim fails when adaptation is all but switched off; the report carries it."""
from __future__ import annotations

import functools

import pytest

from roboadapt.runtime import reproduce as rp
from roboadapt.runtime import studies_cartesian as S


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    out = tmp_path_factory.mktemp("cart")
    return S.compute(out, True, None, planar_duration=8.0, panda_duration=4.0, ur5_duration=6.0), out


def test_claims_hold_at_reduced_duration(short):
    res, out = short
    R = {"cartesian": res["cartesian"]}
    for claim in S.CLAIMS:
        assert claim.check(R), (claim.text, claim.measure(R))
    c = R["cartesian"]
    for k in ("planar_a", "planar_b", "panda_a", "planar_a_composite", "panda_a_mujoco", "ur5_b"):
        assert c[k]["error_samples"] == 0 and c[k]["damped_samples"] == 0
    assert abs(c["panda_a"]["mass_end"] - 4.0) < 0.2
    assert abs(c["ur5_b"]["mass_end"] - 3.0) < 0.05
    assert len(res["_figures"]) == 6 and all((out / fn).stat().st_size > 10_000 for _, fn in res["_figures"])


def test_mujoco_crosscheck_fails_when_the_plants_differ(short):
    """The MuJoCo claim compares the two plants: MuJoCo simulating a 5 kg payload (our plant: 4 kg) fails it."""
    res, _ = short
    cm = S.panda_model()
    pi = S.panda_plant(cm)
    pi[[p.name for p in cm.model.params].index("m_load")] = 5.0
    builtin = S.run_panda(4.0)
    other = S.run_panda(4.0, engine="mujoco", pi=pi)
    R = {"cartesian": {**res["cartesian"], "panda_a": S.panda_summary(builtin),
                       "panda_a_mujoco": S.panda_summary(other, builtin)}}
    claim = next(c for c in S.CLAIMS if "MuJoCo" in c.text)
    assert not claim.check(R), claim.measure(R)
    assert R["cartesian"]["panda_a_mujoco"]["x_err_diff_rms"] > 0.01 * R["cartesian"]["panda_a"]["rms_first"]


def test_parameter_claim_fails_without_adaptation(tmp_path):
    """With Γ ≈ 0 the estimates stay at the nominal guess: the â → a claim must report DOES NOT HOLD."""
    res = S.compute(tmp_path, False, None, planar_duration=3.0, panda=False, planar_gamma=(1e-9,) * 4, ur5=False,
                    composite=False)
    R = {"cartesian": res["cartesian"]}
    claim = next(c for c in S.CLAIMS if "â → a" in c.text)
    assert not claim.check(R)
    assert R["cartesian"]["planar_a"]["a_err_end"] > 0.8


def test_study_is_in_the_report(tmp_path, monkeypatch):
    st = next(s for s in rp.STUDIES if s.key == "3.7")
    monkeypatch.setattr(st, "compute", functools.partial(S.compute, planar_duration=4.0, panda=False, ur5=False,
                                                         composite=False))
    rp.reproduce(tmp_path, only="3.7", figures=True)
    text = (tmp_path / "report.md").read_text()
    assert "## §3.7: Cartesian-space adaptive control" in text
    assert "x̃ → 0 (eq. 3-41)" in text and "cartesian_planar_a.png" in text
    assert "DOES NOT HOLD" in text      # the Panda claim: not run here, so reported as not holding
