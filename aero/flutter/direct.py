r"""The direct flutter point: Newton (``casadi.rootfinder``) on the flutter equation itself.

Unknowns ``x = (V, omega, Re q, Im q)`` (2n + 2 reals), equations (:mod:`aero.flutter.model`, eq. F)::

    Re and Im of [Omega^2 - omega^2 (I + A(k))] q = 0,   k = omega b / V        (2n equations)
    Re q_r = 1, Im q_r = 0                                                      (normalisation)

where ``r`` is the largest component of the seed eigenvector (from the p-k sweep). ``A(k)`` is built from the
span integrals with Theodorsen's function in its CasADi form (:func:`aero.theodorsen.theodorsen_sx`), so the
whole residual is one CasADi expression and Newton gets an exact Jacobian. (Derivatives of the flutter point with
respect to the beam and section data, through the modes as well, are :mod:`aero.sensitivity`'s, by the implicit
function theorem on the assembled exact system.)

The solver is built once per model size (:class:`DirectFlutter`) and reused; a solve is a few Newton steps.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .._casadi import DeferredInterrupts
from ..errors import FlutterError
from ..strip import coefficient_parts
from ..theodorsen import theodorsen_sx
from dataclasses import replace

from .result import Crossing, FlutterResult

__all__ = ["DirectFlutter", "direct_flutter", "flutter_residual"]


def flutter_residual(x, P, n: int, ref: int):
    """The 2n + 2 residuals of the direct problem (module docstring) as CasADi expressions.

    ``P`` packs ``omega_n`` (n), ``Ihh, Iha, Iah, Iaa`` (n*n each, column-major), ``b``, ``a``, ``rho``.
    """
    V, w = x[0], x[1]
    qr, qi = x[2 : 2 + n], x[2 + n : 2 + 2 * n]
    wn = P[0:n]
    off = n
    Ihh, Iha, Iah, Iaa = (ca.reshape(P[off + i * n * n : off + (i + 1) * n * n], n, n) for i in range(4))
    b, a, rho = P[off + 4 * n * n], P[off + 4 * n * n + 1], P[off + 4 * n * n + 2]
    k = w * b / V
    F, G = theodorsen_sx(k)
    (LhR, LhI), (LaR, LaI), (MhR, MhI), (MaR, MaI) = coefficient_parts(k, a, F, G)
    c = np.pi * rho * b**4
    Ar = c * (-LhR * Ihh / b**2 + LaR * Iha / b - MhR * Iah / b + MaR * Iaa)
    Ai = c * (-LhI * Ihh / b**2 + LaI * Iha / b - MhI * Iah / b + MaI * Iaa)
    Dr = ca.diag(wn**2) - w**2 * (ca.DM.eye(n) + Ar)
    Di = -(w**2) * Ai
    res_r = ca.mtimes(Dr, qr) - ca.mtimes(Di, qi)
    res_i = ca.mtimes(Dr, qi) + ca.mtimes(Di, qr)
    scale = ca.fmax(1.0, ca.mmax(wn)) ** 2
    return ca.vertcat(res_r / scale, res_i / scale, qr[ref] - 1.0, qi[ref])


def pack_parameters(model) -> np.ndarray:
    """The parameter vector P of :func:`flutter_residual` for ``model``."""
    s = model.aero.section
    ints = [np.asarray(m).ravel(order="F") for m in model.aero.integrals]
    return np.concatenate([model.omega_n, *ints, [s.semi_chord, s.elastic_axis, s.density]])


class DirectFlutter:
    """A compiled Newton solver for the flutter point of ``n``-mode models (one per ``(n, ref)``)."""

    _cache: dict = {}

    def __init__(self, n: int, ref: int):
        with DeferredInterrupts():
            self._build(n, ref)

    def _build(self, n: int, ref: int):
        self.n, self.ref = n, ref
        x = ca.SX.sym("x", 2 * n + 2)
        P = ca.SX.sym("P", n + 4 * n * n + 3)
        g = flutter_residual(x, P, n, ref)
        self.residual = ca.Function("flutter_residual", [x, P], [g])
        self.rootfinder = ca.rootfinder(
            "flutter_point", "newton", self.residual,
            {"abstol": 1e-13, "abstolStep": 1e-15, "max_iter": 50, "error_on_fail": False},
        )

    @classmethod
    def get(cls, n: int, ref: int) -> "DirectFlutter":
        """The cached solver for ``n`` modes normalised on component ``ref``."""
        key = (n, ref)
        if key not in cls._cache:
            cls._cache[key] = cls(n, ref)
        return cls._cache[key]

    def solve(self, P, x0) -> tuple[np.ndarray, float]:
        """Newton from ``x0``; returns ``(x, residual norm)``. A Ctrl-C during the native call is delivered after it
        (:class:`aero._casadi.DeferredInterrupts`)."""
        with DeferredInterrupts():
            x = np.asarray(self.rootfinder(x0, P)).ravel()
            r = float(np.linalg.norm(np.asarray(self.residual(x, P)).ravel()))
        return x, r


def direct_flutter(model, seed: FlutterResult, tol: float = 1e-10) -> FlutterResult:
    """The flutter point of ``model`` by Newton on the flutter equation, seeded by a p-k (or k) result.

    Parameters
    ----------
    model : FlutterModel
        Generalised matrices.
    seed : FlutterResult
        A sweep result with a flutter point (its speed, frequency and eigenvector start Newton). A seed with no
        flutter is returned as a direct result saying so ("no flutter up to V_max").
    tol : float
        Required residual norm of the converged point [-].
    """
    if not seed.flutters:  # the seed's verdict ("no flutter up to speed_max" or "unstable below speed_min")
        return replace(seed, method="casadi", curves=None)
    q = np.asarray(seed.vector, dtype=complex)
    ref = int(np.argmax(np.abs(q)))
    q = q / q[ref]
    solver = DirectFlutter.get(model.n, ref)
    P = pack_parameters(model)
    x0 = np.concatenate([[seed.speed, seed.frequency], q.real, q.imag])
    x, r = solver.solve(P, x0)
    if not (np.all(np.isfinite(x)) and r <= tol and x[0] > 0 and x[1] > 0):
        raise FlutterError(
            f"direct flutter Newton did not converge from the {seed.method} seed V = {seed.speed:.6g} m/s "
            f"(residual {r:.2e} > {tol:.0e})"
        )
    V, w = float(x[0]), float(x[1])
    vec = x[2 : 2 + model.n] + 1j * x[2 + model.n :]
    vec = vec / vec[np.argmax(np.abs(vec))]
    part = np.abs(vec) ** 2 / np.sum(np.abs(vec) ** 2)
    k = w * model.semi_chord / V
    for a in (vec, part):
        a.setflags(write=False)
    j = seed.branch
    # the seed's onset crossing is replaced by the refined point; the others stay as the seed found them (each
    # says whether it was refined)
    point = Crossing(V, w, k, j, True, True)
    crossings = tuple(point if c.destabilising and c.branch == j and c.speed == seed.speed else c
                      for c in seed.crossings)
    return FlutterResult(
        "casadi", model.n, seed.speed_max, V, w, k, j, vec, part,
        crossings, None, seed.divergence_speed, r, speed_min=seed.speed_min,
        message=f"flutter at V = {V:.6f} m/s, omega = {w:.6f} rad/s (k = {k:.6f}), branch {j + 1} "
        f"({model.labels[j]})",
    )
