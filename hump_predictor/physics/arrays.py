"""Array types of the core: the element type is in the type, the shape in the docstrings.

Every physical array of the package is float64 (``FloatArray``), except the state the
accurate integrator carries, which is float32 by default and float64 for references
(``StateArray``; see :data:`hump_predictor.physics.dynamics.STATE_DTYPE`).
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
StateArray: TypeAlias = npt.NDArray[np.floating]  # float32 or float64
BoolArray: TypeAlias = npt.NDArray[np.bool_]
IndexArray: TypeAlias = npt.NDArray[np.intp]
