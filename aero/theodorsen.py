r"""Theodorsen's function ``C(k) = F(k) + i G(k)`` (Theodorsen 1935, NACA Report 496).

With the time factor ``e^{i omega t}`` and reduced frequency ``k = omega b / V``::

    C(k) = H1(k) / (H1(k) + i H0(k)),     H_n = H_n^{(2)} (Hankel functions of the second kind)

``C(0) = 1`` (quasi-steady) and ``C -> 1/2`` as ``k -> infinity``. Evaluation:

* ``1e-300 <= k <= 1``: the real Bessel functions, ``C = (J1 - i Y1) / (J1 + Y0 + i (J0 - Y1))`` (the scaled
  Hankel routine loses the imaginary part for k below about 1e-15).
* ``1 < k < 30``: exponentially scaled Hankel functions (``scipy.special.hankel2e``); the common factor
  ``e^{ik}`` cancels in the ratio.
* ``k >= 30``: Hankel's asymptotic expansion. With ``H_n(k) ~ sqrt(2/(pi k)) e^{-i(k - n pi/2 - pi/4)} S_n(k)``,
  ``S_n = sum_j (-i)^j a_j(n) / k^j``, ``a_j(n) = prod_{l=1..j} (4 n^2 - (2l - 1)^2) / (j! 8^j)``, the phases
  cancel and ``C = S_1 / (S_0 + S_1)``; 24 terms leave an error far below 1e-16 for k >= 30
  (``hankel2e`` loses about 1e-11 of G there).
* ``k < 1e-300``: the small-argument expansion ``C = 1 - (pi/2) k + i k (ln(k/2) + gamma_E)`` (Y1 would
  overflow), exact in double precision there.

The CasADi form (:func:`theodorsen_casadi`, :func:`theodorsen_sx`) is pure SX arithmetic: power series for
``k <= 2``, Chebyshev series in ``1/k`` for ``k > 2``, within ~6e-15 of C(k) (details in its docstring).

R. T. Jones' two-lag approximation (Jones 1940; Bisplinghoff, Ashley & Halfman 1955, eq. 5-312 with the
e^{i omega t} convention) is ``C(k) ~ 1 - 0.165 k/(k - 0.0455 i) - 0.335 k/(k - 0.3 i)``.
"""

from __future__ import annotations

import functools
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import hankel2e, j0, j1, y0, y1

from .errors import AeroInputError

if TYPE_CHECKING:  # casadi is imported on first use of the CasADi form only
    import casadi

__all__ = ["theodorsen", "theodorsen_jones", "theodorsen_casadi", "theodorsen_sx"]

_EULER_GAMMA = 0.57721566490153286061
_ASYMPTOTIC_FROM = 30.0
_TERMS = 24


def _hankel_coefficients(n: int) -> np.ndarray:
    """``(-i)^j a_j(n)`` of Hankel's expansion, j = 0 .. _TERMS-1."""
    out = np.empty(_TERMS, dtype=complex)
    a = 1.0
    for j in range(_TERMS):
        if j:
            a *= (4 * n * n - (2 * j - 1) ** 2) / (j * 8.0)
        out[j] = (-1j) ** j * a
    return out


_A0 = _hankel_coefficients(0)
_A1 = _hankel_coefficients(1)


