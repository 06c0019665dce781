"""The one place that decides whether scalar kernels are compiled.

numba compiles the scalar kernels of :mod:`modal.roots` and :mod:`modal.determinant` (see
docs/performance.md for why). Without numba the same functions run as plain Python: identical results,
about a thousand times slower, which keeps the package importable on a platform numba does not support.

A kernel compiles at its first call for a type signature, unless numba's on-disk cache holds it; in a new
environment the first ``modes`` spends about half a minute compiling. Each compile of a kernel made by
:func:`njit` that really happens (numba's ``numba:compile`` event fires on a cache miss only) is reported
through :mod:`modal.progress`: a status-line stage ``"compiling kernels once (cached for later runs):
<kernel>"`` (``roots._roots_array``: the module within this package) and, when it ends, one INFO record with
its time. A kernel loaded from the cache reports nothing, and costs nothing more.
"""

from __future__ import annotations

import logging
import sys
import weakref

_log = logging.getLogger(__name__)
#: the kernels made by :func:`njit`, whose compiles are reported (module docstring)
_KERNELS = weakref.WeakSet()

try:  # pragma: no cover - exercised by whichever branch the machine has
    from numba import njit as _njit
    from numba import prange

    HAVE_NUMBA = True

    def _compile(function, options):
        """``numba.njit(**options)(function)``; without a writable cache (numba finds no cache locator: a
        read-only install and no writable HOME or NUMBA_CACHE_DIR), the same without caching."""
        try:
            kernel = _njit(**options)(function)
        except RuntimeError as error:
            if not options.get("cache") or "no locator available" not in str(error):
                raise
            _log.debug("numba cannot cache %s (%s); compiling it without a cache", function.__qualname__, error)
            kernel = _njit(**{**options, "cache": False})(function)
        _KERNELS.add(kernel)
        return kernel

    def njit(*args, **kwargs):
        kwargs.setdefault("cache", True)
        kwargs.setdefault("nogil", True)
        # IEEE semantics for division by zero (as numpy), fused multiply-add and reciprocal division;
        # no reassociation, which would undo the cancellation-free orderings in the kernels
        kwargs.setdefault("error_model", "numpy")
        kwargs.setdefault("fastmath", {"nsz", "arcp", "contract", "afn"})
        if len(args) == 1 and callable(args[0]):
            return _compile(args[0], kwargs)
        if args:
            raise TypeError("modal._jit.njit takes the function alone, or keyword options only")
        return lambda function: _compile(function, kwargs)

except ImportError:  # pragma: no cover
    HAVE_NUMBA = False
    prange = range

    def njit(*args, **kwargs):
        if args and callable(args[0]) and len(args) == 1 and not kwargs:
            return args[0]
        return lambda f: f


#: the text of the status line while a kernel compiles
COMPILING = "compiling kernels once (cached for later runs)"


def _report_compiles() -> bool:
    """Register the report of the compiles (module docstring) with numba's event API; False where there is
    none (no numba, or a numba without ``numba.core.event``): then compiles are silent, and nothing else
    changes."""
    if not HAVE_NUMBA:
        return False
    try:
        from numba.core import event
    except ImportError:  # pragma: no cover
        return False
    from .progress import progress

    class CompileReport(event.Listener):
        """The outermost compile of a kernel made by :func:`njit` (the kernels it calls compile inside it, and
        inside its time)."""

        def __init__(self):
            self.depth, self.stage, self.name = 0, None, ""

        def on_start(self, event):
            self.depth += 1  # compiles hold numba's global compiler lock: one thread at a time
            if self.depth != 1:
                return
            try:
                kernel = event.data["dispatcher"]
                if kernel not in _KERNELS:  # another library's numba function
                    return
                module = kernel.py_func.__module__.removeprefix(__package__ + ".")  # short: a status line
                self.name = f"{module}.{kernel.py_func.__qualname__}"
                self.stage = progress(f"{COMPILING}: {self.name}", lines=False).__enter__()
            except Exception:  # noqa: BLE001 - a report must never break a compile
                self.stage = None

        def on_end(self, event):
            self.depth -= 1
            if self.depth != 0 or self.stage is None:
                return
            stage, self.stage = self.stage, None
            try:
                failed = sys.exc_info()  # the end of a compile left by an exception runs in its handling
                stage.__exit__(*failed)
                if failed[0] is None:
                    _log.info("compiled %s in %.1f s (once: numba caches it for later runs)", self.name,
                              stage.elapsed)
            except Exception:  # noqa: BLE001
                pass

    event.register("numba:compile", CompileReport())
    return True


REPORTS_COMPILES = _report_compiles()

__all__ = ["HAVE_NUMBA", "njit", "prange", "COMPILING", "REPORTS_COMPILES"]
