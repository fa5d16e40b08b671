"""The partition q = (q1, q2) of the joints into independent and dependent ones."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from ..exceptions import ConstraintDefinitionError


@dataclass(frozen=True)
class Partition:
    """Indices of q1 (n − m independent joints) and q2 (m dependent joints).

    Users keep their own joint order: q1 = q[partition.q1], q2 = q[partition.q2]; the
    paper's E1, E2 are the columns of the identity selected by them
    (docs/theory.md#constrained-dynamics).
    """

    q1: np.ndarray
    q2: np.ndarray

    @classmethod
    def from_q2(cls, q2, n: int) -> Partition:
        """Partition with the given dependent joints, the others independent (sorted)."""
        q2 = np.asarray(q2, dtype=int).ravel()
        if len(set(q2.tolist())) != len(q2) or np.any(q2 < 0) or np.any(q2 >= n):
            raise ConstraintDefinitionError(
                f"q2 indices must be distinct and within 0..{n - 1}, got {q2.tolist()}"
            )
        q1 = np.array([i for i in range(n) if i not in set(q2.tolist())], dtype=int)
        return cls(q1=q1, q2=q2)

    def __post_init__(self) -> None:
        q1 = np.asarray(self.q1, dtype=int).ravel()
        q2 = np.asarray(self.q2, dtype=int).ravel()
        n = len(q1) + len(q2)
        if sorted(q1.tolist() + q2.tolist()) != list(range(n)):
            raise ConstraintDefinitionError(
                f"a partition must split 0..n-1 into q1 and q2, got q1 = {q1.tolist()}, "
                f"q2 = {q2.tolist()}"
            )
        q1.flags.writeable = False
        q2.flags.writeable = False
        object.__setattr__(self, "q1", q1)
        object.__setattr__(self, "q2", q2)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Partition):
            return NotImplemented
        return self.q1.tolist() == other.q1.tolist() and self.q2.tolist() == other.q2.tolist()

    def __hash__(self) -> int:
        return hash((tuple(self.q1.tolist()), tuple(self.q2.tolist())))

    @property
    def n(self) -> int:
        return len(self.q1) + len(self.q2)

    @cached_property
    def E1(self) -> np.ndarray:
        """E1 ∈ Rⁿˣ⁽ⁿ⁻ᵐ⁾: q = E1 q1 + E2 q2 (user joint order). Read-only (shared)."""
        return self._selection(self.q1)

    @cached_property
    def E2(self) -> np.ndarray:
        """E2 ∈ Rⁿˣᵐ. Read-only (shared)."""
        return self._selection(self.q2)

    def _selection(self, joints: np.ndarray) -> np.ndarray:
        """The n×k matrix whose column i is the unit vector of joint ``joints[i]`` (read-only)."""
        E = np.zeros((self.n, len(joints)))
        E[joints, np.arange(len(joints))] = 1.0
        E.flags.writeable = False
        return E

    @cached_property
    def J_template(self) -> np.ndarray:
        """E1 as the starting point of J = E1 − E2 A2⁻¹A1 (read-only: copy it)."""
        return self.E1

    @cached_property
    def single_q2(self) -> int | None:
        """The index of q2 when m = 1 (scalar fast paths), else ``None``."""
        return int(self.q2[0]) if len(self.q2) == 1 else None

    def names(self, joint_names) -> tuple[list[str], list[str]]:
        """(names of q1, names of q2) for messages and logs."""
        return [joint_names[i] for i in self.q1], [joint_names[i] for i in self.q2]

    def join(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
        """q from its parts."""
        q = np.empty(self.n)
        q[self.q1] = q1
        q[self.q2] = q2
        return q


def choose_partition(A: np.ndarray, exclude=()) -> Partition:
    """Choose q2 as m well-conditioned columns of A (QR with column pivoting).

    Pivoted QR picks, greedily, the column of largest norm orthogonal to those already
    picked: a cheap, standard heuristic for the best-conditioned m×m block A2.
    ``exclude`` lists columns that may not be chosen (e.g. to suggest an alternative to a
    partition that failed), unless fewer than m columns would remain.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] >= A.shape[1] or not np.isfinite(A).all():
        raise ConstraintDefinitionError(
            f"choose_partition needs a finite m×n matrix with m < n, got shape {A.shape}"
        )
    m, n = A.shape
    cols = [j for j in range(n) if j not in set(int(e) for e in exclude)]
    if len(cols) < m:
        cols = list(range(n))
    _, _, piv = scipy.linalg.qr(A[:, cols], pivoting=True, mode="economic")
    return Partition.from_q2(np.sort(np.asarray(cols)[piv[:m]]), n)