def theodorsen(k):
    """Theodorsen's function C(k) [-] for reduced frequencies ``k >= 0`` [-] (array-like, vectorised).

    Parameters
    ----------
    k : float or array_like
        Reduced frequency ``omega b / V`` [-], finite and >= 0.

    Returns
    -------
    complex or ndarray of complex
        ``C(k) = F + i G``.
    """
    k_arr = np.asarray(k, dtype=float)
    if np.any(~np.isfinite(k_arr)) or np.any(k_arr < 0):
        bad = k_arr[~(np.isfinite(k_arr) & (k_arr >= 0))].ravel()[0]
        raise AeroInputError(f"reduced frequency k must be finite and >= 0 [-], got {float(bad)!r}")
    kk = np.atleast_1d(k_arr)
    out = np.empty(kk.shape, dtype=complex)
    low = (kk >= 1e-300) & (kk <= 1.0)
    if np.any(low):
        kl = kk[low]
        J0, J1, Y0, Y1 = j0(kl), j1(kl), y0(kl), y1(kl)
        out[low] = (J1 - 1j * Y1) / ((J1 + Y0) + 1j * (J0 - Y1))
    mid = (kk > 1.0) & (kk < _ASYMPTOTIC_FROM)
    if np.any(mid):
        km = kk[mid]
        h1 = hankel2e(1, km)
        h0 = hankel2e(0, km)
        out[mid] = h1 / (h1 + 1j * h0)
    big = kk >= _ASYMPTOTIC_FROM
    if np.any(big):
        inv = 1.0 / kk[big]
        s0 = np.zeros(inv.shape, dtype=complex)
        s1 = np.zeros(inv.shape, dtype=complex)
        for j in range(_TERMS - 1, -1, -1):  # Horner in 1/k
            s0 = s0 * inv + _A0[j]
            s1 = s1 * inv + _A1[j]
        out[big] = s1 / (s0 + s1)
    small = kk < 1e-300
    if np.any(small):
        ks = kk[small]
        with np.errstate(divide="ignore", invalid="ignore"):
            im = np.where(ks > 0, ks * ((np.log(np.where(ks > 0, ks, 1.0)) - np.log(2.0)) + _EULER_GAMMA), 0.0)
        out[small] = 1.0 - 0.5 * np.pi * ks + 1j * im
    return out.reshape(k_arr.shape) if k_arr.ndim else complex(out[0])


def theodorsen_jones(k):
    """R. T. Jones' two-lag approximation of C(k) [-] (module docstring); ``k`` [-] >= 0, array-like."""
    k = np.asarray(k, dtype=float)
    if np.any(~np.isfinite(k)) or np.any(k < 0):
        bad = k[~(np.isfinite(k) & (k >= 0))].ravel()[0]
        raise AeroInputError(f"reduced frequency k must be finite and >= 0 [-], got {float(bad)!r}")
    return 1.0 - 0.165 * k / (k - 0.0455j) - 0.335 * k / (k - 0.3j)


# --------------------------------------------------------------------------------------------- CasADi form
_SERIES_TO = 2.0  # k <= 2: power series; k > 2: Chebyshev series in t = 1/k on [0, 1/2]
_SERIES_TERMS = 15  # m = 0..14; the first omitted term is below 1e-24 at k = 2
_CHEB_DEGREE = 32  # last coefficients ~1e-16 (g) and ~1e-14 (f, data noise); see theodorsen_casadi
_TINY = 5e-324  # log argument floor (smallest subnormal): k ln k -> 0 at k = 0


def _c_minus_half_asymptotic(k):
    """``C(k) - 1/2 = (S_1 - S_0) / (2 (S_0 + S_1))`` from Hankel's expansion (k >= 30), without cancellation."""
    inv = 1.0 / np.asarray(k, dtype=float)
    s0 = np.zeros(inv.shape, dtype=complex)
    s1 = np.zeros(inv.shape, dtype=complex)
    d = np.zeros(inv.shape, dtype=complex)
    for j in range(_TERMS - 1, -1, -1):
        s0 = s0 * inv + _A0[j]
        s1 = s1 * inv + _A1[j]
        d = d * inv + (_A1[j] - _A0[j])  # a_0 = 1 for both: the difference series starts at 1/k
    return d / (2.0 * (s0 + s1))


@functools.lru_cache(maxsize=None)
def _casadi_coefficients():
    """Power-series coefficients (k <= 2) and Chebyshev coefficients of f, g (k > 2); see theodorsen_casadi."""
    fact = [Fraction(1)]
    harm = [Fraction(0)]
    for m in range(1, _SERIES_TERMS + 2):
        fact.append(fact[-1] * m)
        harm.append(harm[-1] + Fraction(1, m))
    ms = range(_SERIES_TERMS)
    j0c = [float((-1) ** m / fact[m] ** 2) for m in ms]
    r1c = [float((-1) ** m / (fact[m] * fact[m + 1])) for m in ms]
    q0c = [float((-1) ** (m + 1) * harm[m] / fact[m] ** 2) for m in ms]
    p1c = [float((-1) ** m * (harm[m] + harm[m + 1]) / (fact[m] * fact[m + 1])) for m in ms]
    n = _CHEB_DEGREE
    x = np.cos(np.pi * (np.arange(n + 1) + 0.5) / (n + 1))  # Chebyshev points of the first kind
    k = 1.0 / ((x + 1.0) / (2.0 * _SERIES_TO))  # t = (x + 1) / 4 in (0, 1/2)
    cm = np.where(k >= _ASYMPTOTIC_FROM, _c_minus_half_asymptotic(k), theodorsen(k) - 0.5)
    cf = np.polynomial.chebyshev.chebfit(x, k**2 * cm.real, n)  # f = k^2 (F - 1/2)
    cg = np.polynomial.chebyshev.chebfit(x, k * cm.imag, n)  # g = k G
    return tuple(j0c), tuple(r1c), tuple(q0c), tuple(p1c), tuple(cf), tuple(cg)


