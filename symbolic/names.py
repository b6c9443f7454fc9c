"""The rules for names in a robot description (shared by the validator and the URDF import).

Every name (robot, coordinate, constant, parameter, body, payload, constraint) ends up in
generated code: as a CasADi function name, a C identifier, a file name or a key of the
plant's parameter table.  The rules below are the intersection of what those consumers accept,
so that a name the validator accepts works end to end (check, generate, compile):

* an ASCII C identifier **starting with a letter** (C reserves identifiers that begin with an
  underscore at file scope, and CasADi refuses function names that do not start with a letter);
* **no two consecutive underscores** (CasADi's ``Function.check_name`` refuses them, and C++
  reserves such identifiers everywhere);
* not a C or Python keyword, not a built-in name of the expression grammar (``pi``, ``sin`` …),
  not ``base`` or ``t``;
* the **robot name** may in addition not end with an underscore (it is joined to kernel names as
  ``<robot>_<kernel>``, which would put two underscores together).  CasADi also refuses the
  whole function names ``null``, ``jac`` and ``hess``; no description name is ever used alone as
  a function name (always ``<robot>_<kernel>`` or ``loop_closure_<constraint>``), so these are
  accepted;
* at most :data:`MAX_NAME_LENGTH` characters (the robot name becomes part of file names such as
  ``<robot>_<law>_<adaptation>.c``; a 255-byte file-name limit is common).

:func:`sanitise` turns any URDF name into a name that satisfies these rules.
"""
from __future__ import annotations

import keyword
import re
from typing import Optional

from . import expressions as ex

MAX_NAME_LENGTH = 64

C_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
C_KEYWORDS = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
    "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
    "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
    "volatile", "while", "_Bool", "_Complex", "_Imaginary",
}
#: names of the expression grammar and of the description format
RESERVED = set(ex.FUNCTIONS) | set(ex.BUILTIN_CONSTANTS) | {"base", "t"}
#: whole function names CasADi refuses (``casadi::Function::check_name``, CasADi 3.8); see above
CASADI_RESERVED = {"null", "jac", "hess"}


def problem(name: str, robot: bool = False) -> Optional[str]:
    """Why ``name`` is not an acceptable name (None if it is).  ``robot``: the robot's own name."""
    if not isinstance(name, str) or not C_IDENT.match(name):  # anchored: \Z, no trailing newline
        return f"{name!r} is not a valid C identifier"
    if len(name) > MAX_NAME_LENGTH:
        return f"name longer than {MAX_NAME_LENGTH} characters ({len(name)})"
    if not name[0].isalpha():
        return f"{name!r} must start with a letter (C reserves names that start with an underscore)"
    if "__" in name:
        return f"{name!r} contains two consecutive underscores (refused by CasADi, reserved in C++)"
    if name in C_KEYWORDS or keyword.iskeyword(name):
        return f"{name!r} is a reserved word"
    if name in RESERVED:
        return f"{name!r} is reserved (built-in name)"
    if robot and name.endswith("_"):
        return (f"{name!r} ends with an underscore (the robot name is joined to kernel names as "
                "<robot>_<kernel>, which would contain two consecutive underscores)")
    return None


def sanitise(raw: str, taken: set[str], kind: str) -> str:
    """A name derived from the URDF name ``raw`` that :func:`problem` accepts (with ``robot``
    for ``kind == "robot"``) and that is not in ``taken`` (which it is added to).

    Characters outside ``[A-Za-z0-9_]`` become ``_``; runs of underscores collapse to one and
    leading/trailing underscores are dropped; a name that then does not start with a letter, is
    empty, or is a reserved word gets ``kind`` joined to it (``1st`` -> ``joint_1st``, ``int`` ->
    ``int_joint``, ``base`` -> ``base_link``); names are cut to :data:`MAX_NAME_LENGTH`; clashes
    get ``_2``, ``_3``, …
    """
    name = re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", str(raw))).strip("_")
    if not name or not name[0].isalpha():
        name = f"{kind}_{name}" if name else kind
    if problem(name, robot=kind == "robot") is not None:   # a reserved word
        name = f"{name}_{kind}"
    name = name[:MAX_NAME_LENGTH].rstrip("_")
    out, k = name, 2
    while out in taken:
        suffix = f"_{k}"
        out = name[:MAX_NAME_LENGTH - len(suffix)].rstrip("_") + suffix
        k += 1
    assert problem(out, robot=kind == "robot") is None, out
    taken.add(out)
    return out
