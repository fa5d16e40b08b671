"""φ's derivatives generated as C, compiled once, cached by content, called through ctypes.

For rows φᵢ(z, θ) of symbolic expressions in the inputs z ∈ R^N (frame positions, joint
coordinates, time) and the parameters θ, SymPy derives, exactly,

    gᵢ = ∂φᵢ/∂z  (1×N),        hᵢ = (∂²φᵢ/∂z²) ż  (1×N, the Hessian along a rate ż),

and prints two C functions (common subexpressions shared, rfc/0019-expression-kind.md)::

    void <name>_values(const double* z, const double* th, double* out)   // out = [φ, g]
    void <name>_rates(const double* z, const double* dz, const double* th, double* out)
                                                                          // out = [φ, g, h]

(g and h row-major, m×N). They are compiled with the C compiler of the core's toolchain
(``gcc -O2 -shared -fPIC -ffp-contract=off``) into a library in the user's cache
(:mod:`holoforce.cache`, kind ``"expr"``), named by the SHA-256 of the rows and the compiler
command, written atomically (concurrent sweeps compile at most once each and never read a
half-written library), with the library's own hash beside it, checked at every load. θ is an
input: another value of a parameter (``--set``, a sweep, the true constraint) reuses the same
library.

Both paths evaluate these same functions: the Python path through ctypes (no SymPy in the
loop), the compiled core through their addresses (plain C function pointers). Without a C
compiler :class:`DerivativeFunctions` falls back to the same expressions lambdified by SymPy
(``backend = "python"``) and says why in ``reason``.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sysconfig
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from .. import cache as user_cache
from ..exceptions import CacheError, ConstraintDefinitionError

#: Bumped when the generated code changes (part of every cache key).
CODEGEN_VERSION = "2"

#: Integer powers xᵏ with 2 ≤ |k| ≤ this (and x^(k/2)) are printed as products (_Printer).
MAX_PRODUCT_POWER = 6

#: The compiler flags (those of the core: no FMA contraction, so both paths round alike).
CFLAGS = ("-O2", "-shared", "-fPIC", "-ffp-contract=off", "-std=c99")


@cache
def compiler() -> tuple[list[str] | None, str]:
    """(the C compiler command, "") or (None, why there is none).

    ``$CC``, else the compiler Python was built with, else ``cc`` or ``gcc`` on the path.
    """
    candidates = [os.environ.get("CC"), (sysconfig.get_config_var("CC") or "").split()[:1]]
    names = [c if isinstance(c, str) else (c[0] if c else None) for c in candidates]
    for name in [*names, "cc", "gcc"]:
        if name and shutil.which(name):
            return [shutil.which(name)], ""
    return None, "no C compiler found (set CC, or install gcc): φ's derivatives run as Python"


@cache
def _compiler_identity(command: tuple[str, ...]) -> str:
    try:
        out = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else command[0]
    except (OSError, subprocess.SubprocessError):
        return command[0]


@dataclass(frozen=True)
class Derivatives:
    """φ and its exact derivatives as SymPy expressions (the source of the generated code).

    Attributes:
        phi: the m rows φᵢ(z, θ).
        z: the N input symbols, in order.
        dz: the N rate symbols ż.
        theta: the parameter symbols θ.
        grad: gᵢₖ = ∂φᵢ/∂zₖ (m×N, nested lists).
        hess_dz: hᵢₖ = Σⱼ ∂²φᵢ/∂zₖ∂zⱼ żⱼ (m×N).
    """

    phi: tuple
    z: tuple
    dz: tuple
    theta: tuple
    grad: tuple = field(repr=False)
    hess_dz: tuple = field(repr=False)

    @property
    def m(self) -> int:
        return len(self.phi)

    @property
    def size(self) -> int:
        return len(self.z)


def derive(phi: Sequence, z: Sequence, theta: Sequence) -> Derivatives:
    """The exact gradient and Hessian-along-ż of each row (SymPy differentiation)."""
    z, theta = tuple(z), tuple(theta)
    dz = tuple(sympy.Symbol(f"dz_{k}", real=True) for k in range(len(z)))
    grad, hess = [], []
    for row in phi:
        free = row.free_symbols
        g = [sympy.diff(row, zk) if zk in free else sympy.Integer(0) for zk in z]
        h = []
        for gk in g:
            used = gk.free_symbols
            h.append(
                sympy.Add(
                    *(sympy.diff(gk, zj) * dzj for zj, dzj in zip(z, dz, strict=True) if zj in used)
                )
            )
        grad.append(tuple(g))
        hess.append(tuple(h))
    return Derivatives(tuple(phi), z, dz, theta, tuple(grad), tuple(hess))


class _Printer(C99CodePrinter):
    """C99 with the symbols as local doubles (their names are C identifiers already).

    Small integer and half-integer powers become products: x² → (x*x), x⁻² → (1.0/(x*x)),
    x^(3/2) → (x*sqrt(x)). Without -ffast-math gcc keeps a pow() call for every exponent but
    2 and −1, and one pow() costs about as much as the rest of a short row's derivatives.
    """

    def _print_Pow(self, expr):
        e = expr.exp
        twice = 2 * e  # k = |2e| factors of √x: ⌊k/2⌋ of x and, k odd, one sqrt(x)
        exact = twice.is_Integer or (twice.is_Float and float(twice).is_integer())  # 1.5: 3/2
        k = abs(int(twice)) if exact else 0
        if not 1 <= k <= 2 * MAX_PRODUCT_POWER + 1 or e in (-1, sympy.S.Half):
            return super()._print_Pow(expr)  # x⁻¹ → 1.0/x, √x → sqrt(x), else pow()
        base = self.parenthesize(expr.base, precedence(expr))
        factors = [base] * (k // 2) + ([f"sqrt({self._print(expr.base)})"] if k % 2 else [])
        product = "*".join(factors)
        return f"({product})" if e > 0 else f"(1.0/({product}))"


def c_source(d: Derivatives, name: str) -> str:
    """The C source of ``<name>_values`` and ``<name>_rates`` (module docstring)."""
    values = [*d.phi, *(g for row in d.grad for g in row)]
    rates = [*values, *(h for row in d.hess_dz for h in row)]
    head = ["/* generated by holoforce.constraints.codegen: do not edit */", "#include <math.h>"]
    body_v = _function(
        f"{name}_values", "const double* z, const double* th", values, d, rates=False
    )
    body_r = _function(
        f"{name}_rates", "const double* z, const double* dz, const double* th", rates, d, True
    )
    return "\n".join([*head, "", body_v, "", body_r, ""])


def _function(fname: str, args: str, outputs: list, d: Derivatives, rates: bool) -> str:
    """One C function; every input gets a C name of its own (a parameter's name never reaches
    the C source, so no name can clash with C's or with the temporaries)."""
    inputs = [("z", d.z), ("dz", d.dz if rates else ()), ("th", d.theta)]
    local = {}
    for array, syms in inputs:
        for k, s in enumerate(syms):
            local[s] = sympy.Symbol(f"hf_{array}{k}", real=True)
    outputs = [sympy.sympify(e).xreplace(local) for e in outputs]
    temps, reduced = sympy.cse(outputs, symbols=sympy.numbered_symbols("hf_w"), order="none")
    used = set().union(*(e.free_symbols for e in reduced), *(e.free_symbols for _, e in temps))
    printer = _Printer()
    lines = [f"void {fname}({args}, double* out) {{"]
    for array, syms in inputs:
        for k, s in enumerate(syms):
            if local[s] in used:
                lines.append(f"  const double {local[s]} = {array}[{k}];")
    for sym, expr in temps:
        lines.append(f"  const double {sym} = {printer.doprint(expr)};")
    for k, expr in enumerate(reduced):
        lines.append(f"  out[{k}] = {printer.doprint(expr)};")
    lines.append("}")
    return "\n".join(lines)


class DerivativeFunctions:
    """φ, g and h (module docstring) of one set of rows, compiled or lambdified.

    Each :class:`~holoforce.constraints.expression.ExpressionConstraint` holds its own buffers
    (:meth:`buffers`); the library is shared by every constraint with the same rows (the
    nominal and the true one, every case of a sweep): a library in the cache is loaded without
    deriving anything.

    Attributes:
        m: the number of rows; size: N, the number of inputs z; n_theta: the parameters.
        backend: ``"compiled"`` (a C library through ctypes) or ``"python"`` (lambdified).
        reason: why the backend is Python ("" when compiled).
        library: the compiled library's path (``None`` for Python).
        compiled_now: whether this call compiled it (False: it came from the cache).
    """

    def __init__(self, phi: Sequence, z: Sequence, theta: Sequence, name: str = "phi") -> None:
        self.m, self.size, self.n_theta = len(phi), len(z), len(theta)
        self.name = _c_name(name)
        self.library: Path | None = None
        self.compiled_now = False
        self._lib = None
        self._rows = (tuple(phi), tuple(z), tuple(theta))
        self._derived: Derivatives | None = None
        command, self.reason = compiler()
        if command is not None:
            try:
                self._load(tuple(command))
            except _CompileError as exc:
                self.reason = str(exc)
        self.backend = "python" if self._lib is None else "compiled"
        if self._lib is None:
            self._py_values, self._py_rates = _lambdified(self.derivatives)

    @property
    def derivatives(self) -> Derivatives:
        """The SymPy derivatives (derived on first use: a cached library needs none)."""
        if self._derived is None:
            try:
                self._derived = derive(*self._rows)
            except (TypeError, ValueError) as exc:
                raise ConstraintDefinitionError(
                    f"{self.name}: cannot differentiate φ: {exc}"
                ) from None
        return self._derived

    # --- the compiled library ----------------------------------------------------------------

    def _key(self, command: tuple[str, ...]) -> str:
        """SHA-256 of what the library is made of: the rows, the layout, the compiler."""
        phi, z, theta = self._rows
        text = "\n".join(
            [
                CODEGEN_VERSION,
                " ".join(CFLAGS),
                _compiler_identity(command),
                self.name,
                *(sympy.srepr(e) for e in phi),
                " ".join(map(str, z)),
                " ".join(map(str, theta)),
            ]
        )
        return user_cache.content_key(text.encode())[:32]

    def _load(self, command: tuple[str, ...]) -> None:
        try:
            lib = user_cache.path_for("expr", f"{self.name}-{self._key(command)}", ".so")
            if user_cache.verified(lib) is None:
                user_cache.write(lib, _compiled(c_source(self.derivatives, self.name), command))
                self.compiled_now = True
        except CacheError as exc:
            raise _CompileError(str(exc)) from None
        self.library = lib
        try:
            handle = ctypes.CDLL(str(lib))
        except OSError as exc:
            raise _CompileError(f"cannot load {lib}: {exc}") from None
        self._values_fn = getattr(handle, f"{self.name}_values")
        self._rates_fn = getattr(handle, f"{self.name}_rates")
        for fn, count in ((self._values_fn, 3), (self._rates_fn, 4)):
            fn.argtypes = [ctypes.c_void_p] * count
            fn.restype = None
        self._lib = handle

    # --- calls -------------------------------------------------------------------------------

    def buffers(self) -> dict[str, np.ndarray]:
        """Fresh input and output arrays of this constraint (z, dz, th, out_values, out_rates)."""
        m, N = self.m, self.size
        return {
            "z": np.zeros(N),
            "dz": np.zeros(N),
            "th": np.zeros(max(self.n_theta, 1)),
            "out_values": np.zeros(m + m * N),
            "out_rates": np.zeros(m + 2 * m * N),
        }

    def values(self, buf: dict[str, np.ndarray]) -> np.ndarray:
        """[φ, g] of ``buf["z"]``, ``buf["th"]`` into ``buf["out_values"]`` (returned)."""
        out = buf["out_values"]
        if self._lib is not None:
            self._values_fn(buf["z"].ctypes.data, buf["th"].ctypes.data, out.ctypes.data)
        else:
            out[:] = self._py_values(*buf["z"], *buf["th"][: self.n_theta])
        return out

    def rates(self, buf: dict[str, np.ndarray]) -> np.ndarray:
        """[φ, g, h] of ``buf["z"]``, ``buf["dz"]``, ``buf["th"]`` into ``buf["out_rates"]``."""
        out = buf["out_rates"]
        if self._lib is not None:
            self._rates_fn(
                buf["z"].ctypes.data, buf["dz"].ctypes.data, buf["th"].ctypes.data,
                out.ctypes.data,
            )  # fmt: skip
        else:
            out[:] = self._py_rates(*buf["z"], *buf["dz"], *buf["th"][: self.n_theta])
        return out

    def addresses(self) -> tuple[int, int] | None:
        """The C addresses of ``_values`` and ``_rates`` (``None`` on the Python backend)."""
        if self._lib is None:
            return None
        as_int = ctypes.cast
        return (
            as_int(self._values_fn, ctypes.c_void_p).value,
            as_int(self._rates_fn, ctypes.c_void_p).value,
        )


class _CompileError(Exception):
    pass


def _lambdified(d: Derivatives):
    """The same rows as Python (``math``) functions, for a machine without a C compiler."""
    values = [*d.phi, *(g for row in d.grad for g in row)]
    rates = [*values, *(h for row in d.hess_dz for h in row)]
    args_v = [*d.z, *d.theta]
    args_r = [*d.z, *d.dz, *d.theta]
    dummies = {s: sympy.Dummy(real=True) for s in args_r}  # no name can clash with Python's
    sub = [e.xreplace(dummies) for e in rates]
    f_v = sympy.lambdify([dummies[s] for s in args_v], sub[: len(values)], "math", cse=True)
    f_r = sympy.lambdify([dummies[s] for s in args_r], sub, "math", cse=True)
    return f_v, f_r


def _compiled(source: str, command: tuple[str, ...]) -> bytes:
    """The shared library of C ``source`` (built in a private temporary folder)."""
    with tempfile.TemporaryDirectory(prefix="holoforce-expr-") as tmp:
        src, lib = Path(tmp) / "phi.c", Path(tmp) / "phi.so"
        src.write_text(source, encoding="utf-8")
        result = subprocess.run(
            [*command, *CFLAGS, "-o", str(lib), str(src), "-lm"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        if result.returncode != 0:
            raise _CompileError(
                f"the C compiler failed on φ's code: {result.stderr.strip()[:2000]}"
            )
        return lib.read_bytes()


def _c_name(name: str) -> str:
    clean = "".join(ch if ch.isalnum() else "_" for ch in name) or "phi"
    return f"hf_{clean}"
