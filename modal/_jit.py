"""The one place that decides whether scalar kernels are compiled.

numba compiles the scalar kernels of :mod:`modal.roots` and :mod:`modal.determinant` (see
docs/performance.md for why). Without numba the same functions run as plain Python: identical results,
about a thousand times slower, which keeps the package importable on a platform numba does not support.
"""

from __future__ import annotations

import logging

_log = logging.getLogger(__name__)

try:  # pragma: no cover - exercised by whichever branch the machine has
    from numba import njit as _njit
    from numba import prange

    HAVE_NUMBA = True

    def _compile(function, options):
        """``numba.njit(**options)(function)``; without a writable cache (numba finds no cache locator: a
        read-only install and no writable HOME or NUMBA_CACHE_DIR), the same without caching."""
        try:
            return _njit(**options)(function)
        except RuntimeError as error:
            if not options.get("cache") or "no locator available" not in str(error):
                raise
            _log.debug("numba cannot cache %s (%s); compiling it without a cache", function.__qualname__, error)
            return _njit(**{**options, "cache": False})(function)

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


__all__ = ["HAVE_NUMBA", "njit", "prange"]
