"""Configurations the tests start from (imported by test modules: ``from poses import ...``)."""

from __future__ import annotations

import numpy as np

#: The 7-DOF Panda's "ready" pose: elbow bent, hand above the table, far from singularities.
PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PANDA_READY.flags.writeable = False
