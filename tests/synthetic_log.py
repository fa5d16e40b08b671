"""A synthetic log of the paper's arm on its true wall, for the tests of what reads a log
(the 3-D view here and in tests/browser/): made in milliseconds, no simulation."""

from __future__ import annotations

import numpy as np

from holoforce.scenario import load_scenario
from holoforce.simulation.log import Log


def paper_log(constraint, samples: int = 61, duration: float = 2.0, meta=None) -> Log:
    """A run of the paper's arm on its true wall (q2 = ψ(q1, t)), as the simulator logs it.

    ``constraint`` is the run's constraint pair (its ``true`` gives ψ); ``meta`` adds to the
    log's meta, and its ``robot`` / ``constraint`` entries set the logged scenario's
    ``robot.model`` / ``constraint.name``.
    """
    t = np.linspace(0.0, duration, samples)
    q1 = np.pi / 4 + 0.5 * np.sin(t)
    q2 = np.array([constraint.true.psi([a], s)[0] for a, s in zip(q1, t, strict=True)])
    q = np.column_stack([q1, q2])
    lam_d = (5.0 + np.sin(t))[:, None]
    z1 = np.zeros((samples, 1))
    changes = dict(meta or {})
    scenario = load_scenario("paper_two_link", overrides={
        "robot.model": changes.pop("robot", "paper_two_link"),
        "constraint.name": changes.pop("constraint", "paper_vertical_line"),
    })  # fmt: skip
    base = {"scenario": scenario.to_table(), "name": "paper_two_link", **changes}
    return Log(
        t=t,
        q=q,
        dq=np.gradient(q, t, axis=0),
        lam=lam_d + 0.5 * np.exp(-t)[:, None],
        lam_d=lam_d,
        q1d=q1[:, None],
        dq1d=np.gradient(q1, t)[:, None],
        tau=np.zeros((samples, 2)),
        theta_hat=np.zeros((samples, 6)),
        e_m=z1,
        s=z1,
        e_f=z1,
        phi=z1,
        meta=base,
    )
