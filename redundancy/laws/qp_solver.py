"""The acceleration-level quadratic program of the constrained laws, solved by proxsuite.

Variables ``qdd`` [rad/s^2] (the torque ``tau = H qdd + b`` [N m] is affine in them, eq. 3).
The problem at one step::

    minimize    1/2 ||A qdd - a||^2                      (the law's own objective)
    subject to  J qdd = x0dd                             (the task, eq. 1)
                -effort <= H qdd + b <= effort           (torque bounds)
                lo <= qdd <= hi                          (position and velocity limits
                                                          over the step, joint_bounds)

When no ``qdd`` meets the task within the bounds, the task is relaxed to a
least-squares term at a large weight (:data:`TASK_WEIGHT`, relative to the
objective's scale)::

    minimize    1/2 ||A qdd - a||^2 + w/2 ||J qdd - x0dd||^2   subject to the bounds

(solved divided by w, so that the solver's absolute tolerance applies to the task error)

and the step says so (``relaxed``, with the task error ``slack`` [m/s^2]). When
the torque bounds and the joint bounds cannot both hold (a state the joint
bounds cannot keep at the available torque), the torque bounds are kept (the
actuators cannot do more) and the joint bounds are widened by the least amount
that lets them hold: first the acceleration nearest the joint bounds within the
torque bounds::

    minimize    1/2 ||s||^2 + 1/2 EPS ||qdd||^2
    subject to  -effort <= H qdd + b <= effort,   lo <= qdd + s <= hi

then the relaxed problem above with the joint bounds widened to include it (a
no-op where they held: so the relaxed problem is always feasible, never left to
exhaust the solver's iterations); the step reports the widening (``joint_slack``
[rad/s^2]).

Dense ProxQP (proxsuite), each of the three problems built once and
warm-started from its previous solution; :meth:`AccelerationQP.reset` forgets them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import MissingDependency, RedundancyError

#: Weight of the relaxed task, relative to the objective's scale ``trace(A^T A) / trace(J^T J)``.
TASK_WEIGHT = 1e6

#: The solver's absolute tolerance (its default, 1e-5, is too loose to compare with a law).
EPS_ABS = 1e-10

#: Iterations allowed to the problem with the task as an equality before it counts as infeasible.
HARD_MAX_ITER = 200

#: The relaxed problem's tolerance: its task term, J^T J of rank m, leaves it ill-conditioned
#: along the null space (only the objective divided by the large weight acts there).
RELAXED_EPS_ABS = 1e-8

#: The weight of ``||qdd||^2`` against the joint bounds' widening in the last resort: it
#: makes that problem strictly convex without moving its answer measurably.
NEAREST_REGULARIZATION = 1e-9

#: A widening of the joint bounds [rad/s^2] below this is the solver's tolerance, not reported.
JOINT_SLACK_TOLERANCE = 1e-6

#: A bound beyond this magnitude counts as none (proxsuite's own convention for infinity).
NO_BOUND = 1e20


def import_proxsuite():
    """The proxsuite module.

    Raises:
        MissingDependency: Naming the ``qp`` extra, when proxsuite is not installed.
    """
    try:
        import proxsuite
    except ImportError as err:
        raise MissingDependency(
            "proxsuite", "the QP laws (qp_torque_min, ...)", extra="qp"
        ) from err
    return proxsuite


@dataclass(frozen=True)
class QPStep:
    """One step's solution.

    Attributes:
        qdd: The joint acceleration [rad/s^2], shape (n,).
        relaxed: True if the task could not be met within the bounds.
        slack: The task error ``||J qdd - x0dd||`` [m/s^2] (0 when not relaxed).
        joint_slack: How far the joint bounds were widened [rad/s^2] because no
            acceleration within them was within the torque bounds (0 when they held).
        iterations: The solver's iterations over the problems solved.
    """

    qdd: np.ndarray
    relaxed: bool
    slack: float
    joint_slack: float = 0.0
    iterations: int = 0


def clipped_into(out: np.ndarray, values: np.ndarray) -> None:
    """``out[:] = values`` with infinities (and beyond) replaced by +-:data:`NO_BOUND`."""
    np.minimum(values, NO_BOUND, out=out)
    np.maximum(out, -NO_BOUND, out=out)


class _Problem:
    """One proxsuite dense QP, built on its first solve and warm-started afterwards."""

    def __init__(self, n: int, n_eq: int, n_in: int, max_iter: int, eps_abs: float = EPS_ABS):
        proxsuite = import_proxsuite()
        self.module = proxsuite.proxqp
        self.qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        self.shape = (n, n_eq, n_in)
        settings = self.qp.settings
        settings.eps_abs = eps_abs
        self.eps_abs = eps_abs
        settings.eps_rel = 0.0
        settings.max_iter = max_iter
        settings.initial_guess = self.module.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self.built = False

    def solve(self, P, g, A, b, C, l, u) -> tuple[bool, np.ndarray, int]:
        """(solved, x, iterations); the data is kept as :attr:`last` (for benchmarks)."""
        self.last = (P, g, A, b, C, l, u)
        qp = self.qp
        if not self.built:
            qp.init(P, g, A, b, C, l, u)
            self.built = True
        else:
            qp.update(P, g, A, b, C, l, u)
        qp.solve()
        info = qp.results.info
        self.primal_residual = float(info.pri_res)
        output = self.module.QPSolverOutput
        solved = info.status == output.PROXQP_SOLVED or (
            # at the iteration cap, feasible and stationary to a looser tolerance
            info.status == output.PROXQP_MAX_ITER_REACHED
            and info.pri_res <= 10 * self.eps_abs
            and info.dua_res <= 1e3 * self.eps_abs
        )
        return solved, np.array(qp.results.x), int(info.iter)


class AccelerationQP:
    """The constrained laws' quadratic program at each step (see the module docstring).

    State kept between steps: the three proxsuite problems and their last solutions
    (the warm start); :meth:`reset` forgets them.
    """

    def __init__(self) -> None:
        self.problems: dict[str, _Problem] = {}
        self.n = -1

    def _buffers(self, n: int) -> None:
        """The inequality rows ``C = [H; I]`` and their bounds, allocated once per size."""
        if self.n != n:
            self.n = n
            self.C = np.vstack([np.zeros((n, n)), np.eye(n)])
            self.l, self.u = np.zeros(2 * n), np.zeros(2 * n)

    def reset(self) -> None:
        """Forget the warm start (a new run)."""
        self.problems = {}

    def _problem(
        self, kind: str, n: int, n_eq: int, n_in: int, max_iter: int, eps_abs: float = EPS_ABS
    ) -> _Problem:
        problem = self.problems.get(kind)
        if problem is None or problem.shape != (n, n_eq, n_in):
            problem = self.problems[kind] = _Problem(n, n_eq, n_in, max_iter, eps_abs)
        return problem

    def solve(
        self,
        A: np.ndarray,
        a: np.ndarray,
        J: np.ndarray,
        x0dd: np.ndarray,
        H: np.ndarray,
        b: np.ndarray,
        effort: np.ndarray,
        qdd_lo: np.ndarray,
        qdd_hi: np.ndarray,
    ) -> QPStep:
        """Solve one step.

        Args:
            A, a: The objective ``1/2 ||A qdd - a||^2``, A (r, n), a (r,).
            J: Task Jacobian (m, n). x0dd: ``xdd - Jd qd`` [m/s^2], (m,).
            H: Inertia matrix (n, n). b: Nonlinear effects [N m], (n,).
            effort: Torque limits [N m], (n,), inf for none.
            qdd_lo, qdd_hi: Joint acceleration bounds [rad/s^2], (n,), -inf / inf for none.

        Raises:
            RedundancyError: If not even the torque bounds alone leave a solution.
        """
        n, m = H.shape[0], J.shape[0]
        P = A.T @ A
        g = -A.T @ a
        self._buffers(n)
        C, l, u = self.C, self.l, self.u
        C[:n] = H
        clipped_into(l[:n], -effort - b)
        clipped_into(u[:n], effort - b)
        clipped_into(l[n:], qdd_lo)
        clipped_into(u[n:], qdd_hi)
        hard = self._problem("hard", n, m, 2 * n, HARD_MAX_ITER)
        solved, qdd, iterations = hard.solve(P, g, J, x0dd, C, l, u)
        if solved:
            return QPStep(qdd=qdd, relaxed=False, slack=0.0, iterations=iterations)
        scale = np.trace(P) / max(np.trace(J.T @ J), 1e-300)
        weight = TASK_WEIGHT * scale
        # Divided by the weight, so that the solver's absolute tolerance keeps its meaning.
        P_relaxed = P / weight + J.T @ J
        g_relaxed = g / weight - J.T @ x0dd
        # The joint bounds widened, where the torque bounds cannot keep them, to the nearest
        # acceleration within the torque bounds (a no-op where they can): so the relaxed
        # problem is never infeasible (an infeasible one costs the solver its every iteration).
        nearest, iterations_nearest = self._nearest_within_torque(H, l, u)
        iterations += iterations_nearest
        joint_slack = float(max(np.max(l[n:] - nearest), np.max(nearest - u[n:]), 0.0))
        np.minimum(l[n:], nearest, out=l[n:])
        np.maximum(u[n:], nearest, out=u[n:])
        joint_slack = joint_slack if joint_slack > JOINT_SLACK_TOLERANCE else 0.0
        relaxed = self._problem("relaxed", n, 0, 2 * n, 10_000, RELAXED_EPS_ABS)
        solved, qdd, more = relaxed.solve(P_relaxed, g_relaxed, None, None, C, l, u)
        iterations += more
        if not (solved or relaxed.primal_residual <= 1e-6):
            qdd = nearest  # within the torque bounds and the widened joint bounds
        slack = float(np.linalg.norm(J @ qdd - x0dd))
        return QPStep(qdd, True, slack, joint_slack=joint_slack, iterations=iterations)

    def _nearest_within_torque(self, H, l, u) -> tuple[np.ndarray, int]:
        """The acceleration [rad/s^2] nearest the joint bounds ``l[n:], u[n:]`` within the
        torque bounds ``l[:n] <= H qdd <= u[:n]`` (the module docstring), and its iterations.

        Raises:
            RedundancyError: If no acceleration is within the torque bounds.
        """
        n = H.shape[0]
        P = np.diag(np.concatenate([np.full(n, NEAREST_REGULARIZATION), np.ones(n)]))
        rows = np.block([[H, np.zeros((n, n))], [np.eye(n), np.eye(n)]])
        nearest = self._problem("nearest", 2 * n, 0, 2 * n, 10_000, RELAXED_EPS_ABS)
        solved, x, iterations = nearest.solve(P, np.zeros(2 * n), None, None, rows, l, u)
        if not (solved or nearest.primal_residual <= 1e-6):
            raise RedundancyError(
                "no acceleration is within the torque bounds "
                f"(bounds on H qdd from {l[:n].tolist()} to {u[:n].tolist()} N m)"
            )
        return x[:n], iterations
