"""φ written as text, parsed into a SymPy expression without evaluating anything.

A constraint row is one line such as ``"sqrt((p[0] - cx)**2 + (p[1] - cy)**2) - r"``. It is
parsed by :func:`ast.parse` (mode ``"eval"``: a syntax tree, nothing runs) and every node is
checked against a whitelist:

* numbers (int or float literals) and the constant ``pi``;
* scalar symbols: the time ``t`` and the named parameters;
* vector symbols indexed by a non-negative integer literal: ``p[0]`` (the contact frame's
  position), ``q[3]`` (a joint coordinate), ``b[2]`` (another named frame's position);
* ``+ - * / **``, unary ``-`` and ``+``, parentheses;
* calls of the functions of :data:`FUNCTIONS` with their number of arguments.

Anything else (an attribute, a string, a comparison, ``^``, an unknown name, a keyword argument,
an index out of range) raises :class:`~holoforce.exceptions.ConstraintDefinitionError` naming
the row, the token and its column (1-based).
"""

from __future__ import annotations

import ast
import keyword
from collections.abc import Mapping

import sympy

from ..exceptions import ConstraintDefinitionError

#: The functions an expression may call: name → (SymPy function, number of arguments).
FUNCTIONS: dict[str, tuple[object, int]] = {
    "sin": (sympy.sin, 1),
    "cos": (sympy.cos, 1),
    "tan": (sympy.tan, 1),
    "asin": (sympy.asin, 1),
    "acos": (sympy.acos, 1),
    "atan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2),
    "sinh": (sympy.sinh, 1),
    "cosh": (sympy.cosh, 1),
    "tanh": (sympy.tanh, 1),
    "exp": (sympy.exp, 1),
    "log": (sympy.log, 1),
    "sqrt": (sympy.sqrt, 1),
    "abs": (sympy.Abs, 1),
    "min": (sympy.Min, 2),
    "max": (sympy.Max, 2),
    "hypot": (lambda a, b: sympy.sqrt(a**2 + b**2), 2),
}

#: Named constants.
CONSTANTS = {"pi": sympy.pi}

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}
_HINTS = {ast.BitXor: " (use ** for a power)", ast.FloorDiv: " (use /)", ast.Mod: ""}

#: Names an expression reserves (no parameter or frame may take them).
RESERVED = frozenset({"p", "q", "t", *FUNCTIONS, *CONSTANTS, *keyword.kwlist})


def vector_symbol(name: str, index: int) -> sympy.Symbol:
    """The real symbol of ``name[index]`` (named ``name_index``)."""
    return sympy.Symbol(f"{name}_{index}", real=True)


def scalar_symbol(name: str) -> sympy.Symbol:
    """The real symbol of a scalar (``t`` or a parameter)."""
    return sympy.Symbol(name, real=True)


