r"""The frequency equation of the cantilever: the explicit Delta of eqs. (29)-(36) and |B| of eq. (25).

Two forms of the same function of omega:

* ``explicit``: Delta as printed in eqs. (29)-(36), compiled (see :mod:`modal._jit`).
* ``numeric``: the 6 x 6 determinant of B, eq. (25), by LU factorisation, divided by ``alpha beta gamma``.
  As transcribed, ``|B| = alpha beta gamma Delta`` exactly (checked in the tests over wide ranges).

Two scalings (``scaling=``):

* ``"raw"``: the paper's Delta. It grows like ``cosh(alpha)`` and overflows near ``alpha = 710``, and it
  contains ``1/x_alpha^2`` through the k's of eq. (18), so it is undefined for ``x_alpha = 0``.
* ``"normalised"`` (default): ``Delta / (N^2 sigma^4 cosh(alpha))``, with
  ``sigma = sqrt(1 + alpha^2 + beta^2 + gamma^2)`` and ``N = sqrt(1 + k_alpha^2 + k_beta^2 + k_gamma^2) / |x_alpha|``
  written as ``||(b, b - alpha^4, b - beta^4, b - gamma^4)|| / (b |x_alpha|)``. Delta is homogeneous of
  degree 2 in the k's, of degree 4 in ``(alpha, beta, gamma)`` (trigonometric arguments aside) and affine in
  ``(cosh alpha, sinh alpha)``, so this is evaluated directly from ``k / N``, ``alpha / sigma``, ... and
  ``tanh alpha``, ``sech alpha``: a positive rescaling of Delta that is smooth in omega,
  finite for every finite omega, continuous in x_alpha through 0, and of the same sign as Delta. Its zeros
  are the natural frequencies, plus omega = 0 (``Delta(0) = 0``, section 2.1).
"""

from __future__ import annotations

import math

import numpy as np

from ._fastmath import sincos
from ._jit import njit, prange
from ._validate import show
from .errors import BeamPropertyError, FrequencyRequestError
from .roots import beam_constants, characteristic_roots, scaled_roots

__all__ = ["frequency_function", "delta_explicit", "det_b", "delta_terms"]

_FORMS = ("explicit", "numeric")
_SCALINGS = ("normalised", "raw")


@njit
def delta_terms(al, be, ga, ka, kb, kg, Ch, Sh, Cb, Sb, Cg, Sg, E=1.0):
    """Delta of eq. (29) from eqs. (30)-(36); with ``E = 1`` verbatim.

    ``al, be, ga`` are the polynomial factors alpha, beta, gamma; ``ka, kb, kg`` the k's of eq. (18) (or any
    common multiple of them); ``Ch, Sh, Cb, Sb, Cg, Sg`` the functions of eq. (26). ``E`` multiplies the
    sub-terms that contain neither ``Ch`` nor ``Sh`` (in lambda_1..3 and xi_1..3), so that
    ``delta_terms(..., Ch=1, Sh=tanh(alpha), ..., E=sech(alpha)) = Delta / cosh(alpha)`` exactly: Delta is
    affine in (cosh alpha, sinh alpha). The arguments are kept separate so that callers can scale each group.
    """
    mu1 = ka + kb  # eq. (30)
    mu2 = kb + kg
    mu3 = kg + ka
    v1 = ka - kb  # eq. (31)
    v2 = kb - kg
    v3 = kg - ka
    al2, be2, ga2 = al * al, be * be, ga * ga
    l1 = al2 * al2 * (kb * Cb - kg * Cg) * E  # eq. (32)
    l2 = be2 * be2 * (kg * Cg * E - ka * Ch)
    l3 = ga2 * ga2 * (kb * Cb * E - ka * Ch)
    x1 = al2 * ka * (be2 * Cb - ga2 * Cg) * E  # eq. (33)
    x2 = be2 * kb * (al2 * Ch + ga2 * Cg * E)
    x3 = ga2 * kg * (al2 * Ch + be2 * Cb * E)
    h1 = al2 * al * Sh * (be * kg * Sb * Cg - ga * kb * Cb * Sg)  # eq. (34), eta
    h2 = be2 * be * Sb * (ga * ka * Ch * Sg + al * kg * Sh * Cg)
    h3 = ga2 * ga * Sg * (al * kb * Sh * Cb + be * ka * Ch * Sb)
    e1 = al * be * kg * Cg * (al * be * Ch * Cb + ga2 * Sh * Sb)  # eq. (35), epsilon
    e2 = be * ga * ka * Ch * (al2 * Sb * Sg - be * ga * Cb * Cg)
    e3 = ga * al * kb * Cb * (al * ga * Ch * Cg + be2 * Sh * Sg)
    d1 = 2.0 * al2 * Ch * Cb * Cg * (ga2 * kb * kb + be2 * kg * kg)  # eq. (36)
    d2 = 2.0 * al * be * ga * kg * Sg * (al * kb * Ch * Sb + be * ka * Sh * Cb)
    d3 = 2.0 * be * ga2 * ka * Cg * (al * kb * Sh * Sb - be * ka * Ch * Cb)
    return (
        v2 * (l1 + h1 + x1)
        + v3 * (l2 + h2 - x2)
        - v1 * (l3 + h3 - x3)
        - mu1 * e1
        - mu2 * e2
        - mu3 * e3
        + d1
        + d2
        + d3
    )


