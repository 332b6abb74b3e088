"""How finely the engine refines the steps of a cut that crawls: shared by the numpy paths
(:mod:`~hump_predictor.physics.dynamics`, :mod:`~hump_predictor.physics.backward`) and the
compiled loops (``_kernels.c``, :mod:`~hump_predictor.physics.kernels` passes them in), which
must agree bit for bit.

Units: w = v^2 [m^2/s^2]; the constants are dimensionless.
"""

import math

# A slowing cut's step is refined as finely as REFINE_PER_SCALE equal pieces per distance
# over which its w = v^2 would fall to zero at the step's mean rate (at most
# REFINE_MAX_PIECES), in pieces that halve towards the step's end: near a stop the drag
# term is not smooth in w, and v = sqrt(w) amplifies the errors of w.  Measured over
# 10,000-sample ensembles on the default yard (benchmark): <= 5e-5 m/s for cuts moving at
# >= 0.3 m/s; <= 4e-4 m/s for slower crawlers.
REFINE_PER_SCALE = 2.0
REFINE_MAX_PIECES = 16
# The backward integration (physics.backward) refines a step where, forwards, w falls to less
# than 1 / REFINE_BACKWARD_RATIO of itself (w at the step's start > REFINE_BACKWARD_RATIO
# times w at its end: one multiply and one compare a sample), in the same pieces, and a step
# from rest (w = 0 at its end) at the finest level: 3 refines 0.7 % of the advice's
# sample-steps and brings its window limits with the fallback wind from 8e-4 to 3e-5 m/s of
# the converged reference (the forward rule, 1.5, refines 4.6 % for the same accuracy).
REFINE_BACKWARD_RATIO = 3.0
# ... a step from rest at the finest level: 2**L = REFINE_MAX_PIECES pieces at its end.
REFINE_FROM_REST_LEVEL = int(math.log2(REFINE_MAX_PIECES))
