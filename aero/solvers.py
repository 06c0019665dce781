"""The names of the flutter solvers and of their verdicts: the one tuples every layer lists them from.

Kept free of numpy and the solvers themselves, so that the command line and the study schema can offer the
choices without loading them.
"""

from __future__ import annotations

__all__ = ["METHODS", "DEFAULT_METHOD", "STATUSES", "CRITICAL"]

#: the flutter solvers: direct CasADi Newton on the flutter equation, p-k sweep, k-method sweep
METHODS = ("casadi", "pk", "k")
#: the solver unless a study or the command line says otherwise
DEFAULT_METHOD = "casadi"
#: what a flutter search found: a flutter point in the range, a range that is stable throughout, or a range whose
#: lowest speed is already unstable (the instability lies below the range searched)
STATUSES = ("flutter", "no flutter up to speed_max", "unstable below speed_min")
#: the first instability with increasing speed (:attr:`aero.flutter.FlutterResult.critical`)
CRITICAL = ("flutter", "divergence")
