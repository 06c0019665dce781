"""The thin CasADi layer: what every use of CasADi in :mod:`aero` needs and the physics code should not see.

Ctrl-C inside CasADi. CasADi's argument conversion calls back into Python (e.g. ``shape``) and clears any exception
raised there, so a ``KeyboardInterrupt`` raised by Python's SIGINT handler at that moment vanishes and the
computation goes on as if nothing had happened. Every CasADi call that can take long (building a system,
``nlpsol``, ``rootfinder``) therefore runs inside :class:`DeferredInterrupts`: SIGINT only sets a flag there,
and a pending interrupt is delivered after the call.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["DeferredInterrupts"]


class DeferredInterrupts:
    """Context in which SIGINT sets a flag instead of raising; :meth:`check` delivers a pending one.

    CasADi clears exceptions raised inside its native calls (module docstring), so the Python handler must not
    raise there. On :meth:`check` (after each CasADi call) and on exit, the previous handler is restored and a
    pending SIGINT is raised again with :func:`signal.raise_signal`, so it is handled exactly as it would have
    been without this context (``KeyboardInterrupt`` by default, nothing if SIGINT is ignored). Outside the main
    thread (where no handler can be installed), or when SIGINT is ignored or not handled from Python, it does
    nothing.
    """

    def __init__(self):
        self.pending = False
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            previous = signal.getsignal(signal.SIGINT)
            if previous not in (None, signal.SIG_IGN):
                self._previous = previous
                signal.signal(signal.SIGINT, self._flag)
        return self

    def _flag(self, signum, frame):
        self.pending = True

    def check(self):
        """Deliver a SIGINT received since the last check (raises ``KeyboardInterrupt`` by default)."""
        if self.pending:
            self._restore()
            self.pending = False
            signal.raise_signal(signal.SIGINT)

    def _restore(self):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def __exit__(self, *exc):
        self._restore()
        if self.pending:  # an interrupt outranks whatever else ended the block
            self.pending = False
            signal.raise_signal(signal.SIGINT)
        return False
