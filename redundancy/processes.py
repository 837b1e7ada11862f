"""Child processes that end with their parent, however the parent dies.

The live viewer's meshcat server and a sweep's local workers both call these:
on Linux the kernel signals the child at its parent's death
(``prctl(PR_SET_PDEATHSIG)``); everywhere, the child also checks that it has
not been re-parented (its parent gone), since the kernel's signal is sent
when the *thread* that started the child ends and is missing off Linux.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

#: prctl's option number that sets the signal sent on the parent's death (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux only).

    Returns:
        True if the kernel accepted it, False where prctl is unavailable
        (then only a parent-watching check ends the process).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def parent_is_gone(parent_pid: int) -> bool:
    """True once this process is no longer the child of ``parent_pid`` (it was re-parented)."""
    return os.getppid() != parent_pid


__all__ = ["PR_SET_PDEATHSIG", "parent_is_gone", "set_parent_death_signal"]
