"""Generated C of φ's derivatives: exact values, the content-keyed cache, the Python fallback."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy

from holoforce import cache as user_cache
from holoforce.constraints import codegen
from holoforce.constraints.codegen import DerivativeFunctions, derive

X, Y, T = (sympy.Symbol(s, real=True) for s in ("x", "y", "t"))
A, B = (sympy.Symbol(s, real=True) for s in ("a", "b"))
ROWS = [sympy.sin(X * Y) + A * T**2, sympy.sqrt(X**2 + B) * sympy.exp(-Y)]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(user_cache.CACHE_ENV, str(tmp_path))
    return tmp_path / "expr"


def _call(fns, z, dz, th):
    buf = fns.buffers()
    buf["z"][:], buf["dz"][:], buf["th"][: len(th)] = z, dz, th
    return fns.values(buf).copy(), fns.rates(buf).copy()


def _reference(z, dz, th, rows=ROWS):
    """φ, ∇φ and (∇²φ) ż by SymPy, evaluated exactly at the point (independent of codegen)."""
    subs = dict(zip((X, Y, T, A, B), (*z, *th), strict=True))
    zs = (X, Y, T)
    phi = [float(r.subs(subs)) for r in rows]
    grad = [[float(sympy.diff(r, v).subs(subs)) for v in zs] for r in rows]
    hdz = [
        [
            float(sum(sympy.diff(r, v, w).subs(subs) * dw for w, dw in zip(zs, dz, strict=True)))
            for v in zs
        ]
        for r in rows
    ]
    return np.array(phi), np.array(grad).ravel(), np.array(hdz).ravel()


def test_values_and_rates_are_the_exact_derivatives(cache):
    fns = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t1")
    assert fns.backend == "compiled" and fns.compiled_now
    z, dz, th = [0.3, -0.7, 1.1], [0.5, 2.0, 1.0], [0.4, 2.5]
    values, rates = _call(fns, z, dz, th)
    phi, grad, hdz = _reference(z, dz, th)
    np.testing.assert_allclose(values, np.concatenate([phi, grad]), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(rates, np.concatenate([phi, grad, hdz]), rtol=1e-13, atol=1e-15)


def test_small_powers_are_products_and_stay_exact(cache):
    """x², x⁻³, x^(3/2), x^(−1/2), x^(13/2), x^2.5 are printed without pow() (products and
    sqrt); x⁷ and x^y keep it; every value is still the exact derivative."""
    half = sympy.Rational(1, 2)
    rows = [
        X**-3 * Y**2 + (X**2 + B) ** (3 * half) - (Y**2 + A) ** -half,
        (X * Y + A) ** 4 * B ** (13 * half) + X**7 + (X**2 + 1) ** 2.5 + (Y**2 + 1) ** X,
    ]
    source = codegen.c_source(derive(rows, (X, Y, T), (A, B)), "p")
    exponents = re.findall(r"pow\([^,]+, ([^)]+)\)", source)
    assert exponents and set(exponents) == {"7", "hf_z0"}, exponents  # x⁷ and (y² + 1)^x
    fns = DerivativeFunctions(rows, (X, Y, T), (A, B), name="pw")
    z, dz, th = [0.8, -0.6, 0.2], [0.5, 2.0, 1.0], [0.4, 1.3]
    values, rates = _call(fns, z, dz, th)
    phi, grad, hdz = _reference(z, dz, th, rows)
    np.testing.assert_allclose(values, np.concatenate([phi, grad]), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(rates, np.concatenate([phi, grad, hdz]), rtol=1e-13, atol=1e-14)


def test_a_second_build_and_other_parameters_compile_nothing(cache):
    first = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t2")
    again = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t2")
    assert first.compiled_now and not again.compiled_now
    assert again.library == first.library
    assert again._derived is None  # loaded from the cache without differentiating
    z, dz = [0.1, 0.2, 0.3], [1.0, 1.0, 1.0]
    one = _call(again, z, dz, [0.4, 2.5])[0]
    two = _call(again, z, dz, [0.9, 2.5])[0]
    assert one[0] != two[0]  # θ is an input of the same library
    assert len(list(cache.glob("*.so"))) == 1


def test_a_tampered_library_is_rebuilt(cache):
    first = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t3")
    lib = first.library
    bad = lib.with_suffix(".bad")  # a new file (the loaded one stays mapped untouched)
    bad.write_bytes(lib.read_bytes() + b"\0")
    os.replace(bad, lib)
    again = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t3")
    assert again.compiled_now and again.library == lib


def test_concurrent_processes_build_one_valid_library(cache):
    script = (
        "import sympy\n"
        "from holoforce.constraints.codegen import DerivativeFunctions\n"
        "x, y = sympy.symbols('x y', real=True)\n"
        "f = DerivativeFunctions([sympy.cos(x) * y**3], (x, y), (), name='race')\n"
        "b = f.buffers(); b['z'][:] = [0.5, 2.0]\n"
        "print(f.backend, f.values(b)[0])\n"
    )
    env = {**os.environ, user_cache.CACHE_ENV: str(cache.parent)}
    procs = [
        subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
        for _ in range(3)
    ]
    outs = [p.communicate(timeout=120)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert all(o[0] == "compiled" and float(o[1]) == pytest.approx(np.cos(0.5) * 8) for o in outs)
    assert len(list(cache.glob("*.so"))) == 1 and not list(cache.glob(".*"))


def test_a_failing_compiler_falls_back_to_python_and_says_why(cache, monkeypatch):
    fake = Path(cache.parent) / "cc"
    fake.parent.mkdir(parents=True, exist_ok=True)
    fake.write_text("#!/bin/sh\necho 'broken compiler' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(codegen, "compiler", lambda: ([str(fake)], ""))
    fns = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t4")
    assert fns.backend == "python" and "broken compiler" in fns.reason
    assert fns.addresses() is None
    z, dz, th = [0.3, -0.7, 1.1], [0.5, 2.0, 1.0], [0.4, 2.5]
    phi, grad, hdz = _reference(z, dz, th)
    np.testing.assert_allclose(_call(fns, z, dz, th)[1], np.concatenate([phi, grad, hdz]),
                               rtol=1e-13, atol=1e-15)  # fmt: skip


def test_no_name_can_clash_in_the_generated_source():
    """Parameters named like C keywords or the temporaries never reach the C text."""
    odd = [sympy.Symbol(s, real=True) for s in ("double", "hf_w0", "out")]
    d = derive([odd[0] * X + odd[1] * odd[2] * X**2], (X,), odd)
    source = codegen.c_source(d, "hf_names")
    assert "double*" in source and " out[0]" in source
    for line in source.splitlines()[3:]:
        assert "double =" not in line and "const double out" not in line


def test_the_library_is_an_entry_of_the_users_cache(monkeypatch, tmp_path):
    """The library lives in holoforce.cache's "expr" folder, with its hash recorded beside it."""
    monkeypatch.setenv(user_cache.CACHE_ENV, str(tmp_path / "c"))
    fns = DerivativeFunctions(ROWS, (X, Y, T), (A, B), name="t5")
    assert fns.library.parent == tmp_path / "c" / "expr"
    record = fns.library.with_name(fns.library.name + user_cache.DIGEST_SUFFIX)
    assert record.read_text().strip() == user_cache.content_key(fns.library.read_bytes())
