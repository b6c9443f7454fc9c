"""Long-run robustness of the adaptive four-bar on a non-exciting trajectory (a constant set-point)
with white velocity noise σ and unmodeled Coulomb friction.

Theory (independent of the code): on a set-point, q̇_r = −Λq̃ and q̈_r = −Λq̇_m, so the inertia
columns of Y carry −Λ·(measured velocity) while s carries the same measured velocity.  With white
noise ν of variance σ² on q̇_m the product has mean −Λσ², and the gradient law â̇ = −ΓYᵀs drifts
the inertia-like estimates (a1, a2 of eq. 3-20: τ_i ∋ a_i q̈_ri) at Γ·Λ·σ² per second, for ever:
the parameter drift that motivates the dead zone (§5.3) and parameter bounds (§5.4).  A dead zone
wider than the noise on s stops it; bounds keep â inside the box.  Tracking stays bounded in all
cases.  The short test runs 20 simulated seconds (in the default run); the 600-second soak is
marked slow (``python -m pytest -m slow tests/test_soak.py``)."""
import copy
import os

import numpy as np
import pytest
import yaml

from roboadapt.runtime import scenario
from roboadapt.runtime.simulate import run

FOURBAR = os.path.join(os.path.dirname(__file__), "..", "robots", "fourbar_arm.yaml")
SIGMA, GAMMA, LAMBDA = 0.05, 0.03, 10.0
DRIFT = GAMMA * LAMBDA * SIGMA ** 2           # per second, on a1 and a2
LOWER, UPPER = [0.1, 0.02, 0.0, 0.0], [0.2, 0.06, 0.05, 0.05]
BASE = {"robot": os.path.abspath(FOURBAR), "law": "slotine-li", "adaptation": "gradient",
        "gains": {"Kd": 3, "Lambda": LAMBDA, "Gamma": GAMMA}, "initial_estimates": "nominal",
        "trajectory": {"type": "expression", "q": ["0.5", "0.8"]},
        "plant": {"coulomb": 0.05}, "sensors": {"velocity_noise": SIGMA}, "seed": 1}


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOADAPT_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


def _soak(tmp_path, duration, **gains):
    d = copy.deepcopy(BASE)
    d["duration"] = duration
    d["gains"].update(gains)
    p = tmp_path / f"soak_{'_'.join(gains) or 'plain'}.yaml"
    p.write_text(yaml.safe_dump(d))
    return run(scenario.load(p))


def _slopes(res, until):
    k = res.log["t"] <= until
    return np.polyfit(res.log["t"][k], res.log["a_hat"][k], 1)[0]


def _check(tmp_path, duration):
    plain = _soak(tmp_path, duration)
    dz = _soak(tmp_path, duration, deadzone=5 * SIGMA)
    bounded = _soak(tmp_path, duration, lower=LOWER, upper=UPPER)
    a0 = np.asarray(plain.log["a_hat"][0])
    # no dead zone: the inertia estimates drift at Γ·Λ·σ² per second (over the first 20 s, before the
    # drifted estimates change the loop); the others much less
    s = _slopes(plain, 20.0)
    assert 0.7 * DRIFT < s[0] < 1.3 * DRIFT and 0.7 * DRIFT < s[1] < 1.3 * DRIFT, (s, DRIFT)
    assert np.all(np.abs(s[2:]) < 0.2 * DRIFT), s
    # dead zone wider than the noise on s: the estimates stay where they started
    assert np.abs(dz.log["a_hat"] - a0).max() < 1e-3 * DRIFT * duration
    # bounds: â never leaves the box
    a = bounded.log["a_hat"]
    assert np.all(a >= np.array(LOWER) - 1e-12) and np.all(a <= np.array(UPPER) + 1e-12)
    for r in (dz, bounded):            # with either remedy tracking stays bounded, for the whole run
        assert r.metrics["diverged_at"] is None
        assert max(r.metrics["peak_abs_error_deg"]) < 1.0
    return plain, dz, bounded


def test_drift_short(tmp_path):
    plain, _, _ = _check(tmp_path, 20.0)
    assert plain.metrics["diverged_at"] is None and max(plain.metrics["peak_abs_error_deg"]) < 1.0


@pytest.mark.slow
def test_soak_600_seconds(tmp_path):
    """Without a remedy the drift does not stop: it continues linearly until the drifted estimates
    destabilise the loop (with this seed the run diverges after about 400 s, â1 ≈ 0.5 and â3 < 0);
    with the dead zone or the bounds the 600 s run stays bounded."""
    plain, dz, bounded = _check(tmp_path, 600.0)
    assert dz.metrics["log_every"] == 2 and len(dz.log["t"]) <= 60_001           # the log stays bounded
    t_end = plain.log["t"][-1]
    grown = plain.log["a_hat"][-1] - plain.log["a_hat"][0]
    assert plain.metrics["diverged_at"] is not None or (grown[0] > 0.7 * DRIFT * t_end), plain.metrics
    assert grown[0] > 0.7 * DRIFT * min(t_end, 300.0)
    a2 = bounded.log["a_hat"][:, 1]                  # a2 reaches its bound and is held there (the noise
    assert a2.max() == pytest.approx(UPPER[1], abs=1e-12) and a2[-1] > UPPER[1] - 1e-3   # moves it in and out)
