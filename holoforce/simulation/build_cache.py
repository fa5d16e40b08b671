"""What one worker of a sweep keeps from a build to the next: :class:`BuildCache`.

The cases of a sweep build the same scenario with a few keys changed. What a piece of the
build makes depends on some scenario sections only — the nominal robot on ``[robot]``, the
pre-run check of the desired motion on ``[robot]``, ``[constraint]``, ``[desired]`` and the
run's duration — so when none of them changes from one case to the next, the piece is the
same and need not be made again. :func:`~holoforce.simulation.simulate.build_simulation`
asks the cache for each such piece with the key of what the piece reads (the validated
records of those sections, compared with ``==``): a varied key that reaches a piece changes
its key and the piece is made anew; one that does not reach it leaves it as it was.

One slot per piece: a sweep varies the same keys in every case, so a piece is either the
same in every case (a hit each time) or in none (the slot holds the last one, a miss each
time). A cache belongs to one worker (like Pinocchio's ``Data``): the pieces it holds (a
:class:`~holoforce.robot.Robot` computes into its own ``pin.Data``) are reused by one build
at a time, never by two threads at once.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import Any, TypeVar

T = TypeVar("T")


@dataclass
class BuildCache:
    """The last key and value of each piece of a build, and how often each was reused.

    Attributes:
        hits: per piece, the builds that reused it.
        misses: per piece, the builds that made it.
    """

    slots: dict[str, tuple[Any, Any]] = field(default_factory=dict)
    hits: dict[str, int] = field(default_factory=dict)
    misses: dict[str, int] = field(default_factory=dict)

    def get(self, piece: str, key: Hashable | tuple, make: Callable[[], T]) -> T:
        """The piece made for ``key`` (compared with ``==`` to the last one), or ``make()``.

        A ``make()`` that raises leaves the slot as it was (a case that fails to build is
        built again, and fails again, next time).
        """
        slot = self.slots.get(piece)
        if slot is not None and _same(slot[0], key):
            self.hits[piece] = self.hits.get(piece, 0) + 1
            return slot[1]
        value = make()
        self.slots[piece] = (key, value)
        self.misses[piece] = self.misses.get(piece, 0) + 1
        return value

    def clear(self) -> None:
        """Forget every piece (the counts stay)."""
        self.slots.clear()


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # a record holding arrays: not comparable, not reused
        return False
