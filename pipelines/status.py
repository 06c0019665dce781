r"""What ``aeromodal`` writes on stderr besides errors: the log, and the status line of a long stage.

:func:`configure` (:func:`pipelines.cli.main` calls it once per command) installs one :class:`StatusHandler` on
the root logger for the command's verbosity:

* ``-q``: errors only, no status line;
* default: warnings; on a terminal also the status line of the running stage (the records of
  :mod:`modal.progress`: ``"building 40 AIC matrices: 12/40 (12 built, 0 from the cache)"``), rewritten in
  place with ``\r`` and cleared when the stage ends;
* ``-v``: INFO too, which includes a start and an end line of each stage (its count and time); on a terminal
  the status line between them.

A stage is drawn once it has run :data:`DELAY` seconds (the many short ones, a cached table or a sweep's case,
never are), with its time, and drawn again while it runs. A log line clears the status line, is written on a
line of its own, and the status line is drawn again, so the two never mix. Not on a terminal (a pipe, a file, a
test's StringIO), nothing of the status line is written. Records of another process (a worker that inherited the
handler) never draw on this one's line. ``aeromodal bench`` shows no stages (they repeat inside what it times).

The handler only shows what the library reports; it changes no setting of any computation.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time

__all__ = ["configure", "command_log", "is_terminal", "PROGRESS_LOGGER", "FORMAT"]

#: :data:`modal.progress.LOGGER`, named here so that setting the verbosity imports nothing of the library
PROGRESS_LOGGER = "modal.progress"
#: the format of a log line on stderr
FORMAT = "aeromodal: %(levelname)s: %(message)s"
#: a stage is drawn once it has run this long [s]: the many short ones (a cached table, a sweep's case) never are
DELAY = 0.5
#: the least time between two draws for steps [s]
REDRAW_INTERVAL = 0.1
#: while a stage is drawn, it is drawn again this often [s] (its time goes on); None: only at its records
TICK = 0.5


def is_terminal(stream) -> bool:
    """Whether ``stream`` is a terminal (``isatty()`` true; False for a stream without one, or closed)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _columns(stream) -> int:
    """The width of the terminal of ``stream`` [characters]; $COLUMNS or 80 where it has none (a pty of size 0,
    a stream without a file)."""
    try:
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        columns = 0
    if columns > 0:
        return columns
    import shutil

    return shutil.get_terminal_size().columns or 80