class ExpressionParser:
    """Parses rows of φ over a fixed set of symbols.

    Args:
        vectors: vector symbol → its size (``None``: any index is accepted, for a check without
            a robot), e.g. ``{"p": 3, "q": 7, "b": 3}``.
        scalars: the scalar symbols (``t`` and the parameter names).
        source: the file named in messages.
    """

    def __init__(self, vectors: Mapping[str, int | None], scalars, source: str = "<dict>") -> None:
        self.vectors = dict(vectors)
        self.scalars = set(scalars)
        self.source = source

    def parse(self, text: str, key: str) -> sympy.Expr:
        """The SymPy expression of ``text`` (the scenario key ``key`` names it in messages)."""
        self._text, self._key = text, key
        if not isinstance(text, str):
            self._fail(f"expected a string expression, got {text!r}")
        if not text.strip():
            self._fail("expected an expression, got an empty string")
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as exc:
            col = (exc.offset or 1) + len(text) - len(text.lstrip())
            self._fail(f"invalid syntax at column {col}: {exc.msg}")
        self._shift = len(text) - len(text.lstrip())
        expr = self._node(tree.body)
        if not isinstance(expr, sympy.Expr):
            self._fail(f"expected a scalar expression, got {text!r}")
        return expr

    # --- nodes -----------------------------------------------------------------------------

    def _node(self, node: ast.AST):
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool) or not isinstance(value, int | float):
                self._refuse(node, "a number")
            return sympy.Integer(value) if isinstance(value, int) else sympy.Float(value, 17)
        if isinstance(node, ast.Name):
            return self._name(node)
        if isinstance(node, ast.BinOp):
            op = _BINARY.get(type(node.op))
            if op is None:
                hint = _HINTS.get(type(node.op), "")
                token, col = self._op(node)
                self._refuse(node, f"one of + - * / **{hint}", token=token, col=col)
            return op(self._node(node.left), self._node(node.right))
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self._node(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self._node(node.operand)
            self._refuse(node, "unary - or +")
        if isinstance(node, ast.Subscript):
            return self._subscript(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        return self._refuse(node, "a number, a symbol, + - * / **, an index or a function call")

    def _name(self, node: ast.Name):
        name = node.id
        if name in self.scalars:
            return scalar_symbol(name)
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in self.vectors:
            size = self.vectors[name]
            what = f"a {size}-vector" if size is not None else "a vector"
            self._refuse(node, f"an indexed symbol: {name} is {what}, write {name}[0]")
        if name in FUNCTIONS:
            self._refuse(node, f"a call: {name} is a function, write {name}(...)")
        known = sorted(self.scalars) + [f"{v}[i]" for v in self.vectors] + sorted(CONSTANTS)
        return self._refuse(node, f"a known symbol ({', '.join(known)})")

    def _subscript(self, node: ast.Subscript):
        base = node.value
        if not isinstance(base, ast.Name) or base.id not in self.vectors:
            vectors = ", ".join(self.vectors)
            return self._refuse(base, f"an indexed vector symbol ({vectors})")
        index = node.slice
        if not (
            isinstance(index, ast.Constant)
            and isinstance(index.value, int)
            and not isinstance(index.value, bool)
            and index.value >= 0
        ):
            return self._refuse(index, "a non-negative integer index (a literal)")
        size = self.vectors[base.id]
        if size is not None and index.value >= size:
            return self._refuse(index, f"an index of {base.id} below its size {size}")
        return vector_symbol(base.id, index.value)

    def _call(self, node: ast.Call):
        func = node.func
        if not isinstance(func, ast.Name) or func.id not in FUNCTIONS:
            names = ", ".join(FUNCTIONS)
            return self._refuse(func, f"a function of the whitelist ({names})")
        if node.keywords:
            return self._refuse(node.keywords[0], "positional arguments (no keywords)")
        fn, count = FUNCTIONS[func.id]
        if len(node.args) != count:
            plural = "s" if count > 1 else ""
            return self._refuse(node, f"{func.id}() with {count} argument{plural}")
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                self._refuse(arg, "plain arguments (no *)")
        return fn(*(self._node(a) for a in node.args))

    # --- messages --------------------------------------------------------------------------

    def _op(self, node: ast.BinOp) -> tuple[str, int]:
        """The operator's text and its column (0-based, in the stripped text)."""
        left_end = node.left.end_col_offset or 0
        between = self._text.strip()[left_end : node.right.col_offset]
        token = between.strip().strip("()").strip() or type(node.op).__name__
        return token, left_end + max(between.find(token), 0)

    def _refuse(
        self, node: ast.AST, expected: str, token: str | None = None, col: int | None = None
    ):
        col = (getattr(node, "col_offset", 0) if col is None else col) + self._shift + 1
        if token is None:
            token = ast.get_source_segment(self._text.strip(), node) or type(node).__name__
        self._fail(f"refused token {token!r} at column {col}: expected {expected}")

    def _fail(self, message: str):
        raise ConstraintDefinitionError(
            f"{self.source}: key {self._key!r}: {message} (in {self._text!r})"
        )
