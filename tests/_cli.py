"""The command line run in-process, as the tests call it."""

from __future__ import annotations

import contextlib
import io

from pipelines.cli import main


def cli(*argv):
    """(exit status, stdout, stderr) of ``aeromodal *argv``, in-process (arguments as strings)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()
