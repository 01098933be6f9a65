"""One source, several compiled kernels: serial and parallel (``numba.prange`` over worlds), and variants
specialised on compile-time constants (:func:`specialise`)."""

from __future__ import annotations

import types
from collections.abc import Callable
from typing import Any

import numba as nb
from numba.core import event

from swarm_env._cache import compilation_started

__all__ = ["NO_ALLOCATION", "OPTIONS", "compile_twice", "specialise"]


class _CompileListener(event.Listener):
    """Tells :func:`swarm_env._cache.compilation_started` of each compilation (numba fires none for a cache load)."""

    def on_start(self, ev: event.Event) -> None:
        dispatcher = (ev.data or {}).get("dispatcher")
        compilation_started(getattr(dispatcher, "__qualname__", None) or getattr(dispatcher, "__name__", "a kernel"))

    def on_end(self, ev: event.Event) -> None:
        pass


# every kernel of the package is compiled after this module is imported (the simulator imports it)
event.register("numba:compile", _CompileListener())

OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "error_model": "numpy"}
#: Options of kernels that allocate nothing: no reference counting. Numba counts references to
#: every array a compiled function binds, atomically, and the per-drone helpers of the step
#: bind a dozen arrays each; without the counting the step runs about 20 % faster (measured,
#: identical results). Such a kernel must not create arrays (``np.empty``...).
NO_ALLOCATION: dict[str, Any] = {**OPTIONS, "_nrt": False}


def specialise(py_func: Callable[..., Any], name: str, constants: dict[str, Any]) -> types.FunctionType:
    """A copy of ``py_func`` named ``name`` that reads ``constants`` as its globals of those names.

    Numba freezes a global's value into the compiled code, and its dead-branch pruning drops the
    branches that such a constant decides *before* typing: an ``if TOUCHDOWN_ON:`` block with
    ``TOUCHDOWN_ON = 0`` is never typed nor compiled, nor is anything it calls. So a kernel whose
    models are switched by flags compiles, per set of flags, only the models that set turns on.
    For the pruning, a flag must be read as the global itself (``td_on = TOUCHDOWN_ON``, then
    ``if td_on:``), not through an expression (``td_on = TOUCHDOWN_ON and x`` is not constant).

    Each variant needs its own ``name``: numba caches a kernel by its qualified name and source,
    not by its globals' values.

    Args:
        py_func: the plain Python function (a dispatcher's ``py_func``).
        name: the copy's name and qualified name, unique per set of ``constants``.
        constants: global name -> value, over the function's module globals.

    Returns:
        The copy, to be given to ``numba.njit``.
    """
    assert isinstance(py_func, types.FunctionType)  # our own kernels, not user input
    # without constants, the module's own globals (not a copy: names bound later stay visible)
    scope = {**py_func.__globals__, **constants} if constants else py_func.__globals__
    func = types.FunctionType(py_func.__code__, scope, name, py_func.__defaults__, py_func.__closure__)
    func.__qualname__ = name
    func.__doc__ = py_func.__doc__
    return func


def compile_twice(
    py_func: Callable[..., Any],
    options: dict[str, Any] | None = None,
    parallel_globals: dict[str, Any] | None = None,
    serial_globals: dict[str, Any] | None = None,
) -> tuple[Any, Any]:
    """The serial and the parallel dispatcher of a kernel whose world loop is a ``prange``.

    ``prange`` is a plain ``range`` unless compiled with ``parallel=True``, so both run the
    same source and give the same results. Each gets its own name, so numba caches them apart.

    Args:
        py_func: the kernel's source, its world loop a ``prange``.
        options: numba options (default :data:`OPTIONS`).
        parallel_globals: globals that the parallel variant sees instead (e.g. a helper that is
            called rather than inlined into the ``prange`` body).
        serial_globals: likewise for the serial variant (e.g. a :func:`specialise` d helper).

    Returns:
        ``(serial, parallel)``.
    """
    assert isinstance(py_func, types.FunctionType)  # our own kernels, not user input
    out = []
    for suffix, parallel in (("", False), ("_parallel", True)):
        extra = parallel_globals if parallel else serial_globals
        func = specialise(py_func, py_func.__name__ + suffix, extra or {})
        out.append(nb.njit(parallel=parallel, **(OPTIONS if options is None else options))(func))
    return out[0], out[1]
