"""The optional compiler boundary: numba's ``njit`` when the ``fast`` extra is installed.

Kernels in :mod:`.box_kernel`, :mod:`.step_rules` and :mod:`.timestep_kernel` are written
in the subset of Python and numpy that numba compiles. Without numba they run as plain
Python (correct, slower): the batch path still uses them, while the single-robot
``timestep`` method then uses its numpy reference loop instead (:mod:`.plan`).

Setting the environment variable ``STICKSLIP_NO_NUMBA=1`` disables numba even where
it is installed (to check the fallback).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

INSTALL_HINT = 'pip install "stickslip[fast]"'

try:  # pragma: no cover - depends on the environment
    if os.environ.get("STICKSLIP_NO_NUMBA", "") not in ("", "0"):
        raise ImportError("disabled by STICKSLIP_NO_NUMBA")
    import numba as _numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - depends on the environment
    _numba = None
    HAVE_NUMBA = False


def njit(func: F) -> F:
    """Compile ``func`` with numba (cached on disk) if available, else return it unchanged."""
    if _numba is None:
        return func
    return _numba.njit(cache=True, nogil=True)(func)  # type: ignore[no-any-return]


def njit_inline(func: F) -> F:
    """:func:`njit`, inlined into the kernels that call it (a small helper called per
    configuration, where a call's cost would show)."""
    if _numba is None:
        return func
    return _numba.njit(cache=True, nogil=True, inline="always")(func)  # type: ignore[no-any-return]


def njit_threads(func: F) -> F:
    """:func:`njit` with numba's ``prange`` loops run on its threads (``parallel``)."""
    if _numba is None:
        return func
    return _numba.njit(cache=True, nogil=True, parallel=True)(func)  # type: ignore[no-any-return]


prange = range if _numba is None else _numba.prange


def _plain(array: Any) -> Any:
    return array


if _numba is None:  # pragma: no cover - depends on the environment
    borrowed = _plain
else:
    from numba.core import cgutils as _cgutils
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def borrowed(typingctx, array):  # type: ignore[no-untyped-def]
        """``array`` (a compiled kernel's argument) without its reference count.

        Every slice of an array numba holds increments and later decrements the
        count of the memory it views, atomically: in the ``timestep`` kernel, whose
        per-copy rules take rows of one work array, that was 30% of its time (UR5,
        sampled with ``perf``). A view without the count (numba's null ``meminfo``)
        skips it. Valid only while the caller holds ``array``: the kernel applies it
        to its own arguments and never lets a view outlive the call.
        """
        if not isinstance(array, _types.Array):
            return None

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            view = context.make_array(signature.args[0])(context, builder, value=args[0])
            null = _cgutils.get_null_value(view.meminfo.type)
            view.meminfo = null
            view.parent = _cgutils.get_null_value(view.parent.type)
            return view._getvalue()

        return array(array), codegen


@contextmanager
def use_threads(n: int) -> Iterator[int]:
    """Within the block, numba's parallel loops use ``n`` threads (at most the ones it
    started; yields how many); the caller's own setting is restored after."""
    if _numba is None:
        yield 1
        return
    previous = _numba.get_num_threads()
    n = max(1, min(int(n), _numba.config.NUMBA_NUM_THREADS))
    _numba.set_num_threads(n)
    try:
        yield n
    finally:
        _numba.set_num_threads(previous)


def threading_layer() -> str | None:
    """The threading layer numba's parallel loops run on (None before the first one)."""
    if _numba is None:
        return None
    try:
        return str(_numba.threading_layer())
    except ValueError:  # no parallel function has run yet
        return None


def python_version(func: Any) -> Any:
    """The plain-Python function behind a kernel (itself without numba)."""
    return getattr(func, "py_func", func)