def _horner(coeffs, s):
    out = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        out = out * s + c
    return out


def _clenshaw(coeffs, x):
    b1, b2 = 0.0, 0.0
    for c in reversed(coeffs[1:]):
        b1, b2 = c + 2.0 * x * b1 - b2, b1
    return coeffs[0] + x * b1 - b2


def _theodorsen_expressions(k):
    """(F, G) as CasADi expressions of the symbol ``k`` (elementwise); the method of theodorsen_casadi."""
    import casadi as ca

    j0c, r1c, q0c, p1c, cf, cg = _casadi_coefficients()
    a = ca.fabs(k)
    # k <= 2. With s = k^2/4, L = ln(k/2) + gamma: J0 = sum j0c s^m, J1 = (k/2) sum r1c s^m,
    # (pi/2) Y0 = L J0 + sum q0c s^m, (pi/2) Y1 = L J1 - 1/k - (k/4) sum p1c s^m (DLMF 10.8.1), and
    # C = (J1 - i Y1) / ((J1 + Y0) + i (J0 - Y1)) with numerator and denominator times pi k / 2.
    low, high = a <= _SERIES_TO, a > _SERIES_TO  # both false only for NaN: NaN propagates
    # Each piece sees its argument clamped to its own range (if_else, not fmin/fmax, whose derivative is 1/2
    # at a tie), so the unused piece stays finite and its (zero-weighted) derivatives never make NaN.
    ks = ca.if_else(low, a, _SERIES_TO)
    s = 0.25 * ks * ks
    L = ca.log(ca.fmax(ks, _TINY)) + (_EULER_GAMMA - np.log(2.0))
    J0 = _horner(j0c, s)
    R1 = _horner(r1c, s)
    nr = np.pi * s * R1  # (pi k/2) J1
    ni = 1.0 + s * (_horner(p1c, s) - 2.0 * L * R1)  # -(pi k/2) Y1
    dr = nr + ks * (L * J0 + _horner(q0c, s))  # (pi k/2) (J1 + Y0)
    di = 0.5 * np.pi * ks * J0 + ni  # (pi k/2) (J0 - Y1)
    den = dr * dr + di * di
    F_low = (nr * dr + ni * di) / den
    G_low = (ni * dr - nr * di) / den
    # k > 2: F = 1/2 + t^2 f(t), G = t g(t), t = 1/k, f and g Chebyshev series on t in [0, 1/2].
    t = 1.0 / ca.if_else(high, a, _SERIES_TO)
    x = 2.0 * _SERIES_TO * t - 1.0
    F_high = 0.5 + t * t * _clenshaw(cf, x)
    G_high = t * _clenshaw(cg, x)
    F = ca.if_else(low, F_low, ca.if_else(high, F_high, np.nan))
    G = ca.sign(k) * ca.if_else(low, G_low, ca.if_else(high, G_high, np.nan))
    return F, G


