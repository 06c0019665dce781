r"""The flutter problem on mass-normalised exact modes, shared by every solver.

With modal coordinates ``q`` (generalised mass ``I``, stiffness ``Omega^2 = diag(omega_i^2)``) and the strip-theory
matrix ``A(k)`` of :mod:`aero.strip`, harmonic motion ``e^{i omega t}`` at airspeed ``V`` obeys::

    [ Omega^2 - omega^2 (I + A(k)) ] q = 0,        k = omega b / V.                      (F)

* k-method: add artificial structural damping ``Omega^2 (1 + i g)``; for a given k, ``(I + A(k)) q = Z Omega^2 q``
  with ``Z = (1 + i g) / omega^2``. Flutter where the required damping g of a branch crosses 0 upwards.
* p-k method: ``[p^2 I + Omega^2 - (V/b)^2 Q(k)] q = 0`` with ``Q = k^2 A`` and ``k = b Im(p) / V`` iterated
  to consistency for each mode; damping ``g = 2 Re(p) / Im(p)`` (positive: unstable, comparable with the
  k-method's g near g = 0, where both reduce to (F)).
* direct: (F) itself, for the unknowns ``V``, ``omega`` and the complex ``q`` with a normalisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..errors import FlutterInputError
from ..strip import GeneralisedAero

__all__ = ["FlutterModel"]


@dataclass(frozen=True)
class FlutterModel:
    """Structural and aerodynamic generalised matrices of one wing.

    Attributes
    ----------
    omega_n : ndarray, (n,)
        Natural frequencies [rad/s] (the generalised stiffness is ``diag(omega_n^2)``).
    aero : GeneralisedAero
        Span integrals and section.
    labels : tuple of str
        Mode names ("1st bending", ...).
    """

    omega_n: np.ndarray
    aero: GeneralisedAero
    labels: tuple

    @classmethod
    def from_basis(cls, basis, section) -> "FlutterModel":
        """The model of a :class:`modal.basis.ModalBasis` (mass-normalised) on ``section``."""
        if basis.normalization != "mass":
            raise FlutterInputError(f"the flutter model needs mass-normalised modes, got normalization = {basis.normalization!r}")
        return cls(np.asarray(basis.omega), GeneralisedAero.from_basis(basis, section), tuple(basis.labels()))

    @property
    def n(self) -> int:
        """Number of modes."""
        return self.omega_n.size

    @property
    def semi_chord(self) -> float:
        """b [m]."""
        return self.aero.section.semi_chord

    def k_eigen(self, k: float):
        """k-method eigenproblem at reduced frequency ``k`` [-]: returns ``(omega [rad/s], g [-], vectors)``.

        Eigenvalues with ``Re Z <= 0`` (no real frequency) give ``omega = nan``.
        """
        M = np.eye(self.n) + self.aero.A(k)
        Z, vec = scipy.linalg.eig(M, np.diag(self.omega_n**2))
        with np.errstate(invalid="ignore", divide="ignore"):
            omega = np.where(Z.real > 0, 1.0 / np.sqrt(np.where(Z.real > 0, Z.real, 1.0)), np.nan)
            g = Z.imag / Z.real
        return omega, g, vec

    def k_eigen_batch(self, ks):
        """:meth:`k_eigen` for many reduced frequencies at once: arrays (m, n), (m, n), (m, n, n).

        ``(I + A) q = Z Omega^2 q`` is solved as the standard problem ``Omega^-1 (I + A) Omega^-1 y = Z y``,
        ``q = Omega^-1 y``, which numpy factors for all k in one call.
        """
        ks = np.asarray(ks, dtype=float)
        inv = 1.0 / self.omega_n
        M = (np.eye(self.n) + self.aero.A(ks)) * inv[:, None] * inv[None, :]
        Z, y = np.linalg.eig(M)
        vec = y * inv[None, :, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            omega = np.where(Z.real > 0, 1.0 / np.sqrt(np.where(Z.real > 0, Z.real, 1.0)), np.nan)
            g = Z.imag / Z.real
        return omega, g, vec

    def pk_eigen(self, speed: float, k: float):
        """Roots ``p`` [1/s] (Im p >= 0) and vectors of ``p^2 I + Omega^2 - (V/b)^2 Q(k)`` at fixed k."""
        b = self.semi_chord
        D = (speed / b) ** 2 * self.aero.Q(k) - np.diag(self.omega_n**2)
        mu, vec = scipy.linalg.eig(D)
        p = np.sqrt(mu.astype(complex))
        p = np.where(p.imag < 0, -p, p)  # the root with Im p >= 0 (conjugates carry the same information)
        return p, vec
