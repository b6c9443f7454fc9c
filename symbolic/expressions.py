"""Whitelist grammar for the expressions written in robot descriptions.

Descriptions may write kinematic relations and parameter formulas as text,
e.g. ``q2 - q1 + delta`` or ``h2*cos(delta)``.  Such text is *never* handed to
``eval`` or ``sympify``: it is tokenised and parsed here by a small
recursive-descent parser into an abstract syntax tree (AST) of tuples, and only
that AST is evaluated, by :func:`evaluate`, against an explicit table of
values and functions.

Grammar (``^`` is power and binds tighter than unary minus, right-assoc.)::

    expr   := term   (('+' | '-') term)*
    term   := unary  (('*' | '/') unary)*
    unary  := ('+' | '-') unary | power
    power  := atom ('^' unary)?
    atom   := NUMBER | NAME | NAME '(' expr (',' expr)* ')' | '(' expr ')'

NAME must be one of the names the caller declares (coordinates, constants,
parameters) or ``pi``; the only callable names are those in :data:`FUNCTIONS`.
Numbers are decimal literals (``0.3``, ``1e-3``) kept exactly as
:class:`fractions.Fraction`.
"""
from __future__ import annotations

import math
import re
from fractions import Fraction
from typing import Callable, Iterable, Mapping

#: function name -> number of arguments
FUNCTIONS: dict[str, int] = {
    "sin": 1, "cos": 1, "tan": 1, "sqrt": 1, "exp": 1, "log": 1,
    "asin": 1, "acos": 1, "atan": 1, "atan2": 2, "abs": 1,
}
BUILTIN_CONSTANTS = ("pi",)
MAX_LENGTH = 2000
MAX_DEPTH = 64          # parenthesis/unary/power nesting while parsing
MAX_TREE_DEPTH = 200    # depth of the finished tree (long flat sums), well below Python's recursion limit
MAX_DECIMAL_EXPONENT = 400   # 1e400 is beyond any float; 1e99999999 would cost minutes as an exact Fraction
MAX_INT_POWER = 64           # x^n with a literal integer n, kept exact
MAX_EXACT_BITS = 4096        # an exact (rational) intermediate larger than this is refused

_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z_0-9]*)|(?P<op>[-+*/^(),]))"
)


class ExpressionError(ValueError):
    """An expression that the whitelist grammar rejects."""


def _tokenize(text: str) -> list[tuple[str, str, int]]:
    tokens, pos = [], 0
    stripped = text.rstrip()
    while pos < len(stripped):
        m = _TOKEN.match(stripped, pos)
        if not m or m.end() == pos:
            raise ExpressionError(f"unexpected character {stripped[pos:].lstrip()[:1]!r} at column {pos + 1}")
        kind = m.lastgroup
        tokens.append((kind, m.group(kind), m.start(kind)))
        pos = m.end()
    return tokens


class _Parser:
    def __init__(self, text: str, names: frozenset[str]):
        self.tokens = _tokenize(text)
        self.i = 0
        self.names = names
        self.depth = 0

    def peek(self):
        return self.tokens[self.i] if self.i < len(self.tokens) else (None, None, -1)

    def take(self, value=None):
        tok = self.peek()
        if tok[0] is None:
            raise ExpressionError("unexpected end of expression")
        if value is not None and tok[1] != value:
            raise ExpressionError(f"expected {value!r} at column {tok[2] + 1}, found {tok[1]!r}")
        self.i += 1
        return tok

    def enter(self):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels")

    def expr(self):
        self.enter()
        node = self.term()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            node = ("add" if op == "+" else "sub", node, self.term())
        self.depth -= 1
        return node

    def term(self):
        node = self.unary()
        while self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            node = ("mul" if op == "*" else "div", node, self.unary())
        return node

    def unary(self):
        if self.peek()[1] in ("+", "-"):
            self.enter()
            op = self.take()[1]
            operand = self.unary()
            self.depth -= 1
            return ("neg", operand) if op == "-" else operand
        return self.power()

    def power(self):
        base = self.atom()
        if self.peek()[1] == "^":
            self.take()
            self.enter()
            exponent = self.unary()
            self.depth -= 1
            lit = exponent[1] if exponent[0] == "num" else (
                exponent[1][1] if exponent[0] == "neg" and exponent[1][0] == "num" else None)
            if lit is not None and lit.denominator == 1 and abs(lit) > MAX_INT_POWER:
                raise ExpressionError(f"integer exponent {lit} larger than {MAX_INT_POWER} in magnitude")
            return ("pow", base, exponent)
        return base

    def atom(self):
        kind, value, col = self.take()
        if kind == "num":
            mantissa, _, exp = value.lower().partition("e")
            if exp and abs(int(exp)) > MAX_DECIMAL_EXPONENT:
                raise ExpressionError(f"number {value!r} out of range (|exponent| > {MAX_DECIMAL_EXPONENT})")
            return ("num", Fraction(value))
        if kind == "name":
            if self.peek()[1] == "(":
                if value not in FUNCTIONS:
                    raise ExpressionError(f"unknown function {value!r} (allowed: {', '.join(sorted(FUNCTIONS))})")
                self.take("(")
                args = [self.expr()]
                while self.peek()[1] == ",":
                    self.take()
                    args.append(self.expr())
                self.take(")")
                if len(args) != FUNCTIONS[value]:
                    raise ExpressionError(f"{value}() takes {FUNCTIONS[value]} argument(s), got {len(args)}")
                return ("call", value, tuple(args))
            if value in FUNCTIONS:
                raise ExpressionError(f"function {value!r} used without arguments")
            if value not in self.names and value not in BUILTIN_CONSTANTS:
                raise ExpressionError(f"undeclared symbol {value!r}")
            return ("sym", value)
        if value == "(":
            node = self.expr()
            self.take(")")
            return node
        raise ExpressionError(f"unexpected {value!r} at column {col + 1}")