class StatusHandler(logging.Handler):
    """The one handler of ``aeromodal``'s log on stderr (module docstring).

    The status line shows the innermost running stage once it has run :data:`DELAY` seconds, with its time;
    a thread draws it again every :data:`TICK` seconds while it runs (a stage without steps, such as a compile,
    still shows that it goes on), and the end of the last stage clears it at once.

    Parameters
    ----------
    stream : text stream
        Where to write (stderr).
    live : bool
        Draw the status line of the running stage (on a terminal).
    verbose : bool
        Write the INFO start and end records of the stages as lines (``-v``).
    """

    def __init__(self, stream, live: bool, verbose: bool = False):
        super().__init__()
        self.stream, self.live, self.verbose = stream, bool(live), bool(verbose)
        self.setFormatter(logging.Formatter(FORMAT))
        self._pid = os.getpid()
        self._active = {}  # task -> (its latest Status, time.monotonic() at its start); the innermost last
        self._shown = 0  # characters of the status line on the terminal now
        self._drawn = 0.0
        self._ticker = None
        self._stop = threading.Event()

    def emit(self, record):
        try:
            status = getattr(record, "status", None)
            if status is None:
                self._write_line(self.format(record))
                return
            if os.getpid() != self._pid:
                return
            if status.event == "end":
                self._active.pop(status.task, None)
            else:
                began = self._active.get(status.task, (None, time.monotonic() - status.elapsed))[1]
                self._active[status.task] = (status, began)
            if self.verbose and status.event != "step" and record.levelno >= logging.INFO:
                self._write_line(self.format(record))  # and the status line again
            elif self.live and self._active:
                self._draw(force=status.event != "step")
            elif self.live:
                self.clear()  # the last stage ended
            if self.live and self._active:
                self._tick()
        except RecursionError:  # as logging.StreamHandler
            raise
        except Exception:  # noqa: BLE001 - logging must never break the computation
            self.handleError(record)

    def _status_text(self) -> str:
        """The innermost stage that has run :data:`DELAY` seconds (an outer one while a new inner one is
        younger), in words with its time ("" if none)."""
        now = time.monotonic()
        shown = next(((s, now - t) for s, t in reversed(self._active.values()) if now - t >= DELAY), None)
        if shown is None:
            return ""
        status, age = shown
        words, clock = status.text if status.event == "start" else status.line(), f", {age:.0f} s"
        width = max(_columns(self.stream) - 1 - len(clock), 10)  # never wrap: \r goes back on one line only
        return (words if len(words) <= width else words[:width - 3] + "...") + clock

    def _draw(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._drawn < REDRAW_INTERVAL:
            return
        text = self._status_text()
        if text or self._shown:
            pad = " " * max(self._shown - len(text), 0)
            self.stream.write(f"\r{text}{pad}" + ("\r" if not text else ""))
            self.stream.flush()
        self._shown, self._drawn = len(text), now

    def _tick(self) -> None:
        """Start the thread that draws the running stage again every :data:`TICK` seconds (once)."""
        if self._ticker is not None or TICK is None:
            return

        stop = self._stop  # this thread's own: stop() gives the next thread a new one

        def run():
            while not stop.wait(TICK):
                self.acquire()
                try:
                    if self._active and os.getpid() == self._pid:
                        self._draw(force=True)
                except Exception:  # noqa: BLE001 - a stream gone: the computation goes on
                    pass
                finally:
                    self.release()

        self._ticker = threading.Thread(target=run, name="aeromodal-status", daemon=True)
        self._ticker.start()

    def clear(self) -> None:
        """Remove the status line from the terminal (the stages stay known, and the next draw shows them)."""
        if self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()
            self._shown = 0

    def _write_line(self, text: str) -> None:
        self.clear()
        self.stream.write(text + "\n")
        self.flush()
        if self.live and self._active:
            self._draw(force=True)

    def flush(self):
        try:
            self.stream.flush()
        except (AttributeError, ValueError, OSError):
            pass

    def stop(self) -> None:
        """Stop the drawing thread, clear the status line and forget the stages (at the end of a command; a
        stage that starts later draws again, from its records)."""
        self._stop.set()
        self._ticker = None
        self._stop = threading.Event()
        try:
            self.acquire()
            try:
                self.clear()
                self._active.clear()
            finally:
                self.release()
        except (ValueError, OSError):  # the stream is already gone
            pass

    def close(self):
        """:meth:`stop`, and close the handler (the stream stays open)."""
        self.stop()
        super().close()


def configure(verbosity: int, stream=None, stages: bool = True) -> StatusHandler:
    """Set up the log of one command and return its handler (module docstring).

    Parameters
    ----------
    verbosity : int
        -1 (``-q``: errors), 0 (warnings, and the status line on a terminal) or 1 (``-v``: INFO, the stages'
        start and end lines).
    stream : text stream, optional
        Where to write; default ``sys.stderr`` as it is now.
    stages : bool
        Show the stages at all (False: neither a status line nor their lines under ``-v``; the benchmarks,
        which repeat their stages inside what they time).

    The root logger gets this handler alone (the previous ones are detached, not closed: :func:`command_log`
    puts them back) and the level of the verbosity; the progress logger is opened down to its steps only for a
    status line, so that otherwise no step record is made at all.
    """
    stream = sys.stderr if stream is None else stream
    live = stages and verbosity >= 0 and is_terminal(stream)
    handler = StatusHandler(stream, live=live, verbose=verbosity > 0)
    root = logging.getLogger()
    for old in root.handlers[:]:
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(logging.INFO if verbosity > 0 else logging.ERROR if verbosity < 0 else logging.WARNING)
    level = logging.DEBUG if live else logging.NOTSET if stages else logging.WARNING
    logging.getLogger(PROGRESS_LOGGER).setLevel(level)
    return handler


@contextlib.contextmanager
def command_log(verbosity: int, stream=None, stages: bool = True):
    """The log of one command (:func:`configure`) for the duration of a ``with`` block, which yields the handler;
    at its end the status line is cleared and the logging set-up of before (the root logger's handlers and level,
    the progress logger's level) is back, so that a program calling ``pipelines.cli.main([...])`` keeps its own
    logging and no handler outlives the command with a stream that may be gone.

    Parameters
    ----------
    verbosity : int
        As for :func:`configure`: -1, 0 or 1 [-].
    stream : text stream, optional
        As for :func:`configure`.
    stages : bool
        As for :func:`configure`.
    """
    root, plog = logging.getLogger(), logging.getLogger(PROGRESS_LOGGER)
    handlers, level, plevel = root.handlers[:], root.level, plog.level
    handler = configure(verbosity, stream, stages)
    try:
        yield handler
    finally:
        handler.stop()  # no status line outlives the command
        root.removeHandler(handler)
        handler.close()
        for h in handlers:
            root.addHandler(h)
        root.setLevel(level)
        plog.setLevel(plevel)
