"""The expression parser: the whitelist's grammar, and every refusal naming token and column."""

import math

import pytest
import sympy

from holoforce.constraints.expression_parser import (
    FUNCTIONS,
    RESERVED,
    ExpressionParser,
    scalar_symbol,
    vector_symbol,
)
from holoforce.exceptions import ConstraintDefinitionError

PARSER = ExpressionParser({"p": 3, "q": 6, "b": 3}, {"t", "r", "cx"}, "c.toml")


def _value(text, **values):
    expr = PARSER.parse(text, "phi[0]")
    subs = {vector_symbol("p", i): 0.1 * (i + 1) for i in range(3)}
    subs.update({vector_symbol("q", i): 0.05 * i for i in range(6)})
    subs.update({vector_symbol("b", i): -0.2 * i for i in range(3)})
    subs.update({scalar_symbol("t"): 0.7, scalar_symbol("r"): 0.25, scalar_symbol("cx"): 0.4})
    return float(expr.xreplace(subs))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("p[0] + 2*p[1] - p[2]/4", 0.1 + 0.4 - 0.075),
        ("-p[0]**2 + +r", -0.01 + 0.25),
        ("sqrt((p[0] - cx)**2 + b[1]**2) - r", math.hypot(0.1 - 0.4, -0.2) - 0.25),
        ("atan2(p[1], p[0]) + hypot(3, 4)", math.atan2(0.2, 0.1) + 5.0),
        ("sin(t) * cos(q[5]) + tanh(q[2]) + exp(-t) * log(2.5)",
         math.sin(0.7) * math.cos(0.25) + math.tanh(0.1) + math.exp(-0.7) * math.log(2.5)),
        ("abs(p[0] - cx) + min(p[0], p[1]) + max(t, 1)", 0.3 + 0.1 + 1.0),
        ("pi * 1e-3 + 2", math.pi * 1e-3 + 2),
        ("  p[2]  ", 0.3),
    ],
)  # fmt: skip
def test_accepted_expressions_mean_what_they_say(text, expected):
    assert _value(text) == pytest.approx(expected, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize(
    ("text", "token", "column"),
    [
        ("p[0] ^ 2", "^", 6),
        ("p[0] // 2", "//", 6),
        ("__import__('os')", "__import__", 1),
        ("p.real", "p.real", 1),
        ("p", "p", 1),
        ("r + zz", "zz", 5),
        ("p[3]", "3", 3),
        ("q[-1]", "-1", 3),
        ("q[r]", "r", 3),
        ("b[0.5]", "0.5", 3),
        ("x[0]", "x", 1),
        ("sin(p[0], 1)", "sin(p[0], 1)", 1),
        ("sin(x=1)", "x=1", 5),
        ("p[0] < 1", "p[0] < 1", 1),
        ("'a'", "'a'", 1),
        ("True", "True", 1),
        ("sin", "sin", 1),
        ("[p[0]]", "[p[0]]", 1),
        ("r if t else cx", "r if t else cx", 1),
        ("not r", "not r", 1),
        ("  t + eval(r)", "eval", 7),
    ],
)
def test_refusals_name_the_token_and_its_column(text, token, column):
    with pytest.raises(ConstraintDefinitionError) as info:
        PARSER.parse(text, "phi[1]")
    message = str(info.value)
    assert f"refused token {token!r} at column {column}" in message
    assert message.startswith("c.toml: key 'phi[1]'")


@pytest.mark.parametrize("text", ["", "   ", "(p[0]", "p[0] +", "1 +* 2"])
def test_syntax_errors_and_empty_rows(text):
    with pytest.raises(ConstraintDefinitionError, match="key 'phi\\[0\\]'"):
        PARSER.parse(text, "phi[0]")


def test_non_strings_are_refused():
    with pytest.raises(ConstraintDefinitionError, match="expected a string expression"):
        PARSER.parse(3.0, "phi[0]")


def test_a_vector_of_unknown_size_takes_any_index():
    parser = ExpressionParser({"p": 3, "q": None}, {"t"})
    assert parser.parse("q[40]", "phi[0]") == vector_symbol("q", 40)


def test_reserved_names_cover_the_symbols_functions_and_python_keywords():
    assert {"p", "q", "t", "pi", "lambda", "if"} <= RESERVED
    assert set(FUNCTIONS) <= RESERVED
    assert isinstance(PARSER.parse("t", "phi[0]"), sympy.Symbol)
