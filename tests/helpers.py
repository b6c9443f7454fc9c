"""Small helpers shared by the tests (not oracles: no dynamics here).

* :func:`assert_close`: max-abs comparison with the error, the tolerance and both arrays in the
  message; a module binds its own tolerance with ``functools.partial(assert_close, tol=TOL)``.
* :func:`ev`, :func:`vec`: evaluate a model's CasADi function into numpy arrays.
* :func:`write_doc`, :func:`with_value`: scenario documents written to a temporary folder, and a
  copy of a document with one nested value set (``None`` removes the key).
"""
from __future__ import annotations

import copy

import numpy as np
import yaml


def assert_close(a, b, tol, what=""):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    assert err <= tol, f"{what}: max abs error {err:.3e} > {tol:.1e}\n{a}\n!=\n{b}"


def ev(model, name, *args):
    """Evaluate a model function; returns a tuple of numpy arrays (2-D kept for matrices)."""
    out = model.function(name)(*[np.asarray(x, dtype=float) for x in args])
    if not isinstance(out, (list, tuple)):
        out = [out]
    return tuple(np.array(o) for o in out)


def vec(x):
    return np.asarray(x, dtype=float).reshape(-1)


def write_doc(tmp_path, doc, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc, allow_unicode=True))
    return p


def with_value(path, value, doc):
    """A deep copy of ``doc`` with ``doc[path[0]][path[1]]… = value`` (``None`` removes the key)."""
    d = copy.deepcopy(doc)
    cur = d
    for k in path[:-1]:
        cur = cur.setdefault(k, {})
    if value is None:
        cur.pop(path[-1], None)
    else:
        cur[path[-1]] = value
    return d
