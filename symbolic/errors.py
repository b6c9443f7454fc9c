"""The error raised for a description that cannot be accepted.

It lives in its own module so that both :mod:`roboadapt.symbolic.description` (which reads
YAML and validates) and :mod:`roboadapt.symbolic.urdf` (which the description reader calls to
expand a ``urdf:`` document) can raise it without importing each other.
:mod:`roboadapt.symbolic.description` re-exports it; that remains the documented import.
"""
from __future__ import annotations


class DescriptionError(ValueError):
    """A description that cannot be accepted; ``problems`` is a list of (path, reason)."""

    def __init__(self, problems: list[tuple[str, str]]):
        self.problems = problems
        super().__init__("\n".join(f"{p}: {r}" if p else r for p, r in problems))

    def __reduce__(self):  # pickles with its problems (it crosses reproduce's process pool)
        return (type(self), (self.problems,))
