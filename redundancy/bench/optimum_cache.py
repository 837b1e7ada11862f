"""Each path's optimum, stored on disk so that it is solved once.

The key is the SHA-256 of what the optimum depends on: the arm
(:meth:`~redundancy.studies.sweep.robot.RobotSpec.identity`, its URDF by hash), the path
(its start posture, kind and shape, not its name), the optimum's settings (its
simulation settings among them), the versions of the toolkit, Pinocchio and crocoddyl,
and a digest of the toolkit's own source (so a checkout that changed any of its code
solves again). A stored optimum whose key matches is the same problem solved by the same
code, so a second benchmark, or one with a new law, scores every law without solving it
again.

The store is a folder of ``<key>.json`` files, each written whole (a kill never leaves
half a file): by default ``$XDG_CACHE_HOME/redundancy/optima`` beside the compiled
kernels' cache, or the folder given (``--optimum-cache``).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from functools import cache
from pathlib import Path

from ..common.files import write_file
from ..common.finite import to_json
from ..exceptions import InvalidInput
from ..kernel_cache import user_cache_folder
from ..machine import versions
from .jobs import BenchContext, BenchJob

#: The packages whose versions enter the key.
VERSIONED = ("redundancy", "pin", "crocoddyl")


def default_cache_folder() -> Path:
    """``$XDG_CACHE_HOME/redundancy/optima`` (the platform's user cache folder)."""
    return user_cache_folder().parent / "optima"


@cache
def source_digest() -> str:
    """The SHA-256 of the package's Python source, file by file in a fixed order."""
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for file in sorted(package.rglob("*.py")):
        digest.update(file.relative_to(package).as_posix().encode() + b"\0")
        digest.update(file.read_bytes())
    return digest.hexdigest()


def optimum_key(context: BenchContext, job: BenchJob) -> str:
    """The SHA-256 (hex) of what the optimum of ``job``'s path depends on."""
    shape = job.path.shape()
    if job.path.samples is not None:  # the samples themselves, not the file they came from
        samples = job.path.samples
        shape["samples"] = hashlib.sha256(
            samples.times.tobytes() + samples.positions.tobytes()
        ).hexdigest()
        shape.pop("samples_file", None)
    installed = versions()
    identity = {
        "robot": context.robot_spec(job.robot).identity(),
        "q0": [float(v) for v in job.path.q0],
        "path": shape,
        "settings": asdict(context.optimum),
        "versions": {name: installed[name] for name in VERSIONED},
        "source": source_digest(),
    }
    text = json.dumps(identity, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


class OptimumCache:
    """The folder of stored optima.

    Args:
        folder: Where they are stored (created if missing).

    Raises:
        InvalidInput: On a folder that cannot be created or is a file.
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InvalidInput(
                f"--optimum-cache {self.folder}: cannot be used as a folder ({err.strerror})"
            ) from None

    def get(self, key: str) -> dict | None:
        """The stored optimum row of ``key``, or None (none stored, or unreadable)."""
        file = self.folder / f"{key}.json"
        try:
            entry = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return entry.get("row") if isinstance(entry, dict) and entry.get("key") == key else None

    def put(self, key: str, row: dict) -> None:
        """Store ``row`` (an optimum solved to its end, converged or not) under ``key``, whole."""
        write_file(self.folder / f"{key}.json", to_json({"key": key, "row": row}, "the optimum"))
