"""Generated C: `_init` refuses what its header says it refuses, `_step` reports a documented
status and one bad sample never poisons the state (the C and the Python reference agree).

Truth: for the recovery tests, a twin controller that never receives the bad sample: after a
rejected sample the controller must continue bit for bit as the twin does.  For the codes, the
Python reference (runtime.reference, numpy + the model's CasADi functions) computed independently
of the C, and the values written in the header.
"""
import re

import numpy as np
import pytest

from roboadapt.codegen.controller_c import INIT_CODES, STEP_CODES
from roboadapt.codegen.generate import BUNDLED_LAWS, write_sources
from roboadapt.codegen.laws import ADAPTATIONS, c_name
from roboadapt.runtime.binding import Controller
from roboadapt.runtime.build import build_shared, load as load_lib
from roboadapt.runtime.reference import ReferenceController, init_code
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROBOT = "fourbar_arm"
S = {name: value for name, value, _ in STEP_CODES}
I = {name: value for name, value, _, _ in INIT_CODES}


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    model = build_model(load(ROOT / "robots" / f"{ROBOT}.yaml"))
    out = tmp_path_factory.mktemp("gen") / ROBOT
    write_sources(model, BUNDLED_LAWS, out)
    return model, out, load_lib(build_shared(out, ROBOT))


def _cfg(n, m, seed=1):
    rng = np.random.default_rng(seed)

    def spd(k, s):
        A = rng.normal(size=(k, k))
        return s * (A @ A.T / k + np.eye(k))
    mm = max(m, 1)
    return dict(dt=0.005, Kp=spd(n, 30), Kd=spd(n, 3), Lambda=spd(n, 10), Lambda2=spd(n, 2), lambda_h=5.0,
                Gamma=spd(mm, 0.03), Gamma1=spd(mm, 0.01), lambda_f=30., lambda0=4., k0=0.5, K0=spd(mm, 0.4),
                k_end=0.5, k_tau=1.0, deadzone=np.full(n, 1e-3), stiction=np.full(n, 0.05), use_bounds=1,
                a_min=np.full(mm, -1.), a_max=np.full(mm, 1.))


def _c_code(kit, law, adaptation, cfg, a0=None):
    model, _, lib = kit
    try:
        Controller(lib, c_name(ROBOT, law, adaptation), cfg, a0)
    except ValueError as e:
        return int(re.search(r"code (-?\d+)", str(e)).group(1))
    return 0


