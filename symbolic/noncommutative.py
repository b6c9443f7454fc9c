"""A tiny free associative algebra with transposition and a time derivative, for matrix identities
that must hold for matrices of *every* size (the Cartesian skew proof of thesis §3.7, any n).

An element is a finite sum Σ c_w · w of words w = (L₁, …, L_r) over letters that stand for
matrices (or vectors), with rational coefficients c_w.  Letters do not commute, so an identity
that reduces to zero here holds for every substitution of conformable real matrices: nothing
about their entries, their size or their commutation is used.  Transposition is the
anti-involution (L₁⋯L_r)ᵀ = L_rᵀ⋯L₁ᵀ with a per-letter rule (a letter's transpose is another
letter, itself for a symmetric matrix, or minus itself for a skew one).  The time derivative is
the derivation D(L₁⋯L_r) = Σ_i L₁⋯D(L_i)⋯L_r (Leibniz' rule for matrix products) with a per-letter
rule (D(K) = −K J̇ K for K = J⁻¹, from d/dt(KJ) = 0).

Deciding an identity is exact: the normal form of an element is the dict of its words with
non-zero coefficients, and the identity holds iff that dict is empty.  There is no sampling and
no simplification heuristic.
"""
from __future__ import annotations

from fractions import Fraction


class Alphabet:
    """Letters with their transposes (``transpose[L] = (L', sign)``: Lᵀ = sign·L') and their time
    derivatives (``derivative[L]``: an :class:`NC`, or missing when the identity never needs it)."""

    def __init__(self, transpose: dict, derivative: dict | None = None):
        self.transpose = dict(transpose)
        self.derivative = dict(derivative or {})
        for a, (b, sign) in self.transpose.items():
            if b not in self.transpose or self.transpose[b][0] != a or self.transpose[b][1] != sign:
                raise ValueError(f"transpose of {a!r}: must be an involution ({b!r} does not map back)")

    def letter(self, name: str) -> "NC":
        if name not in self.transpose:
            raise KeyError(f"unknown letter {name!r}")
        return NC(self, {(name,): Fraction(1)})


class NC:
    """An element of the free algebra over an :class:`Alphabet` (see the module docstring)."""

    __slots__ = ("alpha", "terms")

    def __init__(self, alpha: Alphabet, terms: dict | None = None):
        self.alpha = alpha
        self.terms = {w: Fraction(c) for w, c in (terms or {}).items() if c != 0}

    def _new(self, terms):
        return NC(self.alpha, terms)

    @staticmethod
    def _acc(out: dict, w, c):
        v = out.get(w, 0) + c
        if v:
            out[w] = v
        else:
            out.pop(w, None)

    def __add__(self, other: "NC") -> "NC":
        out = dict(self.terms)
        for w, c in other.terms.items():
            self._acc(out, w, c)
        return self._new(out)

    def __neg__(self) -> "NC":
        return self._new({w: -c for w, c in self.terms.items()})

    def __sub__(self, other: "NC") -> "NC":
        return self + (-other)

    def __rmul__(self, scalar) -> "NC":
        return self._new({w: Fraction(scalar) * c for w, c in self.terms.items()})

    def __mul__(self, other) -> "NC":
        if not isinstance(other, NC):
            return self.__rmul__(other)
        out: dict = {}
        for w1, c1 in self.terms.items():
            for w2, c2 in other.terms.items():
                self._acc(out, w1 + w2, c1 * c2)
        return self._new(out)

    @property
    def T(self) -> "NC":
        """The transpose (anti-involution: reverse each word, transpose each letter)."""
        out: dict = {}
        tr = self.alpha.transpose
        for w, c in self.terms.items():
            sign = 1
            word = []
            for L in reversed(w):
                L2, s = tr[L]
                sign *= s
                word.append(L2)
            self._acc(out, tuple(word), sign * c)
        return self._new(out)

    def rate(self) -> "NC":
        """The time derivative by Leibniz' rule and the alphabet's derivative of each letter."""
        out = self._new({})
        der = self.alpha.derivative
        for w, c in self.terms.items():
            for i, L in enumerate(w):
                if L not in der:
                    raise KeyError(f"the derivative of {L!r} is not defined in this alphabet")
                left = self._new({w[:i]: Fraction(1)})
                right = self._new({w[i + 1:]: Fraction(1)})
                out = out + c * (left * der[L] * right)
        return out

    def substitute(self, rules: dict) -> "NC":
        """Replace letters by elements (``rules[L]``), others kept."""
        out = self._new({})
        for w, c in self.terms.items():
            term = self._new({(): c})
            for L in w:
                term = term * (rules[L] if L in rules else self._new({(L,): Fraction(1)}))
            out = out + term
        return out

    def right_coefficient(self, letter: str) -> "NC":
        """Σ c_w · w' over the words w = w'·letter (the matrix multiplying a vector letter on the right)."""
        return self._new({w[:-1]: c for w, c in self.terms.items() if w and w[-1] == letter})

    def without(self, letters) -> "NC":
        """The terms that contain none of ``letters``."""
        s = set(letters)
        return self._new({w: c for w, c in self.terms.items() if not s.intersection(w)})

    def is_zero(self) -> bool:
        return not self.terms

    def __len__(self) -> int:
        return len(self.terms)

    def __repr__(self) -> str:
        if not self.terms:
            return "0"
        parts = []
        for w, c in sorted(self.terms.items()):
            word = "·".join(w) if w else "1"
            parts.append(f"{'+' if c > 0 else '-'} {abs(c) if abs(c) != 1 else ''}{word}")
        s = " ".join(parts)
        return s[2:] if s.startswith("+ ") else s
