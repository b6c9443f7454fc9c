"""roboadapt: YAML robot description → exact symbolic dynamics → dependency-free C adaptive controllers.

The package's sub-packages live at the repository root, as the project's layout asks
(``symbolic/``, ``codegen/``, ``runtime/``, and the bundled ``robots/``); the build
backend maps them to ``roboadapt.symbolic``, ``roboadapt.codegen``, ``roboadapt.runtime``
and ``roboadapt.robots`` (``[tool.setuptools.package-dir]`` in ``pyproject.toml``).
Importing :mod:`roboadapt` itself is cheap: nothing heavy (CasADi, numpy) is loaded
until a function is called.

The Python API is :mod:`roboadapt.api`: :func:`load`, :func:`simulate`, and the
:class:`~roboadapt.api.Robot` they return.
"""
from __future__ import annotations

__version__ = "0.2.0"
__all__ = ["load", "simulate", "__version__"]


def load(path):
    """Load a robot description and derive its model: :func:`roboadapt.api.load`."""
    from roboadapt.api import load as _load

    return _load(path)


def simulate(scenario, engine: str = "python"):
    """Run a closed-loop scenario: :func:`roboadapt.api.simulate`."""
    from roboadapt.api import simulate as _simulate

    return _simulate(scenario, engine)
