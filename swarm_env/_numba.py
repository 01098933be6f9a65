"""One source, two compiled kernels: serial and parallel (``numba.prange`` over worlds)."""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numba as nb

__all__ = ["compile_twice"]

OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}


def compile_twice(py_func: Callable[..., Any]) -> tuple[Any, Any]:
    """The serial and the parallel dispatcher of a kernel whose world loop is a ``prange``.

    ``prange`` is a plain ``range`` unless compiled with ``parallel=True``, so both run the
    same source and give the same results. Each gets its own name, so numba caches them apart.

    Returns:
        ``(serial, parallel)``.
    """
    assert isinstance(py_func, types.FunctionType)  # our own kernels, not user input
    out = []
    for suffix, parallel in (("", False), ("_parallel", True)):
        name = py_func.__name__ + suffix
        func = types.FunctionType(
            py_func.__code__, py_func.__globals__, name, py_func.__defaults__, py_func.__closure__
        )
        func.__qualname__ = name
        func.__doc__ = py_func.__doc__
        out.append(nb.njit(parallel=parallel, **OPTIONS)(func))
    return out[0], out[1]
