r"""The International Standard Atmosphere (ISO 2533:1975 / U.S. Standard Atmosphere 1976), 0-86 km.

The one place that turns an altitude into air density. Layers of constant lapse rate in geopotential
altitude ``h`` [m] (base altitude [m], base temperature [K], lapse rate [K/m])::

    0      288.15   -0.0065        32000  228.65  +0.0028        71000  214.65  -0.0020
    11000  216.65    0             47000  270.65   0
    20000  216.65   +0.0010        51000  270.65  -0.0028        top 84852 m

with ``p0 = 101325 Pa``, ``g0 = 9.80665 m/s^2``, ``R = 287.05287 J/(kg K)``. In a layer with lapse ``lam``
``p = p_b (T/T_b)^(-g0/(R lam))``, or ``p_b exp(-g0 (h - h_b)/(R T_b))`` if isothermal, and ``rho = p/(R T)``.
Sea level: ``rho = 1.225 kg/m^3``. The model is used from -2000 m (ISO 2533 tables) to 84852 m; outside it
raises :class:`~aero.errors.AtmosphereError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

from .errors import AtmosphereError

__all__ = ["isa", "ISAState", "MIN_ALTITUDE", "MAX_ALTITUDE"]

_G0 = 9.80665
_R = 287.05287
_LAYERS = (
    (0.0, 288.15, -0.0065),
    (11000.0, 216.65, 0.0),
    (20000.0, 216.65, 0.0010),
    (32000.0, 228.65, 0.0028),
    (47000.0, 270.65, 0.0),
    (51000.0, 270.65, -0.0028),
    (71000.0, 214.65, -0.0020),
)
MIN_ALTITUDE = -2000.0
MAX_ALTITUDE = 84852.0


def _layer_pressures():
    p = [101325.0]
    for (hb, Tb, lam), (hn, _, _) in zip(_LAYERS, _LAYERS[1:]):
        p.append(_pressure_in_layer(p[-1], hb, Tb, lam, hn))
    return tuple(p)


def _pressure_in_layer(pb, hb, Tb, lam, h):
    if lam == 0.0:
        return pb * math.exp(-_G0 * (h - hb) / (_R * Tb))
    T = Tb + lam * (h - hb)
    return pb * (T / Tb) ** (-_G0 / (_R * lam))


_PB = _layer_pressures()


@dataclass(frozen=True)
class ISAState:
    """Standard-atmosphere state at one altitude.

    Attributes
    ----------
    altitude : float
        Geopotential altitude [m].
    temperature : float
        [K].
    pressure : float
        [Pa].
    density : float
        [kg/m^3].
    speed_of_sound : float
        ``sqrt(1.4 R T)`` [m/s].
    """

    altitude: float
    temperature: float
    pressure: float
    density: float
    speed_of_sound: float


def isa(altitude: float) -> ISAState:
    """The ISA state at geopotential ``altitude`` [m], -2000 <= altitude <= 84852."""
    # any real number (numpy scalars included), never a bool; shown as a plain float, not as a numpy repr
    if isinstance(altitude, bool) or not isinstance(altitude, Real) or not math.isfinite(altitude):
        shown = altitude.item() if hasattr(altitude, "dtype") and hasattr(altitude, "item") else altitude
        raise AtmosphereError(f"altitude must be a finite number [m], got {shown!r}")
    h = float(altitude)
    if not MIN_ALTITUDE <= h <= MAX_ALTITUDE:
        raise AtmosphereError(
            f"altitude = {h!r} m is outside the standard atmosphere model ({MIN_ALTITUDE:g} m to {MAX_ALTITUDE:g} m)"
        )
    i = max(j for j, layer in enumerate(_LAYERS) if layer[0] <= h) if h >= 0.0 else 0
    hb, Tb, lam = _LAYERS[i]
    T = Tb + lam * (h - hb)
    p = _pressure_in_layer(_PB[i], hb, Tb, lam, h)
    return ISAState(h, T, p, p / (_R * T), math.sqrt(1.4 * _R * T))