@functools.lru_cache(maxsize=None)
def theodorsen_casadi() -> casadi.Function:
    """Theodorsen's function as a CasADi ``Function`` ``k -> (F, G)``, ``C(k) = F + i G`` [-] (pure SX).

    Built once (cached) from elementary operations only, so it has no callback and no free variables:
    it can be differentiated to any order, expanded, mapped (also with ``'thread'``) and code-generated.
    A 1 x N row of reduced frequencies gives 1 x N rows of F and G.

    Method (two pieces joined by ``if_else`` at ``k = 2``):

    * ``k <= 2``: the convergent power series of J0, J1, Y0, Y1 (DLMF 10.8.1, 15 terms in ``s = k^2/4``,
      coefficients from exact rational arithmetic) in ``C = (J1 - i Y1) / ((J1 + Y0) + i (J0 - Y1))``, with
      numerator and denominator multiplied by ``pi k / 2`` so that nothing overflows as ``k -> 0``:
      ``C(0) = 1`` exactly and ``C ~ 1 - (pi/2) k + i k (ln(k/2) + gamma_E)``.
    * ``k > 2``: ``F = 1/2 + t^2 f(t)``, ``G = t g(t)`` with ``t = 1/k``, where ``f = k^2 (F - 1/2)`` and
      ``g = k G`` are smooth in ``t`` on ``[0, 1/2]`` (Hankel's expansion); each is a Chebyshev series of
      degree 32 in ``x = 4 t - 1`` (Clenshaw), interpolating :func:`theodorsen` at the 33 Chebyshev points
      (``C - 1/2`` from the difference series ``(S_1 - S_0) / (2 (S_0 + S_1))`` for k >= 30, so ``f`` keeps
      its digits). Hence ``F -> 1/2`` and ``G -> -1/(8k)`` (``g(0) = -1/8`` to ~1e-15) as ``k -> inf``,
      and ``k = inf`` gives exactly ``(1/2, 0)``.

    Measured against mpmath (40 digits) on 11000 log-spaced and random points of ``k`` in [1e-6, 1e4], 1000
    of them in [1.5, 3] around the join: max ``|F - F_exact|`` 5.6e-16, max ``|G - G_exact|`` 1.3e-16, max
    ``|G / G_exact - 1|`` 5.6e-15 (the accuracy of :func:`theodorsen`, which the fit interpolates); the same
    holds from k = 1e-300 to 1e300. First derivatives by CasADi AD against the exact
    ``dC/dk = i (H0^2 - H0 H1 / k + H1^2) / (H1 + i H0)^2``: max ``|dF/dk / (dF/dk)_exact - 1|`` 2.5e-11 and
    ``|dG/dk / (dG/dk)_exact - 1|`` 1.2e-12, both just above the join at the end of the Chebyshev interval
    (elsewhere below 4e-12 and 1e-12). At ``k = 2`` the pieces agree to 2e-16 in value and 3e-13 in first
    derivative (the only discontinuity, at rounding level).

    Outside ``k > 0``: ``k = 0`` gives ``C = 1`` with both derivatives 0 (the one-sided ones are ``-pi/2``
    and ``-inf``); subnormal ``k`` is fine; negative ``k`` returns ``C(|k|)`` conjugated
    (``C(-k) = conj C(k)``, the transform of a real response), so F is even and G odd; ``k = inf`` gives
    ``(1/2, 0)`` and NaN gives NaN. CasADi cannot raise on bad input: callers that need a check must
    validate ``k`` themselves (as :func:`theodorsen` does).

    Returns
    -------
    casadi.Function
        ``theodorsen(k) -> (F, G)``, input ``k`` [-] (scalar; 1 x N evaluates N points), outputs ``F``,
        ``G`` [-].
    """
    import casadi as ca

    k = ca.SX.sym("k")
    F, G = _theodorsen_expressions(k)
    return ca.Function("theodorsen", [k], [F, G], ["k"], ["F", "G"])


def theodorsen_sx(k):
    """``(F, G)`` [-], the real and imaginary parts of C(k), as CasADi expressions of ``k`` [-].

    Applies :func:`theodorsen_casadi` elementwise: an SX ``k`` gives inlined SX expressions, an MX ``k``
    a call (or map) node, a number or array a ``casadi.DM``; the shape of ``k`` is kept.

    Parameters
    ----------
    k : casadi.SX, casadi.MX, casadi.DM, float or array_like
        Reduced frequency ``omega b / V`` [-], meant to be > 0 (see :func:`theodorsen_casadi` otherwise).

    Returns
    -------
    tuple
        ``(F, G)`` of the same type and shape as ``k`` (``casadi.DM`` for numeric input).
    """
    import casadi as ca

    if not isinstance(k, (ca.SX, ca.MX, ca.DM)):
        k = ca.DM(np.asarray(k, dtype=float))
    f = theodorsen_casadi()
    n1, n2 = k.shape
    if (n1, n2) == (1, 1):
        return tuple(f(k))
    if n1 * n2 == 0:
        return type(k)(n1, n2), type(k)(n1, n2)
    F, G = f.map(n1 * n2)(ca.reshape(k, 1, n1 * n2))
    return ca.reshape(F, n1, n2), ca.reshape(G, n1, n2)
