"""The compiled control step: Pinocchio's calls, then one numba kernel with the law's compiled form.

The plain control step is :func:`redundancy.model.dynamics.compute_terms`, the
controller, and the law's math called from Python on the terms the plain path
prepares (:class:`~redundancy.laws.algebra.TaskAlgebra`). The compiled step
computes the same torque ``tau`` (and ``qdd = H^-1 (tau - b)``, and alpha) in two parts:

1. Five Pinocchio calls from Python (:func:`kernel_inputs`): ``crba``, ``nonLinearEffects``,
   ``computeJointJacobiansTimeVariation`` (which fills ``data.J`` and
   ``data.oMi`` too), ``getFrameJacobian`` and
   ``getFrameJacobianTimeVariation``, both LOCAL_WORLD_ALIGNED.
2. The law's compiled kernel (``law.compiled_kernel``):
   :func:`redundancy.laws.control_kernel.control_kernel` bound to the law's
   compiled torque, the chain's kinematics checked here against Pinocchio's
   when the geometry is read.

What compiles is declared before a run starts, never found by catching an
error: :func:`compiled_support` says why a (robot, law, controller) cannot
run compiled ("" when it can). A state whose compiled answer could differ
from the plain one by more than rounding (J near singular, see
:func:`~redundancy.laws.kernels.prepare_terms`; a non-finite value) returns
the status DEFER, and the caller runs the plain step for that state alone.
docs/math.md ("The compiled path") has the details; docs/benchmarks.md the
measured costs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from ..common.entry_points import entry_point
from ..exceptions import InvalidInput
from ..laws import kernels
from ..laws.base import Law, LawOutput
from ..laws.control_kernel import (
    CHAIN,
    GEOMETRY,
    LAYOUT,
    PARAMS,
    state_shape,
)
from ..model.dynamics import MIN_LINK_LENGTH, refuse_complex
from ..model.kinematics_kernel import GEOMETRY_ROW, PRISMATIC, REVOLUTE, forward_kinematics
from ..model.robot import Robot
from .control import ResolvedAcceleration
from .gravity_hold import MidpointGravity
from .settings import MAX_TORQUE

#: A state defers to the plain path when J's inverse condition number is below
#: this many times the singularity threshold (the plain path's SVD then decides).
DEFER_FACTOR = 2.0

#: Largest difference [m, rad] between the kernel's forward kinematics and
#: Pinocchio's accepted when a geometry is read.
FK_TOLERANCE = 1e-9

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: The vectors the kernel's entry point takes without conversion: 1-D ndarrays of
#: float64 (it would reinterpret another dtype's memory; the kernel checks the layout).
FLOAT = np.dtype(np.float64)
NDARRAY = np.ndarray
OK = kernels.OK

#: Steps whose results share one block of memory (their LawOutputs are views of it).
RESULTS = 64


#: Geometries read, by the identity of their model (a few robots per process).
_GEOMETRIES: dict[int, tuple[pin.Model, int, np.ndarray | None, str]] = {}


def chain_geometry(robot: Robot) -> tuple[np.ndarray | None, str]:
    """The chain's geometry for the kernel's kinematics, or None and why the chain does not fit.

    Cached per model and frame. Row i < n: joint i+1's placement in its
    parent's frame (rotation row-major, translation [m]), its axis in its own
    frame and its kind (0 revolute, 1 prismatic); row n: the frame's placement
    in the last joint's frame. Only serial chains of one-degree revolute or
    prismatic joints ending at the frame fit, and only if the kernel's
    kinematics matches Pinocchio's.
    """
    cached = _GEOMETRIES.get(id(robot.model))
    if cached is not None and cached[0] is robot.model and cached[1] == robot.frame_id:
        return cached[2], cached[3]
    geom, why = _read_geometry(robot)
    if geom is not None:
        why = _check_geometry(robot, geom)
        geom = None if why else geom
    if len(_GEOMETRIES) >= 16:
        _GEOMETRIES.clear()
    _GEOMETRIES[id(robot.model)] = (robot.model, robot.frame_id, geom, why)
    return geom, why


def _read_geometry(robot: Robot) -> tuple[np.ndarray | None, str]:
    model, n = robot.model, robot.nv
    frame = model.frames[robot.frame_id]
    serial = model.njoints == n + 1 and all(model.parents[i] == i - 1 for i in range(1, n + 1))
    if not serial or frame.parentJoint != n:
        return None, f"not a serial chain whose last joint carries the frame {robot.frame!r}"
    geom = np.zeros((n + 1, GEOMETRY_ROW))
    data = model.createData()
    for i in range(1, n + 1):
        placement = model.jointPlacements[i]
        q = pin.neutral(model)
        q[model.joints[i].idx_q] = 1.0
        pin.forwardKinematics(model, data, q)
        motion = placement.actInv(data.liMi[i])
        w, t = pin.log3(motion.rotation), motion.translation
        if np.linalg.norm(t) < 1e-12 and abs(np.linalg.norm(w) - 1.0) < 1e-12:
            axis, kind = w, REVOLUTE
        elif np.linalg.norm(w) < 1e-12 and abs(np.linalg.norm(t) - 1.0) < 1e-12:
            axis, kind = t, PRISMATIC
        else:
            return None, f"joint {model.names[i]!r} is neither revolute nor prismatic"
        geom[i - 1, :9] = placement.rotation.ravel()
        geom[i - 1, 9:12] = placement.translation
        geom[i - 1, 12:15] = axis
        geom[i - 1, 15] = kind
    geom[n, :9] = frame.placement.rotation.ravel()
    geom[n, 9:12] = frame.placement.translation
    return geom, ""


def _check_geometry(robot: Robot, geom: np.ndarray) -> str:
    n = robot.nv
    rng = np.random.default_rng(0)
    points, rotation = np.empty((n + 1, 3)), np.empty((3, 3))
    for q in (robot.q_home, rng.uniform(-np.pi, np.pi, n)):
        forward_kinematics(geom, q, points, rotation)
        expected = robot.joint_positions(q)
        error = max(
            np.abs(points - expected).max(),
            np.abs(rotation - robot.data.oMf[robot.frame_id].rotation).max(),
        )
        if not error <= FK_TOLERANCE:
            return f"the compiled kinematics differs from Pinocchio's by {error:.3g} m"
    return ""


def compiled_support(robot: Robot, law: Law, controller=None) -> str:
    """Why ``law`` on ``robot`` under ``controller`` has no compiled step; "" if it has one.

    Decided from what the law and the robot declare: the law's compiled form
    and :meth:`~redundancy.laws.base.Law.compiled_parameters`, the chain's
    geometry, and a controller that is :class:`ResolvedAcceleration` itself.
    """
    if law.compiled_kernel is None:
        return f"law {law.name!r} has no compiled form"
    if law.compiled_parameters() is None:
        return f"law {law.label!r}: these parameter values have no compiled form"
    if controller is not None and type(controller) is not ResolvedAcceleration:
        return f"controller {type(controller).__name__} is not ResolvedAcceleration"
    return chain_geometry(robot)[1]


def chain_row_into(chain: np.ndarray, robot: Robot, law: Law) -> None:
    """The chain's constants every compiled step reads into ``chain`` (``kernels.CHAIN_*``):
    n, m, the planar flag and axis, MIN_LINK_LENGTH, the defer ratio of ``law``'s
    singularity threshold and the task's rows."""
    n, m = robot.nv, robot.task_dim
    chain[kernels.CHAIN_N], chain[kernels.CHAIN_M] = n, m
    if robot.is_planar:
        chain[kernels.CHAIN_PLANAR] = 1.0
        chain[kernels.CHAIN_AXIS : kernels.CHAIN_AXIS + 3] = robot.planar_axis
    chain[kernels.CHAIN_MIN_LINK] = MIN_LINK_LENGTH
    chain[kernels.CHAIN_DEFER_RATIO] = DEFER_FACTOR * law.policy.threshold
    chain[kernels.CHAIN_ROWS : kernels.CHAIN_ROWS + m] = robot.task_rows


