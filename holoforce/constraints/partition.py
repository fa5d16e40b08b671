"""The partition q = (q1, q2) of the joints into independent and dependent ones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..exceptions import ConstraintDefinitionError


@dataclass(frozen=True)
class Partition:
    """Indices of q1 (n − m independent joints) and q2 (m dependent joints).

    Users keep their own joint order: q1 = q[partition.q1], q2 = q[partition.q2]; the
    paper's E1, E2 are the columns of the identity selected by them (PAPER_MATH.md §1).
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

    @property
    def n(self) -> int:
        return len(self.q1) + len(self.q2)

    @property
    def E1(self) -> np.ndarray:
        """E1 ∈ Rⁿˣ⁽ⁿ⁻ᵐ⁾: q = E1 q1 + E2 q2 (user joint order)."""
        E = np.zeros((self.n, len(self.q1)))
        E[self.q1, np.arange(len(self.q1))] = 1.0
        return E

    @property
    def E2(self) -> np.ndarray:
        """E2 ∈ Rⁿˣᵐ."""
        E = np.zeros((self.n, len(self.q2)))
        E[self.q2, np.arange(len(self.q2))] = 1.0
        return E

    def join(self, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
        """q from its parts."""
        q = np.empty(self.n)
        q[self.q1] = q1
        q[self.q2] = q2
        return q


def choose_partition(A: np.ndarray) -> Partition:
    """Choose q2 as the m best-conditioned columns of A (QR with column pivoting)."""
    m, n = A.shape
    _, _, piv = scipy.linalg.qr(A, pivoting=True, mode="economic")
    return Partition.from_q2(np.sort(piv[:m]), n)
