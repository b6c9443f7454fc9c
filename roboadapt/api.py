"""The documented Python API: load a robot, get its dynamics as CasADi functions, check it,
generate C for it and simulate a scenario.

The command line (``roboadapt check / generate / simulate``) is a thin layer over these
functions; use them from a notebook or a script::

    import numpy as np
    import roboadapt

    robot = roboadapt.load("robots/fourbar_arm.yaml")      # or "bundled:fourbar_arm"
    H = robot.H(np.zeros(robot.n), robot.pi_nominal)        # inertia matrix H(q, π)
    J = robot.jacobian("link2", [0.3, 0.0, 0.0])            # CasADi Function q -> 3×n
    for p in robot.base_parameters:                         # what a1..am are
        print(p.name, "=", p.expression, "nominal", p.nominal)
    assert all(r.holds for r in robot.check())              # exact proofs, as `roboadapt check`
    robot.generate("slotine-li", "gradient", "out/fourbar_arm")
    result = roboadapt.simulate("robots/scenarios/fourbar_slotine_li.yaml")
    print(result.metrics["peak_error_deg"])

Every function here takes the same inputs as the command and raises the same errors
(:class:`roboadapt.symbolic.description.DescriptionError` for bad input, with its
``problems`` as ``(path, reason)`` pairs).

Signatures of the dynamics functions (``q``, ``qd``… are numpy vectors of length ``n``;
``pi`` the standard parameters in the order of :attr:`Robot.standard_parameters`):

=============  ==========================  ===============================================
function       inputs                      output
=============  ==========================  ===============================================
``H``          q, pi                       inertia matrix H (n×n)
``C``          q, qd, pi                   Christoffel-form Coriolis matrix C (eq. 2-4)
``g``          q, pi                       gravity torque g (n)
``F``          qd, pi                      friction torque (n)
``Y``          q, qd, qdr, qddr            Y (n×m) and the known part τ₀ (eq. 3-4)
``Ym``         q, qd, qdr, qddr, lam       Y_m and τ₀ (§3.6A, K_d = λĤ)
``Y1``         q, qd, qdd                  Y₁ and τ₀ (eq. 6-4)
``Yp``, ``Yb`` q, qd                       H q̇ = Y_p a + p₀; −Cᵀq̇ + g + F = Y_b a + b₀ (6-5/6-6)
=============  ==========================  ===============================================
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

__all__ = ["load", "simulate", "Robot", "BaseParameter"]


@dataclass(frozen=True)
class BaseParameter:
    """One adapted parameter aᵢ: its name, its expression in the standard parameters, its
    nominal value (from the description)."""
    name: str
    expression: str
    nominal: float


class Robot:
    """A validated description with its symbolic model (see :func:`load`)."""

    def __init__(self, description, model, path: Path):
        self.description = description   #: :class:`roboadapt.symbolic.description.Robot`
        self.model = model               #: :class:`roboadapt.symbolic.model.Model`
        self.path = path

    # -- sizes and names ---------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.description.name

    @property
    def n(self) -> int:
        """Number of generalized coordinates."""
        return self.model.n

    @property
    def m(self) -> int:
        """Number of adapted (base) parameters."""
        return self.model.m

    @property
    def coordinates(self) -> list[str]:
        return list(self.description.coordinate_names)

    @property
    def standard_parameters(self) -> list[str]:
        """Names of the standard parameters π, in the order the functions take them."""
        return [p.name for p in self.model.params]

    @property
    def pi_nominal(self):
        """The nominal standard parameters π (numpy vector)."""
        return self.model.pi_nominal

    @property
    def base_parameters(self) -> list[BaseParameter]:
        """The adapted parameters a₁…a_m, as :class:`BaseParameter` (name, expression, nominal)."""
        from roboadapt.symbolic.base_parameters import format_expression

        b = self.model.base
        return [BaseParameter(nm, format_expression(ex), float(nom))
                for nm, ex, nom in zip(b.names, b.expressions, b.nominal)]

    # -- dynamics ----------------------------------------------------------------------
    def function(self, name: str):
        """The CasADi function ``name`` (one of H, C, g, F, Y, Ym, Y1, Yp, Yb; see the module
        docstring for the signatures). Numeric: the kinematic constants are substituted."""
        return self.model.function(name)

    def __getattr__(self, name: str):
        if name in ("H", "C", "g", "F", "Y", "Ym", "Y1", "Yp", "Yb"):
            return self.function(name)
        raise AttributeError(name)

    # -- kinematics --------------------------------------------------------------------
    def _point(self, body: str, point: Sequence[float]):
        import casadi as ca

        names = [b.name for b in self.description.bodies]
        if body not in names:
            raise KeyError(f"no body {body!r}; bodies: {', '.join(names)}")
        if len(point) != 3:
            raise ValueError("point: three coordinates in the body frame")
        kin = self.model.kin
        p = kin.p[body] + ca.mtimes(kin.R[body], ca.DM([float(x) for x in point]))
        return self.model.numeric(p)

    def position(self, body: str, point: Sequence[float] = (0.0, 0.0, 0.0)):
        """CasADi function q → world position (3) of a point given in ``body``'s frame."""
        import casadi as ca

        return ca.Function(f"{self.name}_{body}_position", [self.model.q], [self._point(body, point)],
                           ["q"], ["p"])

    def rotation(self, body: str):
        """CasADi function q → world rotation matrix (3×3) of ``body``'s frame."""
        import casadi as ca

        self._point(body, (0, 0, 0))
        return ca.Function(f"{self.name}_{body}_rotation", [self.model.q],
                           [self.model.numeric(self.model.kin.R[body])], ["q"], ["R"])

    def jacobian(self, body: str, point: Sequence[float] = (0.0, 0.0, 0.0)):
        """CasADi function q → ∂p/∂q (3×n), the translational Jacobian of a body point."""
        import casadi as ca

        p = self._point(body, point)
        return ca.Function(f"{self.name}_{body}_jacobian", [self.model.q], [ca.jacobian(p, self.model.q)],
                           ["q"], ["J"])

    # -- the three jobs ----------------------------------------------------------------
    def check(self):
        """Prove the structural properties (as ``roboadapt check``); a list of check results,
        each with ``name``, ``holds``, ``method`` and ``detail``."""
        from roboadapt.symbolic.checks import check_model

        return check_model(self.model)

    def generate(self, law: str, adaptation: str = "none", out: str | Path | None = None) -> list[Path]:
        """Write the C sources of one law/adaptation into ``out`` (default ``generated/<robot>``),
        as ``roboadapt generate``; returns the files written."""
        from roboadapt.codegen.generate import write_sources

        out = Path(out) if out is not None else Path("generated") / self.name
        return write_sources(self.model, [(law, adaptation)], out)


