"""The partition q = (q1, q2): indices, E1, E2, and the automatic choice by pivoted QR."""

import numpy as np
import pytest

from holoforce.constraints import Partition, choose_partition
from holoforce.exceptions import ConstraintDefinitionError


def test_from_q2_and_the_selection_matrices():
    part = Partition.from_q2([4, 1], 6)
    assert part.q2.tolist() == [4, 1]
    assert part.q1.tolist() == [0, 2, 3, 5]
    assert part.n == 6
    q = np.arange(6.0) * 10
    np.testing.assert_array_equal(part.E1.T @ q, q[part.q1])
    np.testing.assert_array_equal(part.E2.T @ q, q[part.q2])
    np.testing.assert_array_equal(part.E1 @ q[part.q1] + part.E2 @ q[part.q2], q)
    np.testing.assert_array_equal(part.join(q[part.q1], q[part.q2]), q)
    np.testing.assert_array_equal(
        np.hstack([part.E1, part.E2]).T @ np.hstack([part.E1, part.E2]), np.eye(6)
    )
    assert part.single_q2 is None
    assert Partition.from_q2([3], 6).single_q2 == 3


def test_shared_arrays_are_read_only():
    part = Partition.from_q2([2], 4)
    with pytest.raises(ValueError):
        part.E1[0, 0] = 5.0
    with pytest.raises(ValueError):
        part.q2[0] = 0


def test_equality_and_hash():
    a, b = Partition.from_q2([1, 3], 5), Partition.from_q2(np.array([1, 3]), 5)
    assert a == b and hash(a) == hash(b)
    assert a != Partition.from_q2([3, 1], 5)  # the order of q2 is the order of λ's rows


@pytest.mark.parametrize("q2, n", [([1, 1], 4), ([4], 4), ([-1], 4)])
def test_bad_indices(q2, n):
    with pytest.raises(ConstraintDefinitionError, match="distinct and within"):
        Partition.from_q2(q2, n)


def test_inconsistent_direct_construction():
    with pytest.raises(ConstraintDefinitionError, match="split"):
        Partition(np.array([0, 1]), np.array([1]))


def test_choose_partition_takes_the_best_conditioned_columns():
    A = np.array([[0.0, 1e-3, 2.0, 0.1], [0.0, 0.0, 2.0, 1.0]])
    part = choose_partition(A)
    # columns 2 and 3 span R² well; 0 is zero and 1 is tiny
    assert sorted(part.q2.tolist()) == [2, 3]
    assert choose_partition(A, exclude=[3]).q2.tolist() == [1, 2]
    A1 = np.array([[0.1, -3.0, 0.5]])
    assert choose_partition(A1).q2.tolist() == [1]


def test_choose_partition_rejects_bad_matrices():
    with pytest.raises(ConstraintDefinitionError):
        choose_partition(np.ones((2, 2)))
    with pytest.raises(ConstraintDefinitionError):
        choose_partition(np.array([[np.nan, 1.0, 2.0]]))