def parse(text: str | int | float, names: Iterable[str]) -> tuple:
    """Parse ``text`` into an AST using only the declared ``names``.

    Numbers (int/float from YAML) become ``("num", Fraction)`` directly.
    """
    if isinstance(text, bool):
        raise ExpressionError("expected a number or an expression, got a boolean")
    if isinstance(text, (int, float)):
        if isinstance(text, float) and not math.isfinite(text):
            raise ExpressionError(f"not a finite number ({text})")
        return ("num", Fraction(repr(text)) if isinstance(text, float) else Fraction(text))
    if not isinstance(text, str):
        raise ExpressionError(f"expected a number or an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    if not text.strip():
        raise ExpressionError("empty expression")
    p = _Parser(text, frozenset(names))
    node = p.expr()
    if p.peek()[0] is not None:
        raise ExpressionError(f"unexpected {p.peek()[1]!r} at column {p.peek()[2] + 1}")
    if tree_depth(node) > MAX_TREE_DEPTH:
        raise ExpressionError(f"expression tree deeper than {MAX_TREE_DEPTH} (split long sums into constants)")
    return node


def tree_depth(node: tuple) -> int:
    """Depth of an AST, computed without recursion."""
    best, stack = 0, [(node, 1)]
    while stack:
        nd, d = stack.pop()
        best = max(best, d)
        kind = nd[0]
        if kind == "call":
            stack.extend((a, d + 1) for a in nd[2])
        elif kind not in ("num", "sym"):
            stack.extend((a, d + 1) for a in nd[1:])
    return best


def symbols_of(node: tuple) -> set[str]:
    """Names (other than functions) that an AST refers to."""
    kind = node[0]
    if kind == "sym":
        return {node[1]}
    if kind == "num":
        return set()
    if kind == "call":
        return set().union(*(symbols_of(a) for a in node[2]))
    return set().union(*(symbols_of(a) for a in node[1:]))


def evaluate(node: tuple, env: Mapping[str, object], funcs: Mapping[str, Callable], number: Callable = float):
    """Evaluate an AST with values from ``env`` and functions from ``funcs``.

    ``number`` converts literal Fractions (``float`` for numeric/CasADi
    back-ends, ``sympy.Rational`` for exact ones).  Integer powers are kept as
    integers so that back-ends can expand them exactly.
    """
    kind = node[0]
    if kind == "num":
        return number(node[1])
    if kind == "sym":
        return env[node[1]]
    if kind == "neg":
        return -evaluate(node[1], env, funcs, number)
    if kind == "call":
        return funcs[node[1]](*(evaluate(a, env, funcs, number) for a in node[2]))
    a = evaluate(node[1], env, funcs, number)
    if kind == "pow" and node[2][0] == "num" and node[2][1].denominator == 1:
        return a ** _checked_power(a, int(node[2][1]))
    b = evaluate(node[2], env, funcs, number)
    if kind == "add":
        return a + b
    if kind == "sub":
        return a - b
    if kind == "mul":
        return a * b
    if kind == "div":
        return a / b
    if kind == "pow":
        try:
            whole = float(b) == int(float(b))
        except (TypeError, ValueError, OverflowError):
            whole = False
        if whole:                 # a computed whole exponent: the same limits as a literal one
            _checked_power(a, int(float(b)))
        return a ** b
    raise ExpressionError(f"unknown node {kind!r}")  # pragma: no cover - parser never builds one


def _checked_power(base, n: int) -> int:
    """``n`` if ``base ** n`` is allowed: |n| ≤ MAX_INT_POWER and, for an exact base, a result
    within MAX_EXACT_BITS."""
    if abs(n) > MAX_INT_POWER:
        raise ExpressionError(f"integer exponent {n} larger than {MAX_INT_POWER} in magnitude")
    _check_size(base, abs(n))
    return n


def _check_size(x, power: int = 1) -> None:
    """Refuse exact rationals (Fraction or sympy Rational) whose numerator or denominator would
    exceed MAX_EXACT_BITS (after raising to ``power``): nested integer powers of exact numbers
    otherwise grow without bound and stall validation."""
    try:
        num, den = int(x.numerator), int(x.denominator)
    except (AttributeError, TypeError, ValueError):
        try:                              # sympy Rational: p, q; symbols and floats have neither
            num, den = int(x.p), int(x.q)
        except (AttributeError, TypeError, ValueError):
            return
    if max(num.bit_length(), den.bit_length()) * max(power, 1) > MAX_EXACT_BITS:
        raise ExpressionError("number too large for exact evaluation")


def to_text(node: tuple) -> str:
    """Fully parenthesised text of an AST (for messages and reports)."""
    kind = node[0]
    if kind == "num":
        return str(node[1]) if node[1].denominator == 1 else str(float(node[1]))
    if kind == "sym":
        return node[1]
    if kind == "neg":
        return f"-({to_text(node[1])})"
    if kind == "call":
        return f"{node[1]}({', '.join(to_text(a) for a in node[2])})"
    sym = {"add": "+", "sub": "-", "mul": "*", "div": "/", "pow": "^"}[kind]
    return f"({to_text(node[1])} {sym} {to_text(node[2])})"
