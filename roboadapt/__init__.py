"""roboadapt: YAML robot description → exact symbolic dynamics → dependency-free C adaptive controllers.

The package's sub-packages live at the repository root, as the project's layout asks
(``symbolic/``, ``codegen/``, ``runtime/``, and the bundled ``robots/``); the build
backend maps them to ``roboadapt.symbolic``, ``roboadapt.codegen``, ``roboadapt.runtime``
and ``roboadapt.robots`` (``[tool.setuptools.package-dir]`` in ``pyproject.toml``).
Importing :mod:`roboadapt` itself is cheap: nothing heavy (CasADi, numpy) is loaded
until a sub-package is used.
"""
from __future__ import annotations

__version__ = "0.2.0"
