r"""Strip-theory unsteady loads (Theodorsen 1935) and generalised aerodynamic matrices on the exact modes.

Conventions (Theodorsen; Bisplinghoff, Ashley & Halfman 1955, ch. 5): time factor ``e^{i omega t}``, plunge
``h`` positive **down**, pitch ``alpha`` positive nose-up, ``a`` the elastic axis in semichords aft of mid-chord,
``C = C(k)``, ``k = omega b / V``. Lift ``L`` (positive up) and moment ``M`` about the elastic axis (nose-up)
per unit span::

    L = pi rho b^2 (h'' + V alpha' - b a alpha'') + 2 pi rho V b C (h' + V alpha + b (1/2 - a) alpha')
    M = pi rho b^2 (b a h'' - V b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha'')
        + 2 pi rho V b^2 (a + 1/2) C (h' + V alpha + b (1/2 - a) alpha')

For harmonic motion ``h = hbar e^{i omega t}`` these are ``L = pi rho b^3 omega^2 (L_h hbar/b + L_a abar)`` and
``M = pi rho b^4 omega^2 (M_h hbar/b + M_a abar)`` with::

    L_h = -1 + 2 i C / k                  L_a = a + i/k + 2 C / k^2 + 2 i C (1/2 - a) / k
    M_h = -a + 2 i C (a + 1/2) / k        M_a = 1/8 + a^2 - i (1/2 - a)/k + (a + 1/2)(2 C/k^2 + 2 i C (1/2 - a)/k)

The beam's ``H`` is positive up and ``Psi`` nose-up, so ``h = -H``, ``alpha = Psi``. The virtual work of the loads
on mode i, ``int (L H_i + M Psi_i) dy``, for motion in mode j gives the generalised aerodynamic force
``omega^2 A(k) q`` with the dimensionless matrix (mass-normalised modes)::

    A_ij(k) = pi rho b^4 int [ -L_h H_i H_j / b^2 + L_a H_i Psi_j / b - M_h Psi_i H_j / b + M_a Psi_i Psi_j ] dy

so the flutter equation is ``[K - omega^2 (M + A(k))] q = 0``. The four span integrals do not depend on k;
``A`` is assembled from them for any number of reduced frequencies at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import AeroInputError
from .theodorsen import theodorsen

__all__ = ["theodorsen_coefficients", "coefficient_parts", "coefficient_parts_k2", "GeneralisedAero", "section_loads"]


def coefficient_parts_k2(k, a, F, G):
    """``k^2`` times the real and imaginary parts of ``(L_h, L_a, M_h, M_a)``, ``C = F + i G``.

    Polynomial in k (no division), hence finite at ``k = 0``; pure arithmetic, so it serves numpy arrays and
    CasADi expressions alike. This is the single transcription of the module docstring's coefficients.
    Returns ``((Re, Im) of k^2 L_h, k^2 L_a, k^2 M_h, k^2 M_a)``.
    """
    r = 0.5 - a  # (1/2 - a)
    s = a + 0.5  # (a + 1/2)
    k2 = k * k
    Lh = (-k2 - 2.0 * G * k, 2.0 * F * k)
    La = (a * k2 + 2.0 * F - 2.0 * G * r * k, k + 2.0 * G + 2.0 * F * r * k)
    Mh = (-a * k2 - 2.0 * G * s * k, 2.0 * F * s * k)
    Ma = ((0.125 + a * a) * k2 + s * (2.0 * F - 2.0 * G * r * k), -r * k + s * (2.0 * G + 2.0 * F * r * k))
    return Lh, La, Mh, Ma


def coefficient_parts(k, a, F, G):
    """Real and imaginary parts of ``(L_h, L_a, M_h, M_a)`` (k > 0): :func:`coefficient_parts_k2` over ``k^2``."""
    k2 = k * k
    return tuple((re / k2, im / k2) for re, im in coefficient_parts_k2(k, a, F, G))


def _check_k(k, allow_zero=False):
    k = np.asarray(k, dtype=float)
    bad = ~np.isfinite(k) | ((k < 0) if allow_zero else (k <= 0))
    if np.any(bad):
        rule = ">= 0" if allow_zero else "> 0"
        raise AeroInputError(f"reduced frequency k must be finite and {rule} [-], got {float(k[bad].ravel()[0])!r}")
    return k


def theodorsen_coefficients(k, a, C=None):
    """``(L_h, L_a, M_h, M_a)`` of the module docstring at reduced frequencies ``k`` [-] (> 0), ``a`` [-].

    ``C`` [-] may be given (e.g. R. T. Jones' approximation); by default the exact C(k).
    """
    k = _check_k(k)
    C = theodorsen(k) if C is None else np.asarray(C)
    return tuple(re + 1j * im for re, im in coefficient_parts(k, a, C.real, C.imag))


def section_loads(section, k, speed, h, alpha, C=None):
    """Lift [N/m] (up) and moment [N m/m] (nose-up) per unit span for harmonic motion (module docstring).

    Parameters
    ----------
    section : Section
        Semichord, elastic axis and density.
    k : float
        Reduced frequency [-], > 0.
    speed : float
        Airspeed V [m/s], > 0.
    h : complex
        Plunge amplitude, positive down [m].
    alpha : complex
        Pitch amplitude, nose-up [rad].
    C : complex, optional
        Theodorsen's function at k (default: exact).
    """
    b, a, rho = section.semi_chord, section.elastic_axis, section.density
    if not (np.isfinite(speed) and speed > 0):
        raise AeroInputError(f"speed must be finite and > 0 [m/s], got {float(speed)!r}")
    k = _check_k(k)
    omega = k * speed / b
    Lh, La, Mh, Ma = theodorsen_coefficients(k, a, C)
    L = np.pi * rho * b**3 * omega**2 * (Lh * h / b + La * alpha)
    M = np.pi * rho * b**4 * omega**2 * (Mh * h / b + Ma * alpha)
    return L, M


@dataclass(frozen=True)
class GeneralisedAero:
    """Generalised aerodynamic matrices of a modal basis on a uniform strip-theory section.

    Attributes
    ----------
    section : Section
        The section.
    integrals : ndarray, (4, n, n)
        ``int H_i H_j dy`` [m/kg for mass-normalised modes, whose H is in 1/sqrt(kg) and Psi in
        1/(m sqrt(kg))], ``int H_i Psi_j dy`` [1/kg], ``int Psi_i H_j dy`` [1/kg], ``int Psi_i Psi_j dy``
        [1/(kg m)], by Gauss-Legendre quadrature of the basis's order.
    """

    section: object
    integrals: np.ndarray

    @classmethod
    def from_basis(cls, basis, section) -> "GeneralisedAero":
        """Span integrals of the modes of ``basis`` (a :class:`modal.basis.ModalBasis`) for ``section``."""
        from modal.basis import gauss_legendre

        xi, wi = gauss_legendre(basis.quadrature_order)
        L = basis.beam.L
        y = xi * L
        w = wi * L
        H, Psi = basis.evaluate(y)
        Ihh = (H * w) @ H.T
        Iha = (H * w) @ Psi.T
        Iah = Iha.T.copy()
        Iaa = (Psi * w) @ Psi.T
        ints = np.stack([Ihh, Iha, Iah, Iaa])
        ints.setflags(write=False)
        return cls(section, ints)

    @property
    def n(self) -> int:
        """Number of modes."""
        return self.integrals.shape[1]

    def Q(self, k) -> np.ndarray:
        """``k^2 A(k)`` [-] for ``k >= 0``, finite at ``k = 0`` (the quasi-steady aerodynamic stiffness there).

        The p-k method needs it: the aerodynamic force is ``omega^2 A(k) q = (V/b)^2 Q(k) q``. At ``k = 0``
        (``C = 1``) ``k^2 L_a -> 2``, ``k^2 M_a -> 2 (a + 1/2)`` and the plunge terms vanish.
        """
        k = _check_k(k, allow_zero=True)
        C = theodorsen(k)
        return self._assemble(coefficient_parts_k2(k, self.section.elastic_axis, C.real, C.imag))

    def _assemble(self, parts):
        s = self.section
        b, rho = s.semi_chord, s.density
        (Lh, La, Mh, Ma) = (np.asarray(re + 1j * im)[..., None, None] for re, im in parts)
        Ihh, Iha, Iah, Iaa = self.integrals
        return np.pi * rho * b**4 * (-Lh * Ihh / b**2 + La * Iha / b - Mh * Iah / b + Ma * Iaa)

    def A(self, k, C=None) -> np.ndarray:
        """``A(k)`` [-] (module docstring) for ``k > 0``; ``k`` scalar or array -> ``k.shape + (n, n)``, complex.

        ``C`` [-] may be given (e.g. R. T. Jones' approximation); by default the exact C(k).
        """
        k = _check_k(k)
        C = theodorsen(k) if C is None else np.asarray(C)
        return self._assemble(coefficient_parts(k, self.section.elastic_axis, C.real, C.imag))