def _bad_configs(n, m, law, adaptation):
    """(label, config changes, expected code): every refusal reproduced from the hardening report, per law."""
    a = ADAPTATIONS[adaptation]
    asym = np.eye(m)
    asym[0, 1] = 0.5            # lower triangle = I (a one-triangle Cholesky accepts it)
    out = [("dt=+inf", {"dt": np.inf}, I["EINIT_DT"]), ("dt=0", {"dt": 0.0}, I["EINIT_DT"]),
           ("dt=nan", {"dt": np.nan}, I["EINIT_DT"]),
           ("nan in Kd", {"Kd": np.full((n, n), np.nan)}, I["EINIT_NONFINITE"]),
           ("inf in Lambda", {"Lambda": np.diag(np.full(n, np.inf))}, I["EINIT_NONFINITE"]),
           ("nan in an unused field", {"k_tau": np.nan}, I["EINIT_NONFINITE"]),
           ("nan in a_min", {"a_min": np.full(m, np.nan)}, I["EINIT_NONFINITE"]),
           ("negative stiction", {"stiction": -np.ones(n)}, I["EINIT_NEGATIVE"])]
    if law in ("pd", "computed-torque", "slotine-li", "slotine-li-integral"):
        out += [("Kd=-I", {"Kd": -np.eye(n)}, I["EINIT_KD"]), ("Kd=0", {"Kd": np.zeros((n, n))}, I["EINIT_KD"])]
    if law in ("pd", "computed-torque"):
        out += [("Kp=-I", {"Kp": -np.eye(n)}, I["EINIT_KP"])]
    if law.startswith("slotine-li"):
        out += [("Lambda=-I", {"Lambda": -np.eye(n)}, I["EINIT_LAMBDA"]),
                ("Lambda asymmetric", {"Lambda": np.eye(n) + np.triu(np.ones((n, n)), 1)}, I["EINIT_LAMBDA"])]
    if law == "slotine-li-integral":
        out += [("Lambda2=-I", {"Lambda2": -np.eye(n)}, I["EINIT_LAMBDA2"])]
    if law == "slotine-li-lambda-h":
        out += [("lambda_h=0", {"lambda_h": 0.0}, I["EINIT_LAMBDA_H"])]
    if adaptation != "none":
        out += [("Gamma=-I", {"Gamma": -np.eye(m)}, I["EINIT_GAMMA"]),
                ("Gamma=0", {"Gamma": np.zeros((m, m))}, I["EINIT_GAMMA"]),
                ("Gamma=nan", {"Gamma": np.full((m, m), np.nan)}, I["EINIT_NONFINITE"]),
                ("Gamma=inf*I", {"Gamma": np.diag(np.full(m, np.inf))}, I["EINIT_NONFINITE"]),
                ("Gamma asymmetric", {"Gamma": asym}, I["EINIT_GAMMA"]),
                ("a_min > a_max", {"a_min": np.ones(m), "a_max": -np.ones(m)}, I["EINIT_BOUNDS"])]
    if a.tracking:
        out += [("negative dead zone", {"deadzone": -np.ones(n)}, I["EINIT_NEGATIVE"])]
    if a.pi_type:
        out += [("Gamma1=-I", {"Gamma1": -np.eye(m)}, I["EINIT_GAMMA1"])]
    if a.prediction:
        out += [("lambda_f=0", {"lambda_f": 0.0}, I["EINIT_LAMBDA_F"])]
    if a.gain in ("efls", "bgf", "cf"):
        out += [("lambda0<0", {"lambda0": -1.0}, I["EINIT_LAMBDA0"])]
    if a.gain == "cf":
        out += [("K0=-I", {"K0": -np.eye(m)}, I["EINIT_K0_MATRIX"]), ("k_end=0", {"k_end": 0.0}, I["EINIT_K_END"])]
    return out


@pytest.mark.parametrize("law,adaptation", BUNDLED_LAWS)
def test_init_refuses_every_documented_bad_configuration(kit, law, adaptation):
    model = kit[0]
    n, m = model.n, model.m
    good = _cfg(n, m)
    if ADAPTATIONS[adaptation].gain == "bgf":
        good["k0"] = 1.0
    assert _c_code(kit, law, adaptation, good) == 0
    assert init_code(law, adaptation, good, None, n, m) == 0
    for label, change, expected in _bad_configs(n, m, law, adaptation):
        cfg = {**good, **change}
        assert _c_code(kit, law, adaptation, cfg) == expected, (law, adaptation, label)
        assert init_code(law, adaptation, cfg, None, n, m) == expected, (law, adaptation, label)
        with pytest.raises(ValueError, match=f"code {expected}:"):
            ReferenceController(model, law, adaptation, cfg)
    # a non-finite a0, and ±Inf bounds (allowed: "no bound")
    assert _c_code(kit, law, adaptation, good, np.full(m, np.nan)) == I["EINIT_NONFINITE"]
    if adaptation != "none":
        assert _c_code(kit, law, adaptation, {**good, "a_min": np.full(m, -np.inf), "a_max": np.full(m, np.inf)}) == 0
    # symmetric to rounding (1e-14 relative) is symmetric
    Kd = good["Kd"] + np.triu(np.full((n, n), 1e-14 * np.abs(good["Kd"]).max()), 1)
    assert _c_code(kit, law, adaptation, {**good, "Kd": Kd}) == 0


def _inputs(rng, n, scale=0.5):
    return [rng.normal(size=n) * scale for _ in range(5)]