def compiled_state(robot: Robot, law: Law, controller: ResolvedAcceleration) -> np.ndarray:
    """The kernel's state for ``law`` on ``robot``: chain row, law parameters, geometry, work.

    Raises:
        InvalidInput: If the three have no compiled step (:func:`compiled_support`).
    """
    why = compiled_support(robot, law, controller)
    if why:
        raise InvalidInput(f"no compiled step for {law.label} on {robot.name!r}: {why}")
    geom, _ = chain_geometry(robot)
    n, m = robot.nv, robot.task_dim
    state = np.zeros(state_shape(n, m))
    chain = state[CHAIN]
    chain_row_into(chain, robot, law)
    chain[kernels.CHAIN_MAX_TORQUE] = MAX_TORQUE
    chain[kernels.CHAIN_KP], chain[kernels.CHAIN_KV] = controller.kp, controller.kv
    params = law.compiled_parameters()
    if params is None:  # compiled_support said yes: a law whose answer changed meanwhile
        raise InvalidInput(f"no compiled step for {law.label}: its parameters do not compile")
    state[PARAMS, : len(params)] = params
    state[GEOMETRY : GEOMETRY + n + 1, :GEOMETRY_ROW] = geom
    return state


def kernel_inputs(
    robot: Robot,
    data: Any,
    state: np.ndarray,
    ref: np.ndarray,
    gravity: MidpointGravity | None = None,
    rotation_d: np.ndarray | None = None,
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], tuple]:
    """Part 1 of the compiled step: ``(q, qd, given) ->`` the kernel's inputs, after the five
    Pinocchio calls.

    The inputs are ``(state, H, b, J6, Jd6, q, qd, ref, given)``
    (:func:`~redundancy.laws.control_kernel.control_kernel`): ``H`` [kg m^2]
    is whole (Pinocchio's Python ``crba`` fills the lower triangle from the
    upper one), ``b = c + g`` [N m]; ``J6`` and
    ``Jd6`` are the frame's 6-row Jacobian and its time derivative,
    LOCAL_WORLD_ALIGNED. With ``gravity`` (a
    :class:`~redundancy.simulation.gravity_hold.MidpointGravity`), ``b`` holds
    the held gravity term; with ``rotation_d`` (the desired rotation of a pose
    task), ``given`` is replaced by the rotation error ``log3(R_d R^T)`` [rad]
    of the frame's new placement. The model, ``data`` and the functions are
    bound once (no lookups per call).
    """
    model, fid = robot.model, robot.frame_id
    crba, nle = pin.crba, pin.nonLinearEffects
    jacobians, frame_jacobian = pin.computeJointJacobiansTimeVariation, pin.getFrameJacobian
    frame_jacobian_rate, lwa, log3 = pin.getFrameJacobianTimeVariation, LWA, pin.log3

    def inputs(q: np.ndarray, qd: np.ndarray, given: np.ndarray) -> tuple:
        H = crba(model, data, q)
        b = nle(model, data, q, qd)
        if gravity is not None:
            b = b + gravity.change(q, qd)
        jacobians(model, data, q, qd)
        J6 = frame_jacobian(model, data, fid, lwa)
        if rotation_d is not None:
            given = log3(rotation_d @ data.oMf[fid].rotation.T)
        return state, H, b, J6, frame_jacobian_rate(model, data, fid, lwa), q, qd, ref, given

    return inputs


