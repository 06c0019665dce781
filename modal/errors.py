"""Domain errors of the modal layer.

Every error raised for bad input subclasses a built-in (``ValueError`` for values a user gave,
``ArithmeticError`` for a numerical procedure that could not certify its answer), so callers can catch
either the specific class or the built-in. Messages name the parameter, its value and the rule, in one line.
"""

from __future__ import annotations

__all__ = [
    "ModalError",
    "BeamPropertyError",
    "FrequencyRequestError",
    "StationError",
    "CertificationError",
]


class ModalError(Exception):
    """Base class of every error raised by :mod:`modal`."""


class BeamPropertyError(ModalError, ValueError):
    """A beam property is non-physical (non-positive rigidity, c <= 0, non-finite value, ...)."""


class FrequencyRequestError(ModalError, ValueError):
    """A request for frequencies or modes is ill-posed (n < 1, omega_max <= 0, both or neither given, more than
    :data:`modal.MAX_MODES` frequencies, an unknown form or scaling, a frequency < 0 or not finite)."""


class StationError(ModalError, ValueError):
    """A span station lies outside the beam, 0 <= y <= L."""


class CertificationError(ModalError, ArithmeticError):
    """The roots found from Delta disagree with the Wittrick-Williams count and could not be reconciled."""