# The normalised Delta in three stages, so that the array kernel can run each stage over a block of
# frequencies: independent iterations let the processor overlap the long dependency chain (roots -> square
# roots -> sines -> Delta) of successive frequencies, which one fused loop cannot (about 2x faster).
@njit
def _stage_roots(w, A, B, mu):
    sl, ah, bh, t1, t2, t3 = scaled_roots(w, A, B, mu)
    return sl * math.sqrt(t1), sl * math.sqrt(-t2), sl * math.sqrt(-t3), bh, t1, t2, t3


@njit
def _stage_trig(al, be, ga):
    Sb, Cb = sincos(be)
    Sg, Cg = sincos(ga)
    return Sb, Cb, Sg, Cg, math.exp(-al)


@njit
def _stage_delta(al, be, ga, bh, t1, t2, t3, Sb, Cb, Sg, Cg, e):
    # kappa = (b - s^2)/b up to the common positive factor b/N, so no 1/b (b/lam^2 underflows for
    # huge omega) and |kappa| <= 1 (Delta is homogeneous of degree 2 in the kappas)
    n1 = bh - t1 * t1
    n2 = bh - t2 * t2
    n3 = bh - t3 * t3
    inn = 1.0 / math.sqrt(bh * bh + n1 * n1 + n2 * n2 + n3 * n3)
    if ga < 1e150:
        isig = 1.0 / math.sqrt(1.0 + al * al + be * be + ga * ga)
    else:
        isig = 1.0 / math.hypot(1.0, math.hypot(al, math.hypot(be, ga)))
    e2 = e * e
    sech = 2.0 * e / (1.0 + e2)
    tanh = (1.0 - e2) / (1.0 + e2)
    return delta_terms(al * isig, be * isig, ga * isig, n1 * inn, n2 * inn, n3 * inn, 1.0, tanh, Cb, Sb, Cg, Sg, sech)


@njit
def normalised_delta(w, A, B, mu):
    """``Delta / (N^2 sigma^4 cosh alpha)`` (module docstring) at one frequency ``w`` [rad/s]; 0 at ``w = 0``."""
    if w <= 0.0:
        return 0.0
    al, be, ga, bh, t1, t2, t3 = _stage_roots(w, A, B, mu)
    Sb, Cb, Sg, Cg, e = _stage_trig(al, be, ga)
    return _stage_delta(al, be, ga, bh, t1, t2, t3, Sb, Cb, Sg, Cg, e)


_BLOCK = 256


@njit
def _normalised_block(w, A, B, mu, out, s0, s1, buf):
    """Stages of :func:`normalised_delta` over ``w[s0:s1]``, each in its own loop; ``buf`` is (12, _BLOCK)."""
    n = s1 - s0
    for j in range(n):
        wj = w[s0 + j]
        if wj <= 0.0:
            wj = 1.0  # any valid value; the result is set to Delta(0) = 0 below
        al, be, ga, bh, t1, t2, t3 = _stage_roots(wj, A, B, mu)
        buf[0, j], buf[1, j], buf[2, j], buf[3, j] = al, be, ga, bh
        buf[4, j], buf[5, j], buf[6, j] = t1, t2, t3
    for j in range(n):
        Sb, Cb, Sg, Cg, e = _stage_trig(buf[0, j], buf[1, j], buf[2, j])
        buf[7, j], buf[8, j], buf[9, j], buf[10, j], buf[11, j] = Sb, Cb, Sg, Cg, e
    for j in range(n):
        v = _stage_delta(
            buf[0, j], buf[1, j], buf[2, j], buf[3, j], buf[4, j], buf[5, j], buf[6, j],
            buf[7, j], buf[8, j], buf[9, j], buf[10, j], buf[11, j],
        )
        out[s0 + j] = v if w[s0 + j] > 0.0 else 0.0


@njit
def _normalised_serial(w, A, B, mu, out):
    buf = np.empty((12, _BLOCK))
    for s0 in range(0, w.shape[0], _BLOCK):
        _normalised_block(w, A, B, mu, out, s0, min(s0 + _BLOCK, w.shape[0]), buf)


