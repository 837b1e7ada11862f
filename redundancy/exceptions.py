"""The toolkit's exceptions: one base class, one subclass per kind of failure."""

from __future__ import annotations

import numpy as np


class RedundancyError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class RobotLoadError(RedundancyError):
    """A robot could not be loaded: missing file, malformed URDF, unsupported structure."""


class UnknownRobot(RobotLoadError):
    """A robot name that is neither built in nor in example-robot-data."""


class FrameNotFound(RobotLoadError):
    """An end-effector frame that the model does not have.

    Attributes:
        frame: The name asked for.
        available: The frame names the model has.
    """

    def __init__(self, frame: str, available: list[str]):
        self.frame = frame
        self.available = list(available)
        super().__init__(
            f"frame {frame!r} not found in the model; frames that exist: "
            + ", ".join(self.available)
        )


class InvalidInput(RedundancyError, ValueError):
    """An argument of the wrong shape, a non-finite number, an unknown option."""


class OutputError(InvalidInput):
    """An output file that must not or could not be written: a symbolic link in its place, a
    file the toolkit did not write, a full disk, a name too long for the file system.

    Nothing half-written is left: a file is written whole or not at all
    (:func:`redundancy.common.files.write_file`).
    """


class SingularJacobian(RedundancyError):
    """The task Jacobian is (near) singular, so ``(J J^T)^-1`` is not to be trusted.

    Attributes:
        q: The configuration [rad] where it happened.
        measure: The singularity measure found (inverse condition number of J).
        threshold: The threshold it fell below.
    """

    def __init__(self, q: np.ndarray, measure: float, threshold: float):
        self.q = np.array(q, dtype=float)
        self.measure = float(measure)
        self.threshold = float(threshold)
        super().__init__(
            "task Jacobian is singular at q=[" + ", ".join(f"{v:.6g}" for v in self.q) + f"] rad: "
            f"sigma_min/sigma_max = {self.measure:.3g} < {self.threshold:.3g}; "
            "move away from the singularity or use singularity='damped'"
        )


class Unreachable(RedundancyError):
    """A goal or a path that leaves the robot's reachable workspace."""


class SimulationDiverged(RedundancyError):
    """A simulation whose state stopped being finite or bounded.

    Attributes:
        step: The step index where it happened.
        t: The time [s].
        q: The last joint positions [rad].
        qd: The last joint velocities [rad/s].
    """

    def __init__(self, step: int, t: float, q: np.ndarray, qd: np.ndarray, reason: str):
        self.step = int(step)
        self.t = float(t)
        self.q = np.array(q, dtype=float)
        self.qd = np.array(qd, dtype=float)
        self.reason = reason
        super().__init__(f"simulation diverged at step {step} (t = {t:.3f} s): {reason}")


class MissingDependency(RedundancyError, ImportError):
    """An optional dependency that a feature needs is not installed."""

    def __init__(self, package: str, feature: str, extra: str | None = None):
        hint = f"pip install 'redundancy[{extra}]'" if extra else f"pip install {package}"
        super().__init__(f"{feature} needs the package {package!r}; install it with: {hint}")
