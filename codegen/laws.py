"""The catalogue of control and adaptation laws that can be generated, by kebab-case name.

Control laws (thesis ch. 2–3, 5):

* ``pd`` — τ = −K_p q̃ − K_d q̃̇, each joint with its own error (§3.4.4, eq. 5-4a;
  erratum 3).
* ``computed-torque`` — τ = Ĥ(q̈_d − K_v q̃̇ − K_p q̃) + Ĉq̇ + ĝ + F̂ with the
  current estimates (§5.4; K_v = 2ω, K_p = ω² for a natural frequency ω).
* ``slotine-li`` — τ = Y(q, q̇, q̇_r, q̈_r) â − K_d s, q̇_r = q̇_d − Λq̃ (eq. 3-1,
  3-11/3-14).  With adaptation ``none`` and â = a it is the known-parameter law.
* ``slotine-li-lambda-h`` — K_d = λĤ: τ = Y_m â (eq. 3-32); its tracking
  adaptation uses Y_m (eq. 3-33); with ``none`` and â = a it is eq. 3-31.
* ``slotine-li-integral`` — ``slotine-li`` with q̇_r = q̇_d − Λ₁q̃ − Λ₂∫q̃ (eq. 3-36).

Adaptation laws (ch. 3, 6, 7), all of the form â̇ = −P (χ_s Yᵀs + χ_e Wᵀe):

* ``none`` — â held at its initial value.
* ``gradient`` — tracking-error based (TEB), P = Γ constant (eq. 3-12).
* ``pi`` — PI-type: â = â₀ − Γ₁Yᵀs, â̇₀ = −ΓYᵀs (eq. 3-35).
* ``composite-cg`` / ``composite-bgf`` / ``composite-cf`` — eq. 7-1 with R = I and
  the constant-gain (7-3), bounded-gain-forgetting (7-4/7-5) or cushioned-floor
  (7-6, time-varying bound 6-36/6-37) gain.
* ``estimator-gradient`` / ``estimator-sls`` / ``estimator-efls`` /
  ``estimator-bgf`` / ``estimator-cf`` — the prediction-error estimators of
  ch. 6 on y = W a (eq. 6-9 with 6-13, 6-16, 6-22, 6-26/6-27, 6-33); they run
  alongside any control law.
"""
from __future__ import annotations

from dataclasses import dataclass

CONTROL_LAWS = ("pd", "computed-torque", "slotine-li", "slotine-li-lambda-h", "slotine-li-integral")
SLOTINE_LI_FAMILY = ("slotine-li", "slotine-li-lambda-h", "slotine-li-integral")


@dataclass(frozen=True)
class Adaptation:
    name: str
    tracking: bool      # uses Yᵀs
    prediction: bool    # uses Wᵀe (needs the filters)
    gain: str           # constant | sls | efls | bgf | cf
    pi_type: bool = False


ADAPTATIONS = {a.name: a for a in (
    Adaptation("none", False, False, "constant"),
    Adaptation("gradient", True, False, "constant"),
    Adaptation("pi", True, False, "constant", pi_type=True),
    Adaptation("composite-cg", True, True, "constant"),
    Adaptation("composite-bgf", True, True, "bgf"),
    Adaptation("composite-cf", True, True, "cf"),
    Adaptation("estimator-gradient", False, True, "constant"),
    Adaptation("estimator-sls", False, True, "sls"),
    Adaptation("estimator-efls", False, True, "efls"),
    Adaptation("estimator-bgf", False, True, "bgf"),
    Adaptation("estimator-cf", False, True, "cf"),
)}


class LawError(ValueError):
    pass


def check_combination(law: str, adaptation: str) -> Adaptation:
    """Validate a (law, adaptation) pair; raise LawError with a clear message."""
    if law not in CONTROL_LAWS:
        raise LawError(f"unknown control law {law!r} (choose from: {', '.join(CONTROL_LAWS)})")
    if adaptation not in ADAPTATIONS:
        raise LawError(f"unknown adaptation {adaptation!r} (choose from: {', '.join(ADAPTATIONS)})")
    a = ADAPTATIONS[adaptation]
    if a.tracking and law not in SLOTINE_LI_FAMILY:
        raise LawError(f"adaptation {adaptation!r} is driven by s and needs a Slotine–Li law "
                       f"({', '.join(SLOTINE_LI_FAMILY)}), not {law!r}")
    return a


def c_name(robot: str, law: str, adaptation: str) -> str:
    """C prefix of a generated controller, e.g. fourbar_arm_slotine_li_gradient."""
    base = f"{robot}_{law.replace('-', '_')}"
    return base if adaptation == "none" else f"{base}_{adaptation.replace('-', '_')}"