@njit(parallel=True)
def _normalised_parallel(w, A, B, mu, out):
    nblocks = (w.shape[0] + _BLOCK - 1) // _BLOCK
    for k in prange(nblocks):
        buf = np.empty((12, _BLOCK))
        s0 = k * _BLOCK
        _normalised_block(w, A, B, mu, out, s0, min(s0 + _BLOCK, w.shape[0]), buf)


_PARALLEL_FROM = 300  # below this the thread start-up (~10 us) costs more than the second core saves


def _explicit_normalised(beam, w):
    flat = np.ascontiguousarray(w.ravel(), dtype=float)
    out = np.empty_like(flat)
    A, B, mu = beam_constants(beam)
    kernel = _normalised_parallel if flat.size >= _PARALLEL_FROM else _normalised_serial
    kernel(flat, A, B, mu, out)
    return out.reshape(w.shape)


def delta_explicit(beam, omega):
    """The paper's Delta, eq. (29), unscaled, at ``omega`` [rad/s] (x_alpha != 0; overflows near alpha = 710)."""
    _require_coupled(beam, "the raw Delta of eq. (29)")
    w = np.asarray(omega, dtype=float)
    r = characteristic_roots(beam, w)
    k = r.kappa / beam.x_alpha
    with np.errstate(over="ignore", invalid="ignore"):
        out = delta_terms(
            r.alpha, r.beta, r.gamma, k[0], k[1], k[2], np.cosh(r.alpha), np.sinh(r.alpha),
            np.cos(r.beta), np.sin(r.beta), np.cos(r.gamma), np.sin(r.gamma),
        )
    out = np.where(w == 0, 0.0, out)
    return out if np.ndim(omega) else float(out.reshape(-1)[0])


def b_matrix(beam, omega) -> np.ndarray:
    """The matrix B of eq. (25) at ``omega`` [rad/s], shape ``omega.shape + (6, 6)`` (x_alpha != 0)."""
    _require_coupled(beam, "B of eq. (25)")
    w = np.asarray(omega, dtype=float)
    r = characteristic_roots(beam, w)
    al, be, ga = r.alpha, r.beta, r.gamma
    ka, kb, kg = r.kappa / beam.x_alpha
    with np.errstate(over="ignore", invalid="ignore"):
        Ch, Sh = np.cosh(al), np.sinh(al)
    Cb, Sb, Cg, Sg = np.cos(be), np.sin(be), np.cos(ga), np.sin(ga)
    z, o = np.zeros_like(al), np.ones_like(al)
    rows = [
        [o, z, o, z, o, z],
        [z, al, z, be, z, ga],
        [ka, z, kb, z, kg, z],
        [-al**3 * Sh, -al**3 * Ch, -be**3 * Sb, be**3 * Cb, -ga**3 * Sg, ga**3 * Cg],
        [al**2 * Ch, al**2 * Sh, -be**2 * Cb, -be**2 * Sb, -ga**2 * Cg, -ga**2 * Sg],
        [al * ka * Sh, al * ka * Ch, -be * kb * Sb, be * kb * Cb, -ga * kg * Sg, ga * kg * Cg],
    ]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1)).reshape(w.shape + (6, 6))


