"""Exact natural frequencies and modes of a uniform cantilever coupled in bending and torsion.

After J. R. Banerjee, "Explicit frequency equation and mode shapes of a cantilever beam coupled in bending
and torsion", J. Sound Vib. 224(2) (1999) 267-281. SI units throughout; omega in rad/s.

This package imports only numpy and scipy (numba, when present, compiles its scalar kernels).
"""

from .beam import CantileverBeam
from .frequencies import MAX_MODES
from .errors import (
    BeamPropertyError,
    CertificationError,
    FrequencyRequestError,
    ModalError,
    StationError,
)

__all__ = [
    "CantileverBeam",
    "MAX_MODES",
    "ModalError",
    "BeamPropertyError",
    "FrequencyRequestError",
    "StationError",
    "CertificationError",
]
