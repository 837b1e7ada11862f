"""A numba kernel's compiled entry point: its type dispatch done once, not at every call."""

from __future__ import annotations


def entry_point(kernel, *example):
    """``kernel``'s compiled entry for the types of ``example``: numba's type dispatch done once.

    Numba's dispatcher types every argument of every call (about a
    microsecond for a dozen arrays and tuples); the entry point of the
    specialization skips that. Every call through it must pass arguments of
    exactly the example's types: the entry point checks only that an array
    is one and its item size. An array of another dtype of that size is
    misread, one of more dimensions overruns the memory it is unpacked into,
    and one of another layout is read as if it had the example's. The callers
    in this package pass their own contiguous float64 arrays and Pinocchio's
    outputs, or check dtypes and dimensions and leave the layout to the
    kernel (:class:`~redundancy.simulation.compiled_step.CompiledStep`). If
    numba keyed the specialization otherwise, the dispatcher itself is
    returned; under ``NUMBA_DISABLE_JIT=1`` (the kernels run as Python, to
    debug them), the function.
    """
    kernel(*example)  # compiles, or loads from the cache, the specialization
    if not hasattr(kernel, "overloads"):
        return kernel
    signature = tuple(kernel.typeof_pyval(value) for value in example)
    compiled = kernel.overloads.get(signature)
    return kernel if compiled is None else compiled.entry_point