def det_b(beam, omega):
    """|B| of eq. (25) by LU factorisation, unscaled, at ``omega`` [rad/s] (x_alpha != 0)."""
    w = np.asarray(omega, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.linalg.det(b_matrix(beam, w))
    return out if np.ndim(omega) else float(np.reshape(out, -1)[0])


def _numeric_normalised(beam, w):
    """``|B| / (alpha beta gamma N^2 sigma^4 cosh alpha)`` from a well-scaled 6 x 6 matrix.

    Rows 3 and 6 (the Psi conditions) use ``kappa_n = k / N`` in place of k; the sine columns are divided by
    their root; rows of derivative order d are divided by sigma^d and the determinant is multiplied back by
    sigma^3. For alpha >= 1 the (cosh, sinh) pair is replaced by the decaying pair
    (exp(-alpha xi), exp(-alpha (1 - xi))), whose determinant is ``(1 + exp(-2 alpha)) |B| / cosh(alpha)``.
    Rows are the six conditions of eqs. (23)-(24) in the order of eq. (25): H(0), H'(0), Psi(0),
    -H'''(1), H''(1), Psi'(1), with primes d/dxi.
    """
    r = characteristic_roots(beam, w)
    al, be, ga = r.alpha, r.beta, r.gamma
    ka, kb, kg = r.kappa_n
    sig = np.hypot(1.0, np.hypot(al, np.hypot(be, ga)))
    a1, b1, g1 = al / sig, be / sig, ga / sig  # scaled polynomial factors, <= 1
    z, o = np.zeros_like(al), np.ones_like(al)

    def trig_cols(rt, rs, kr):  # cos(rt xi) and sin(rt xi)/rt, rows divided by sigma^order
        C, S = np.cos(rt), np.sin(rt)
        cos_col = [o, z, kr, -(rs**3) * S, -(rs**2) * C, -rs * kr * S]
        sin_col = [z, o / sig, z, rs**2 * C / sig, -rs * S / sig, kr * C / sig]
        return cos_col, sin_col

    cb_col, sb_col = trig_cols(be, b1, kb)
    cg_col, sg_col = trig_cols(ga, g1, kg)
    big = al >= 1.0
    e = np.exp(-al)
    a_small = np.where(big, 0.0, al)
    Ch, Sh = np.cosh(a_small), np.sinh(a_small)
    a_safe = np.where(big, al, 1.0)
    # alpha < 1: cosh(al xi), sinh(al xi)/al
    c1_s = [o, z, ka, -(a1**3) * Sh, a1**2 * Ch, a1 * ka * Sh]
    c2_s = [z, o / sig, z, -(a1**2) * Ch / sig, a1 * Sh / sig, ka * Ch / sig]
    # alpha >= 1: exp(-al xi), exp(-al (1 - xi))/al
    c1_b = [o, -a1, ka, a1**3 * e, a1**2 * e, -a1 * ka * e]
    c2_b = [e / a_safe, e / sig, ka * e / a_safe, -(a1**2) / sig, a1 / sig, ka / sig]
    c1 = [np.where(big, bb, ss) for bb, ss in zip(c1_b, c1_s)]
    c2 = [np.where(big, bb, ss) for bb, ss in zip(c2_b, c2_s)]
    cols = [c1, c2, cb_col, sb_col, cg_col, sg_col]
    M = np.moveaxis(np.array(cols), (0, 1), (-1, -2))  # (..., row, col)
    with np.errstate(invalid="ignore", divide="ignore"):  # an exactly singular M gives sign 0
        sign, logdet = np.linalg.slogdet(M)  # log form: sigma^3 and the entries can over/underflow
    # [cosh, sinh/al] = [E1, E2/al] [[1/2, -1/(2 al)], [al e^al/2, e^al/2]], determinant e^al/2
    log_scale = 3.0 * np.log(sig) - np.where(big, np.log1p(e * e), np.log(Ch))
    with np.errstate(under="ignore"):
        out = sign * np.exp(np.where(sign == 0, -np.inf, logdet + log_scale))
    return np.where(w == 0, 0.0, out)


def _require_coupled(beam, what):
    if not beam.is_coupled:
        raise BeamPropertyError(
            f"{what} contains 1/x_alpha and is undefined for x_alpha = 0; use scaling='normalised' "
            "(continuous through x_alpha = 0) or the uncoupled equations (55) and (58)"
        )


def frequency_function(beam, omega, form: str = "explicit", scaling: str = "normalised"):
    """The frequency function of ``beam`` at ``omega`` [rad/s]: zero at the natural frequencies.

    Parameters
    ----------
    beam : CantileverBeam
        The beam.
    omega : float or array_like
        Circular frequencies [rad/s], >= 0.
    form : {"explicit", "numeric"}
        Eqs. (29)-(36), compiled; or |B| of eq. (25) by LU divided by ``alpha beta gamma``.
    scaling : {"normalised", "raw"}
        See the module docstring. ``"raw"`` is the paper's Delta (x_alpha != 0 only).

    Returns
    -------
    float or ndarray
        Same shape as ``omega``.
    """
    if form not in _FORMS:
        raise FrequencyRequestError(f"form must be one of {_FORMS}, got {show(form)}")
    if scaling not in _SCALINGS:
        raise FrequencyRequestError(f"scaling must be one of {_SCALINGS}, got {show(scaling)}")
    try:
        w = np.asarray(omega, dtype=float)
    except (TypeError, ValueError):
        raise FrequencyRequestError(f"omega must be finite numbers >= 0 [rad/s], got {show(omega)}") from None
    if np.any(~np.isfinite(w)) or np.any(w < 0):
        bad = w[~(np.isfinite(w) & (w >= 0))].ravel()[0]
        raise FrequencyRequestError(f"omega must be finite and >= 0 [rad/s], got {float(bad)!r} rad/s")
    if scaling == "raw":
        if form == "explicit":
            return delta_explicit(beam, omega)
        r = characteristic_roots(beam, w)
        with np.errstate(invalid="ignore", divide="ignore"):
            abg = (r.alpha * r.beta * r.gamma).reshape(w.shape)
            out = np.where(w == 0, 0.0, det_b(beam, w) / abg)
        return out if np.ndim(omega) else float(np.reshape(out, -1)[0])
    out = _explicit_normalised(beam, np.atleast_1d(w)) if form == "explicit" else _numeric_normalised(
        beam, np.atleast_1d(w)
    )
    return out.reshape(w.shape) if np.ndim(omega) else float(out.reshape(-1)[0])