class CompiledStep:
    """The compiled control step of a law: ``step(q, qd, xdd)`` is ``law(robot.terms(q, qd), xdd)``.

    Equal to the plain step to rounding; a state the kernel defers runs the
    plain step. A step owns a Pinocchio data and a workspace: one per thread.
    The kernel reads q, qd and xdd in place: vectors of another dtype are
    converted first, and strided or misaligned ones when the kernel finds them
    (status LAYOUT, before it reads them; the step then runs once more on the
    converted vectors). It writes ``tau`` and ``qdd``
    into a block of memory that :data:`RESULTS` consecutive steps share, so a
    result is two views, no copies; each step's rows are its own.

    Args:
        robot: The robot.
        law: A law instance (:func:`redundancy.laws.make_law`) with a compiled form.

    Raises:
        InvalidInput: If the law or the chain has no compiled step
            (:func:`compiled_support` says why), or the law refuses the robot.
    """

    def __init__(self, robot: Robot, law: Law):
        law.check_robot(robot)
        self.robot, self.law = robot, law
        self.state = compiled_state(robot, law, ResolvedAcceleration())
        self.data = robot.model.createData()
        n, m = robot.nv, robot.task_dim
        inputs = kernel_inputs(robot, self.data, self.state, np.zeros((1, 3, m)))
        q_home, rest = robot.q_home.astype(float), np.zeros(n)
        outputs = (np.zeros((4, RESULTS, n)), np.zeros((RESULTS, 0)), np.zeros(RESULTS))
        kernel = entry_point(law.compiled_kernel, inputs(q_home, rest, np.zeros(m)), outputs, 0, 0)
        # What a call reads, in one tuple: one attribute load instead of a dozen.
        self._bound = (inputs, kernel, n, outputs[0].shape, law.has_alpha)
        self._shapes = ((n,), (m,))  # those of the kernel's state
        self._results, self._next = outputs, RESULTS  # a new block at the first call
        self._rows = (outputs[0][3], outputs[0][2])  # the block's tau and qdd rows

    def __call__(self, q, qd, xdd) -> LawOutput:
        """Joint torque realizing ``xdd`` [m/s^2] at (q [rad], qd [rad/s]), as the plain step.

        Raises:
            InvalidInput, SingularJacobian, RedundancyError: As the plain step does.
        """
        inputs, kernel, n, block_shape, has_alpha = self._bound
        # The types and q's and qd's lengths here (Pinocchio reads them first), the
        # layout and xdd's length in the kernel (LAYOUT): the entry point checks an
        # array's item size only.
        if not (
            q.__class__ is qd.__class__ is xdd.__class__ is NDARRAY
            and q.dtype is qd.dtype is xdd.dtype is FLOAT
            and q.ndim == qd.ndim == xdd.ndim == 1
            and len(q) == len(qd) == n
        ):
            vectors = self._converted(q, qd, xdd)
            if vectors is None:
                return self.plain(q, qd, xdd)  # which names what is wrong
            q, qd, xdd = vectors
        k = self._next
        if k == RESULTS:  # the results are views of a block of RESULTS steps: no copies
            log = np.empty(block_shape)
            self._results = (log, self._results[1], np.empty(RESULTS))
            self._rows = (log[3], log[2])
            k = 0
        self._next = k + 1
        outputs = self._results
        status = kernel(inputs(q, qd, xdd), outputs, k, 0)
        if status == LAYOUT:  # strided or misaligned vectors, or an xdd of the wrong length
            vectors = self._converted(q, qd, xdd)
            if vectors is not None:  # once: whatever the kernel says now is final
                status = kernel(inputs(*vectors), outputs, k, 0)
        if status != OK:
            return self.plain(q, qd, xdd)
        taus, qdds = self._rows
        return LawOutput(taus[k], qdds[k], outputs[2].item(k) if has_alpha else None)

    def _converted(self, q, qd, xdd) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """q, qd, xdd as the kernel's entry point takes them; None if they do not convert."""
        refuse_complex(q, "q")  # a cast to float would keep the real part
        refuse_complex(qd, "qd")
        refuse_complex(xdd, "xdd")
        try:
            q, qd, xdd = (np.require(v, FLOAT, ["C", "A"]) for v in (q, qd, xdd))
        except (TypeError, ValueError):
            return None
        n_shape, m_shape = self._shapes
        if not (q.shape == qd.shape == n_shape and xdd.shape == m_shape):
            return None
        return q, qd, xdd

    def plain(self, q, qd, xdd) -> LawOutput:
        """The plain step, ``law(robot.terms(q, qd), xdd)``: where the compiled one defers."""
        return self.law(self.robot.terms(q, qd), xdd)

    def __repr__(self) -> str:
        return f"CompiledStep({self.robot.name!r}, {self.law!r})"
