"""What a measurement ran on: the machine, the versions, the load.

Every figure the toolkit prints about time (the benchmark's ``step_us``, the benchmark
scripts' ratios) is quoted with this, since a figure without its machine says little.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path

#: The packages whose versions a measurement names.
PACKAGES = ("redundancy", "numpy", "pin", "numba", "crocoddyl", "proxsuite")


def cpu_model() -> str:
    """The processor's model name (Linux: ``/proc/cpuinfo``; else the platform's)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cores() -> int:
    """The cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def memory_gib() -> float | None:
    """The machine's memory [GiB], if known."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        return None


def versions() -> dict[str, str | None]:
    """The installed version of each of :data:`PACKAGES` (None if not installed)."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def machine() -> dict:
    """The machine, the versions and the load average (1, 5, 15 min), JSON-ready."""
    memory = memory_gib()
    return {
        "platform": platform.platform(),
        "cpu": cpu_model(),
        "cores": cores(),
        "memory_gib": None if memory is None else round(memory, 1),
        "python": platform.python_version(),
        "versions": versions(),
        "load_average": [round(v, 2) for v in os.getloadavg()]
        if hasattr(os, "getloadavg")
        else None,
    }


def describe(info: dict) -> str:
    """One line: cpu, cores, memory, platform, Python, load."""
    memory = f", {info['memory_gib']} GiB" if info.get("memory_gib") else ""
    load = info.get("load_average")
    load_text = f", load {load[0]:.1f}" if load else ""
    return (
        f"{info['cpu']}, {info['cores']} cores{memory}, {info['platform']}, "
        f"Python {info['python']}{load_text}"
    )
