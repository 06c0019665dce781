"""The aerodynamic section of a uniform wing: semichord, elastic axis and air density.

``elastic_axis`` is Theodorsen's ``a``: the elastic axis lies ``a`` semichords aft of mid-chord, so ``-1 < a < 1``
keeps it inside the chord. Density comes either directly or from an ISA altitude (:mod:`aero.atmosphere`, the
one place that converts altitude to density).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from modal._validate import show as _shown  # the one formatter of user values in messages (no numpy reprs)

from .atmosphere import isa
from .errors import SectionError

__all__ = ["Section"]


def _number(value, name, unit):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, Real) or not math.isfinite(value):
        raise SectionError(f"{name} must be a finite number [{unit}], got {_shown(value)}")
    return float(value)


@dataclass(frozen=True)
class Section:
    """Uniform strip-theory section.

    Parameters
    ----------
    semi_chord : float
        Semichord b [m], > 0.
    elastic_axis : float
        Theodorsen's a: elastic axis position aft of mid-chord [semichords], -1 < a < 1.
    density : float, optional
        Air density [kg/m^3], > 0. Give this or ``altitude``.
    altitude : float, optional
        ISA geopotential altitude [m], -2000 to 84852; sets ``density``.
    """

    semi_chord: float
    elastic_axis: float
    density: float | None = None
    altitude: float | None = field(default=None)

    def __post_init__(self):
        set_ = object.__setattr__
        b = _number(self.semi_chord, "semi_chord", "m")
        if b <= 0:
            raise SectionError(f"semi_chord must be > 0 [m], got {b!r}")
        a = _number(self.elastic_axis, "elastic_axis", "semichords aft of mid-chord")
        if not -1.0 < a < 1.0:
            raise SectionError(
                f"elastic_axis must satisfy -1 < a < 1 [semichords aft of mid-chord] (inside the chord), got {a!r}"
            )
        if (self.density is None) == (self.altitude is None):
            raise SectionError(
                f"give exactly one of density [kg/m^3] or altitude [m]; got density={_shown(self.density)}, "
                f"altitude={_shown(self.altitude)}"
            )
        if self.altitude is not None:
            rho = isa(_number(self.altitude, "altitude", "m")).density
            set_(self, "altitude", float(self.altitude))
        else:
            rho = _number(self.density, "density", "kg/m^3")
            if rho <= 0:
                raise SectionError(f"density must be > 0 [kg/m^3], got {rho!r}")
        set_(self, "semi_chord", b)
        set_(self, "elastic_axis", a)
        set_(self, "density", rho)

    @property
    def chord(self) -> float:
        """Chord ``2 b`` [m]."""
        return 2.0 * self.semi_chord

    @property
    def e(self) -> float:
        """Distance of the elastic axis aft of the quarter chord, ``b (1/2 + a)`` [m]."""
        return self.semi_chord * (0.5 + self.elastic_axis)

    def with_(self, **changes) -> "Section":
        """A copy with some values changed (validated again)."""
        values = dict(semi_chord=self.semi_chord, elastic_axis=self.elastic_axis)
        if "altitude" in changes:
            values["altitude"] = changes.pop("altitude")
        elif "density" in changes:
            values["density"] = changes.pop("density")
        elif self.altitude is not None:
            values["altitude"] = self.altitude
        else:
            values["density"] = self.density
        values.update(changes)
        return Section(**values)
