"""Progress of long computations, reported through :mod:`logging`: silent unless someone listens.

A long stage of the library (the first compile of a kernel, the AIC matrices of a doublet-lattice table, the
stages of a flutter analysis, the columns of a sensitivity system) runs inside a :class:`progress` context,
which logs on the logger ``modal.progress`` (:data:`LOGGER`):

* its start and its end at INFO (``"building 40 AIC matrices ..."``, ``"building 40 AIC matrices: 40/40 in
  25.1 s"``), unless the stage asks for ``lines=False`` (then at DEBUG);
* each step at DEBUG (``"building 40 AIC matrices: 12/40"``).

Every record carries a :class:`Status` in its ``status`` attribute (logging's ``extra=``), which a renderer
reads (``aeromodal`` draws it as a status line on a terminal: :mod:`pipelines.status`). Logging configured
nowhere, as in a library caller's program, shows nothing (the ``modal`` logger's effective level is WARNING);
nothing here stores a setting, and nothing a stage computes depends on whether anyone listens. The steps cost
a level check when nobody does.

This module imports only the standard library.
"""

from __future__ import annotations

import itertools
import logging
import time
from dataclasses import dataclass

__all__ = ["LOGGER", "Status", "progress"]

#: the logger every progress record goes to
LOGGER = "modal.progress"
_log = logging.getLogger(LOGGER)
_ids = itertools.count(1)


@dataclass(frozen=True)
class Status:
    """Where a stage is, as a progress record carries it (its ``status`` attribute).

    Attributes
    ----------
    task : int
        Identifies the stage (unique in the process); nested stages have their own.
    event : str
        ``"start"``, ``"step"`` or ``"end"``.
    text : str
        What the stage does, e.g. ``"building 40 AIC matrices"``.
    done : int
        Steps done [-].
    total : int or None
        Steps of the stage [-] (None: not counted).
    detail : str
        What the latest step said ("" if nothing), e.g. ``"12 built, 0 from the cache"``.
    elapsed : float
        Time since the start [s].
    failed : bool
        True on the end of a stage left by an exception (an error or an interrupt).
    """

    task: int
    event: str
    text: str
    done: int = 0
    total: int | None = None
    detail: str = ""
    elapsed: float = 0.0
    failed: bool = False

    def line(self) -> str:
        """The status in words: ``text ...`` at the start, ``text: done/total (detail)`` at a step, with ``in
        T s`` (or ``stopped at done/total ... after T s``) at the end."""
        count = f"{self.done}/{self.total}" if self.total is not None else ""
        detail = f"({self.detail})" if self.detail else ""
        if self.event == "start":
            return f"{self.text} ..."
        if self.event == "end" and self.failed:
            what = [f"stopped at {count}" if count else "stopped", detail, f"after {self.elapsed:.1f} s"]
        elif self.event == "end":
            what = [count, detail, f"in {self.elapsed:.1f} s"]
        else:
            what = [count, detail]
        what = " ".join(p for p in what if p)
        return f"{self.text}: {what}" if what else self.text


class progress:
    """A stage that reports its start, its steps and its end (module docstring); a context manager.

    Parameters
    ----------
    text : str
        What the stage does, e.g. ``"building 40 AIC matrices"``.
    total : int, optional
        The number of steps [-], if counted.
    lines : bool
        Log the start and the end at INFO (a start and an end line under ``aeromodal -v``); False: at DEBUG,
        for a renderer's status line only.

    Examples
    --------
    >>> with progress("building 3 matrices", total=3) as p:
    ...     for i in range(3):
    ...         p.step(i + 1)
    """

    def __init__(self, text: str, total: int | None = None, lines: bool = True):
        self.text, self.total = str(text), None if total is None else int(total)
        self.level = logging.INFO if lines else logging.DEBUG
        self.task, self.done, self.detail = next(_ids), 0, ""
        self.started = None  # time.perf_counter() at the start [s]

    def _emit(self, level, event, failed=False):
        if _log.isEnabledFor(level):
            status = Status(self.task, event, self.text, self.done, self.total, self.detail,
                            self.elapsed, failed)
            _log.log(level, "%s", status.line(), extra={"status": status})

    def __enter__(self) -> "progress":
        self.started = time.perf_counter()
        self._emit(self.level, "start")
        return self

    @property
    def elapsed(self) -> float:
        """Time since the start [s] (0 before it)."""
        return 0.0 if self.started is None else time.perf_counter() - self.started

    def step(self, done: int | None = None, detail: str | None = None) -> None:
        """One step: ``done`` steps done [-] (default one more than before) and what to say about it."""
        self.done = self.done + 1 if done is None else int(done)
        if detail is not None:
            self.detail = str(detail)
        self._emit(logging.DEBUG, "step")

    def __exit__(self, kind, value, traceback) -> None:
        self._emit(self.level, "end", failed=kind is not None)
