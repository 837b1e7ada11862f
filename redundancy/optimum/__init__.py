"""The whole-path optimum: the least-torque motion along a path, the reference for every law.

The paper's conclusion leaves open the global problem: minimize the joint torques over
the whole path under the boundary condition of zero end-motion velocity. This
subpackage solves it with crocoddyl (an optional dependency, ``pip install
'redundancy[optimum]'``) on the robot's own Pinocchio model:

- :mod:`~redundancy.optimum.settings`: bounds, weights, solver limits;
- :mod:`~redundancy.optimum.problem`: the shooting problem (Euler nodes on the laws' steps);
- :mod:`~redundancy.optimum.starts`: cold and warm starts from the stable laws' runs;
- :mod:`~redundancy.optimum.solve`: :func:`optimum`, the best converged start, the path
  weight raised until the error bound holds;
- :mod:`~redundancy.optimum.parallel`: the starts solved side by side in forked workers;
- :mod:`~redundancy.optimum.result`: :class:`OptimumResult`, a simulation result plus how it
  was solved, and the open-loop RK4 replay;
- :mod:`~redundancy.optimum.study`: the optimum as one more run per path of a comparison
  study, and each law's ``tau_ratio`` to it (``redundancy compare --optimum``).
"""

from .result import OPTIMUM, OptimumResult, StartOutcome
from .settings import OptimumSettings
from .solve import optimum

__all__ = ["OPTIMUM", "OptimumResult", "OptimumSettings", "StartOutcome", "optimum"]
