"""Surface motion: closed-form evaluation of sinusoids, constants and sums, memoised per t."""

import numpy as np
import pytest

from holoforce.constraints.motion import Motion
from holoforce.exceptions import ConstraintDefinitionError
from holoforce.signals import Constant, FunctionSignal, Polynomial, Sinusoid


@pytest.mark.parametrize(
    "signal, size",
    [
        (Sinusoid(0.1, 0.01, 3.0, 0.2), 1),
        (Sinusoid([0.0, 0.1, 0.2], [0.01, 0.02, 0.03], [1.0, 2.0, 3.0]), 3),
        (Constant([0.5]) + Sinusoid(0.0, 0.2, 1.5), 1),
        (Polynomial([[0.0], [1.0], [0.5]]), 1),
        (FunctionSignal(lambda t: [np.cos(t), t, 1.0]), 3),
    ],
)
def test_motion_equals_the_signal(signal, size):
    motion = Motion(signal, size)
    for t in (0.0, 0.37, 2.5):
        x, dx, ddx = motion(t)
        np.testing.assert_allclose(np.atleast_1d(x), signal.value(t), atol=1e-14)
        np.testing.assert_allclose(np.atleast_1d(dx), signal.first(t), atol=1e-6)
        np.testing.assert_allclose(np.atleast_1d(ddx), signal.second(t), atol=1e-4)
        if size == 1:
            assert isinstance(x, float)


def test_spec_tables_and_zero():
    m = Motion({"kind": "sinusoid", "amplitude": 0.01, "omega": 3.0}, 1)
    assert m(np.pi / 6)[0] == pytest.approx(0.01)
    assert Motion(0.0, 3).is_zero and not m.is_zero
    assert (m + Motion(0.5, 1))(0.0)[0] == pytest.approx(0.5)


def test_the_last_instant_is_remembered():
    calls = []

    def fn(t):
        calls.append(t)
        return [t]

    m = Motion(FunctionSignal(fn, first=lambda t: [1.0], second=lambda t: [0.0]), 1)
    before = len(calls)
    m(1.0), m(1.0), m(1.0)
    assert len(calls) - before == 1


def test_bad_specs():
    with pytest.raises(ConstraintDefinitionError, match="size"):
        Motion(Sinusoid(0.0, [0.1, 0.2], 1.0), 3)
    with pytest.raises(ConstraintDefinitionError, match="kind"):
        Motion({"kind": "square"}, 1)