@pytest.mark.parametrize("law,adaptation", BUNDLED_LAWS)
def test_a_bad_sample_is_rejected_and_the_next_one_recovers_exactly(kit, law, adaptation):
    """NaN/Inf in any input (t, q, q̇, q_d, q̇_d, q̈_d, measured torque) → ERR_INPUT, the last good
    torque, the state untouched; a huge finite sample that overflows → ERR_OUTPUT or ERR_GAIN,
    the state rolled back.  Afterwards the controller equals, bit for bit, a twin that never saw
    the bad samples, and the Python reference reports the same statuses."""
    model, _, lib = kit
    n, m = model.n, model.m
    cfg = _cfg(n, m)
    cfg["k0"] = 1.0
    P = c_name(ROBOT, law, adaptation)
    a0 = np.linspace(-0.05, 0.05, m)
    c, twin = Controller(lib, P, cfg, a0), Controller(lib, P, cfg, a0)
    ref = ReferenceController(model, law, adaptation, cfg, a0)
    rng = np.random.default_rng(11)
    dt = cfg["dt"]
    bad_kinds = ["t", 0, 1, 2, 3, 4, "tau_m"]
    last_good = np.zeros(n)
    for k in range(60):
        t = k * dt
        x = _inputs(rng, n)
        kind = bad_kinds[(k // 3) % len(bad_kinds)] if k % 3 == 2 else None
        huge = k % 9 == 5
        if kind is not None:
            xb = [v.copy() for v in x]
            tb, tm = t, rng.normal(size=n)
            bad = [np.nan, np.inf, -np.inf][k % 3]
            if kind == "t":
                tb = bad
            elif kind == "tau_m":
                tm = tm.copy()
                tm[k % n] = bad
            else:
                xb[kind][k % n] = bad
            a_before, s_before = c.estimates, c.s
            if kind == "tau_m":
                assert c.set_measured_torque(tm) == S["ERR_INPUT"]
                ref.set_measured_torque(tm)
            tau = c.step(tb, *xb)
            tau_r = ref.step(tb, *xb)
            assert c.status == S["ERR_INPUT"] == ref.status, (law, adaptation, k, kind)
            assert np.array_equal(tau, last_good) and np.array_equal(tau_r, tau_r)
            assert np.array_equal(c.estimates, a_before) and np.array_equal(c.s, s_before)
            if kind == "tau_m":        # a finite measured torque again (and the twin gets it too)
                tm = rng.normal(size=n)
                assert c.set_measured_torque(tm) == S["OK"]
                twin.set_measured_torque(tm)
                ref.set_measured_torque(tm)
            continue
        if huge:
            xh = [v * 1e200 for v in x]
            a_before, g_before = c.estimates, c.gain
            tau = c.step(t, *xh)
            ref.step(t, *xh)
            assert c.status == ref.status, (law, adaptation, k, c.status, ref.status)
            if c.status < 0:
                assert c.status in (S["ERR_OUTPUT"], S["ERR_GAIN"]), (law, adaptation, k, c.status)
                assert np.array_equal(tau, last_good)
                assert np.array_equal(c.estimates, a_before) and np.array_equal(c.gain, g_before)
            else:               # e.g. pd: −K_p q̃ of 1e200 is still finite
                assert np.array_equal(tau, twin.step(t, *xh)) and np.all(np.isfinite(tau))
                last_good = tau
            continue
        tau, tau_t, tau_r = c.step(t, *x), twin.step(t, *x), ref.step(t, *x)
        assert c.status >= 0 and c.status == twin.status == ref.status, (law, adaptation, k, c.status, ref.status)
        assert np.array_equal(tau, tau_t) and np.array_equal(c.estimates, twin.estimates), (law, adaptation, k)
        assert np.array_equal(c.gain, twin.gain) and np.array_equal(c.prediction_error, twin.prediction_error)
        assert np.abs(tau - tau_r).max() <= 1e-12 * max(1.0, np.abs(tau_r).max()), (law, adaptation, k)
        assert np.allclose(c.estimates, ref.a, rtol=1e-12, atol=1e-12), (law, adaptation, k)
        last_good = tau


def test_issue_reproduction_one_nan_no_longer_poisons_the_estimates(kit):
    """Before: one NaN in q made â non-finite and 0 of the next 100 000 finite steps gave a
    finite torque.  Now the NaN sample is rejected and every later torque is finite."""
    model, _, lib = kit
    n, m = model.n, model.m
    c = Controller(lib, c_name(ROBOT, "slotine-li", "gradient"), _cfg(n, m))
    rng = np.random.default_rng(2)
    c.step(0.0, *_inputs(rng, n))
    x = _inputs(rng, n)
    x[0][0] = np.nan
    c.step(0.005, *x)
    assert c.status == S["ERR_INPUT"]
    taus = [c.step(0.005 * k, *_inputs(rng, n)) for k in range(2, 2000)]
    assert np.all(np.isfinite(taus)) and np.all(np.isfinite(c.estimates))


def test_lost_positive_definiteness_is_reported_and_rolled_back(kit):
    """EFLS with e^{−λ₀Δ} = 0 in floating point and W(0) = 0 makes Q ← e^{−λ₀Δ}Q + ΔWᵀW = 0:
    the Cholesky factorization fails → ERR_GAIN, the gain and estimates unchanged, the held torque
    (zero: no good step yet); the Python reference says the same."""
    model, _, lib = kit
    n, m = model.n, model.m
    cfg = {**_cfg(n, m), "lambda0": 1e6}
    c = Controller(lib, c_name(ROBOT, "pd", "estimator-efls"), cfg)
    ref = ReferenceController(model, "pd", "estimator-efls", cfg)
    g0 = c.gain
    x = _inputs(np.random.default_rng(5), n)
    tau = c.step(0.0, *x)
    ref.step(0.0, *x)
    assert c.status == S["ERR_GAIN"] == ref.status
    assert np.array_equal(tau, np.zeros(n)) and np.array_equal(c.gain, g0)


def test_parameter_bound_reports_at_bound(kit):
    model, _, lib = kit
    n, m = model.n, model.m
    cfg = {**_cfg(n, m), "Gamma": 50.0 * np.eye(m), "a_min": np.full(m, -1e-3), "a_max": np.full(m, 1e-3)}
    c = Controller(lib, c_name(ROBOT, "slotine-li", "gradient"), cfg)
    ref = ReferenceController(model, "slotine-li", "gradient", cfg)
    rng = np.random.default_rng(9)
    seen = set()
    for k in range(20):
        x = _inputs(rng, n, 2.0)
        c.step(k * 0.005, *x)
        ref.step(k * 0.005, *x)
        assert c.status == ref.status
        seen.add(c.status)
        assert np.all(np.abs(c.estimates) <= 1e-3)
    assert S["AT_BOUND"] in seen


@pytest.mark.parametrize("law,adaptation", [("slotine-li", "composite-cf"), ("slotine-li", "pi"),
                                            ("slotine-li-integral", "gradient")])
def test_reset_restarts_like_init(kit, law, adaptation):
    model, _, lib = kit
    n, m = model.n, model.m
    cfg = _cfg(n, m)
    P = c_name(ROBOT, law, adaptation)
    a0 = np.linspace(-0.05, 0.05, m)
    rng = np.random.default_rng(4)
    xs = [_inputs(rng, n) for _ in range(15)]
    c, fresh = Controller(lib, P, cfg, a0), Controller(lib, P, cfg, a0)
    for k, x in enumerate(xs):
        c.step(k * 0.005, *x)
    learnt = c.estimates if not ADAPTATIONS[adaptation].pi_type else None
    assert c.reset(a0) == 0
    for k, x in enumerate(xs):
        assert np.array_equal(c.step(k * 0.005, *x), fresh.step(k * 0.005, *x))
        assert np.array_equal(c.estimates, fresh.estimates)
    if learnt is not None:
        c2 = Controller(lib, P, cfg, a0)
        for k, x in enumerate(xs):
            c2.step(k * 0.005, *x)
        before = c2.estimates
        assert c2.reset(None) == 0 and np.array_equal(c2.estimates, before)   # warm restart keeps â
    assert c.reset(np.full(m, np.nan)) == I["EINIT_NONFINITE"]


def test_header_documents_every_code_with_its_value(kit):
    _, out, _ = kit
    for law, adaptation in BUNDLED_LAWS:
        P = c_name(ROBOT, law, adaptation)
        h = (out / f"{P}.h").read_text()
        assert 'extern "C"' in h
        for name, value, _ in STEP_CODES:
            assert re.search(rf"\b{P.upper()}_{name} = {value}\b", h), (P, name)
        for name, value, _, _ in INIT_CODES:
            assert re.search(rf"\b{P.upper()}_{name} = {value}\b", h), (P, name)


def test_docs_list_every_code_with_its_value():
    """docs/generated-c.md is the user's table of codes: it must match the generator's."""
    text = (ROOT / "docs" / "generated-c.md").read_text()
    for name, value, _ in STEP_CODES:
        assert f"| `{name}` | {value} |" in text, name
    for name, value, _, _ in INIT_CODES:
        assert f"| `{name}` | {value} |" in text, name
