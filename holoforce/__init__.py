"""holoforce: robust adaptive motion/force tracking on uncertain holonomic constraints.

Implements Chiu, Lian & Wu, *Robust adaptive motion/force tracking control design for
uncertain constrained robot manipulators*, Automatica 40 (2004) 2111-2119, for any URDF robot
and any holonomic constraint.
"""

from . import exceptions
from .robot import Configuration, Robot

__version__ = "0.1.0"

__all__ = ["Configuration", "Robot", "__version__", "exceptions"]
