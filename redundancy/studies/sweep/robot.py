"""How a sweep's workers load the robot: a small picklable record of ``load_robot``'s options.

Workers receive a :class:`RobotSpec`, never Pinocchio objects, and load the
robot once per process and thread. The robot is read by
:func:`redundancy.model.robot.load_robot` only, in the parent and in every
worker alike: the parent's load fixes the URDF text and the folders that
resolve its meshes, and the spec carries both, so a worker (on this machine
or another) needs no file and resolves the same meshes.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...model.mesh_paths import package_folders
from ...model.robot import Robot, load_robot

_WORKER_CACHE = threading.local()

#: The limit options that are vectors (one value per joint).
VECTORS = ("effort", "velocity")


@dataclass(frozen=True)
class RobotSpec:
    """The arguments of :func:`redundancy.model.robot.load_robot` a worker calls it with.

    Build it with :meth:`from_options` (which loads the robot once, here)
    rather than by hand when the robot is a URDF file.

    Attributes:
        robot: A built-in or example-robot-data name, or None.
        urdf_xml: URDF text, or None.
        frame: End-effector frame, or None for the loader's default.
        task: ``planar``, ``position`` or ``pose``, or None for the default.
        gravity: Keep the model's gravity.
        package_dirs: Folders resolving ``package://`` meshes (meshes are not
            needed for the dynamics; a worker that lacks them loads without).
        mjcf: An MJCF file's absolute path, or None (a worker reads the file).
        limits: The joint limits set (:meth:`~redundancy.model.robot.Robot.with_limits`'s
            keyword arguments as sorted (name, value) pairs, vectors as tuples); () for the
            URDF's.
    """

    robot: str | None = None
    urdf_xml: str | None = None
    frame: str | None = None
    task: str | None = None
    gravity: bool = True
    package_dirs: tuple[str, ...] = ()
    mjcf: str | None = None
    limits: tuple = ()

    @classmethod
    def from_options(
        cls,
        robot: str | None = None,
        urdf: str | Path | None = None,
        frame: str | None = None,
        task: str | None = None,
        gravity: bool = True,
        package_dirs: str | Path | Sequence[str | Path] = (),
        strict_meshes: bool = False,
        mjcf: str | Path | None = None,
        xacro_args: Mapping[str, str] | None = None,
        limits: dict | None = None,
    ) -> RobotSpec:
        """Load the robot with ``load_robot``'s options and keep what a worker needs.

        A URDF file is read by ``load_robot``; the spec keeps the text it
        loaded and every folder it searched for meshes (the file's folder and
        those above it, as ``load_robot`` chooses them). The loaded robot is
        cached, so :meth:`load` in this thread costs nothing. With
        ``strict_meshes`` a mesh outside the allowed folders is an error here,
        before any worker starts.

        Raises:
            RobotLoadError, UnknownRobot, FrameNotFound, InvalidInput: As ``load_robot``.
        """
        loaded = load_robot(
            robot,
            urdf=urdf,
            frame=frame,
            task=task,
            gravity=gravity,
            package_dirs=package_dirs,
            strict_meshes=strict_meshes,
            mjcf=mjcf,
            xacro_args=xacro_args,
        )
        held = tuple(
            sorted(
                (key, tuple(np.atleast_1d(value).tolist()) if key in VECTORS else value)
                for key, value in (limits or {}).items()
            )
        )
        if held:
            loaded = loaded.with_limits(**dict(held))
        folders = tuple(package_folders(package_dirs, "package_dirs"))
        if mjcf is not None:  # Pinocchio reads MJCF from a file only: the workers read it too
            mjcf_file = str(Path(mjcf).resolve())
            spec = cls(None, None, frame, task, bool(gravity), folders, mjcf=mjcf_file, limits=held)
        elif urdf is None:
            spec = cls(robot, None, frame, task, bool(gravity), folders, limits=held)
        else:
            spec = cls(
                None,
                loaded.urdf_xml,
                frame,
                task,
                bool(gravity),
                tuple(loaded.package_dirs),
                limits=held,
            )
        _cache()[spec] = loaded
        return spec

    def load(self) -> Robot:
        """The robot, loaded once per process and thread (a Robot's data is not thread-safe)."""
        cache = _cache()
        if self not in cache:
            cache[self] = load_robot(
                self.robot,
                urdf=self.urdf_xml,
                frame=self.frame,
                task=self.task,
                gravity=self.gravity,
                package_dirs=list(self.package_dirs),
                mjcf=self.mjcf,
            )
            if self.limits:
                cache[self] = cache[self].with_limits(**dict(self.limits))
        return cache[self]

    def identity(self) -> dict:
        """What identifies the robot in the manifest (the URDF or MJCF by its SHA-256)."""
        digest = None
        if self.urdf_xml is not None:
            digest = hashlib.sha256(self.urdf_xml.encode()).hexdigest()
        identity = {
            "robot": self.robot,
            "urdf_sha256": digest,
            "frame": self.frame,
            "task": self.task,
            "gravity": self.gravity,
            "limits": {key: list(v) if key in VECTORS else v for key, v in self.limits} or "urdf",
        }
        if self.mjcf is not None:  # the key only then: manifests of URDF sweeps are unchanged
            identity["mjcf_sha256"] = hashlib.sha256(Path(self.mjcf).read_bytes()).hexdigest()
        return identity


def _cache() -> dict:
    cache = getattr(_WORKER_CACHE, "robots", None)
    if cache is None:
        cache = _WORKER_CACHE.robots = {}
    return cache