def _resolve(path: str | Path) -> Path:
    """A path, or ``bundled:NAME`` for a description shipped with roboadapt (``.yaml`` implied)."""
    text = str(path)
    if text.startswith("bundled:"):
        from importlib.resources import files

        rel = text[len("bundled:"):]
        if not rel.endswith(".yaml"):
            rel += ".yaml"
        if Path(rel).is_absolute() or ".." in Path(rel).parts:
            raise ValueError(f"{text}: a bundled name stays inside the bundled robots (no '..', no absolute path)")
        return Path(str(files("roboadapt.robots").joinpath(rel)))
    return Path(text)


def load(path: str | Path) -> Robot:
    """Load and validate a robot description (YAML, possibly importing a URDF) and derive its
    symbolic model. ``path`` may be ``bundled:NAME`` for a bundled robot."""
    from roboadapt.symbolic.description import load as load_description
    from roboadapt.symbolic.model import build_model

    p = _resolve(path)
    robot = load_description(p)
    return Robot(robot, build_model(robot), p)


def simulate(scenario: str | Path, engine: str = "python"):
    """Run a closed-loop scenario with the generated C controller and plant (as ``roboadapt
    simulate --engine``): ``python`` drives the loop sample by sample, ``c`` runs it in one C call
    (the same log), ``continuous`` integrates the continuous-time loop. Returns a result with
    ``metrics`` (dict) and ``log`` (dict of arrays)."""
    from roboadapt.runtime import scenario as scenario_mod

    scn = scenario_mod.load(_resolve(scenario))
    if engine == "python":
        from roboadapt.runtime.simulate import run
        return run(scn)
    if engine == "c":
        from roboadapt.runtime.compiled_loop import run_compiled
        return run_compiled(scn)
    if engine == "continuous":
        from roboadapt.runtime.compiled_loop import run_continuous
        return run_continuous(scn)
    raise ValueError(f"engine: unknown engine {engine!r} (python, c or continuous)")
