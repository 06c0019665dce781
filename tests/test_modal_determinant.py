"""modal.determinant: Delta of eqs. (29)-(36), |B| of eq. (25), and the normalised frequency function.

Independent references: the 6 x 6 matrix B typed in from the paper (``modal_oracle.b_matrix``), the scale
factor N^2 sigma^4 cosh(alpha) computed from the oracle's own roots, and (if mpmath is installed) a 40-digit
evaluation of both |B| and the coded eq. (29).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from _helpers import beams, mp_b_quantities
from hypothesis import given, settings
from hypothesis import strategies as st

from modal import BeamPropertyError
from modal.determinant import b_matrix, delta_explicit, delta_terms, det_b
from modal.roots import characteristic_roots

EPS = np.finfo(float).eps
WING = dict(EI=9.75e6, GJ=9.88e5, m=35.75, I_alpha=8.65, x_alpha=0.18, L=6.0)  # Banerjee (1999), section 3




def local_scale(f, half_window=6):
    """Running maximum of |f| over +-half_window neighbours: a magnitude scale that does not vanish at roots."""
    a = np.abs(np.asarray(f, dtype=float))
    pad = np.pad(a, half_window, mode="edge")
    return np.max(np.lib.stride_tricks.sliding_window_view(pad, 2 * half_window + 1), axis=-1)


def _alpha_omega(beam, alpha):
    """The omega [rad/s] at which the largest 'cosh' root equals alpha (alpha^4 ~ b c for b >> a^2; searched)."""
    lo, hi = 1e-9, 1e12
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if characteristic_roots(beam, mid).alpha[0] < alpha:
            lo = mid
        else:
            hi = mid
    return lo


def hadamard_scale(beam, w):
    """cosh(alpha) * prod_i ||row_i(B~)||, B~ = B with its cosh/sinh columns divided by cosh(alpha).

    |B| is affine in (cosh alpha, sinh alpha), so this bounds |B| (Hadamard's inequality) at its own order of
    magnitude; LU on B itself loses about exp(alpha) eps relative to it (cancellation cosh^2 - sinh^2).
    """
    r = characteristic_roots(beam, w)
    B = b_matrix(beam, w).copy()
    ch = np.cosh(r.alpha)
    B[..., :2] /= ch[..., None, None]
    return np.prod(np.linalg.norm(B, axis=-1), axis=-1) * ch, r


# ----------------------------------------------------------------------------------- the 6 x 6 matrix
@pytest.mark.parametrize("omega", [0.3, 49.6, 97.0, 250.0, 1000.0, 4000.0])
def test_b_matrix_is_eq_25_as_printed(omega, banerjee_wing, modal_oracle):
    B = b_matrix(banerjee_wing, np.array([omega]))[0]
    Bo, (al, be, ga) = modal_oracle.b_matrix(banerjee_wing, omega)
    r = characteristic_roots(banerjee_wing, omega)
    code = sorted([r.beta[0], r.gamma[0]])
    assert r.alpha[0] == pytest.approx(al, rel=1e-13) and code == pytest.approx(sorted([be, ga]), rel=1e-13)
    if not r.beta[0] == pytest.approx(be, rel=1e-13):  # labels of beta/gamma swapped: swap columns 3-4 and 5-6
        Bo = Bo[:, [0, 1, 4, 5, 2, 3]]
    np.testing.assert_allclose(B, Bo, rtol=1e-11, atol=1e-11 * np.abs(Bo).max())


def test_det_b_is_numpy_det_of_own_eq_25(banerjee_wing, modal_oracle):
    w = np.linspace(1.0, 900.0, 37)
    mine = np.array([np.linalg.det(modal_oracle.b_matrix(banerjee_wing, v)[0]) for v in w])
    had, _ = hadamard_scale(banerjee_wing, w)
    assert np.all(np.abs(det_b(banerjee_wing, w) - mine) <= 1e-11 * had)


# --------------------------------------------------------------------- |B| = alpha beta gamma Delta (29)
def test_identity_det_b_equals_abg_delta_wide_range(banerjee_wing, goland_wing):
    for beam in (banerjee_wing, goland_wing):
        w = np.concatenate([np.logspace(-6, 2, 40), np.linspace(100.0, _alpha_omega(beam, 12.0), 400)])
        had, r = hadamard_scale(beam, w)
        lhs = det_b(beam, w)
        rhs = r.alpha * r.beta * r.gamma * delta_explicit(beam, w)
        tol = 200 * EPS * np.maximum(1.0, np.exp(r.alpha)) * had
        assert np.all(np.abs(lhs - rhs) <= tol)
        # the identity is not trivially satisfied by a tiny scale: |B| is a sizeable part of it at low omega
        assert np.median(np.abs(lhs[:40]) / had[:40]) > 0.1


@settings(max_examples=40, deadline=None)
@given(beam=beams(), u=st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8))
def test_identity_det_b_equals_abg_delta_random_beams(beam, u):
    w_hi = _alpha_omega(beam, 12.0)
    w = w_hi * 10 ** (-6 * np.asarray(u))  # log-uniform over six decades below alpha = 12
    had, r = hadamard_scale(beam, w)
    lhs = det_b(beam, w)
    rhs = r.alpha * r.beta * r.gamma * delta_explicit(beam, w)
    tol = 200 * EPS * np.maximum(1.0, np.exp(r.alpha)) * had
    assert np.all(np.abs(lhs - rhs) <= tol)


def test_identity_in_high_precision_wide_range(banerjee_wing):
    """The coded eq. (29) (its Python source, run in mpmath) equals |B| / (alpha beta gamma) to 1e-32 relative."""
    mpmath = pytest.importorskip("mpmath")
    with mpmath.workdps(200):  # |B| cancels from cosh(alpha)^2 to cosh(alpha): ~2 alpha / ln(10) digits lost
        _identity_mp(mpmath, mpmath.mp, banerjee_wing)


def _identity_mp(mpmath, mp, beam):
    py_delta = getattr(delta_terms, "py_func", delta_terms)
    M = mp.mpf
    for w in (1e-4, 0.7, 49.6, 97.0, 333.3, 2000.0, 2e4, 3e5):
        al, be, ga, k, (Ch, Sh, Cb, Sb, Cg, Sg), B = mp_b_quantities(mp, beam, M(w))
        detB = mp.det(B)
        delta = py_delta(al, be, ga, k[0], k[1], k[2], Ch, Sh, Cb, Sb, Cg, Sg)
        # none of these omegas is near a natural frequency, so |B| itself is the scale
        assert abs(detB) > 0
        assert abs(detB - al * be * ga * delta) <= M(10) ** -32 * abs(detB), float(w)


# --------------------------------------------------------------------------- the normalised function
OMEGA_LOG = np.concatenate([[0.0], np.logspace(-8, 308, 1300), [np.finfo(float).max]])


@pytest.mark.parametrize("x_alpha", [0.18, -0.18, 0.0, 1e-9, 0.45])
def test_normalised_finite_and_zero_at_zero(x_alpha, banerjee_wing):
    beam = banerjee_wing.with_(x_alpha=x_alpha)
    for form in ("explicit", "numeric"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # see test_no_floating_point_warnings
            f = beam.determinant(OMEGA_LOG, form=form)
        assert f.shape == OMEGA_LOG.shape
        assert np.all(np.isfinite(f)), form
        assert f[0] == 0.0
        assert beam.determinant(0.0, form=form) == 0.0
        assert isinstance(beam.determinant(10.0, form=form), float)
        # no exact zeros away from omega = 0 up to ~1e40 rad/s (the function decays like omega^-2 at very high
        # omega and underflows to 0 only beyond ~1e155 rad/s)
        assert np.all(f[1:200] != 0.0)


@settings(max_examples=25, deadline=None)
@given(beam=beams(c_max=1.0))
def test_normalised_forms_agree_and_are_finite_random_beams(beam):
    w = np.concatenate([[0.0], np.logspace(-6, 300, 400)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fe = beam.determinant(w, form="explicit")
        fn = beam.determinant(w, form="numeric")
    assert np.all(np.isfinite(fe)) and np.all(np.isfinite(fn))
    assert fe[0] == fn[0] == 0.0
    scale = local_scale(np.maximum(np.abs(fe), np.abs(fn)))
    assert np.all(np.abs(fe - fn) <= 1e-11 * scale + 1e-300)


@pytest.mark.parametrize("which", ["banerjee", "goland", "uncoupled"])
def test_normalised_forms_agree_to_roundoff_dense(which, banerjee_wing, goland_wing):
    beam = {"banerjee": banerjee_wing, "goland": goland_wing, "uncoupled": banerjee_wing.with_(x_alpha=0.0)}[which]
    w = np.linspace(0.0, 12000.0, 24001)
    fe = beam.determinant(w)
    fn = beam.determinant(w, form="numeric")
    assert np.all(np.abs(fe - fn) <= 1e-12 * local_scale(fe, 20))


def test_normalised_is_delta_over_positive_scale(banerjee_wing, goland_wing, modal_oracle):
    """Normalised = Delta / (N^2 sigma^4 cosh alpha), N and sigma from the oracle's roots; raw finite range."""
    for beam in (banerjee_wing, goland_wing):
        w = np.concatenate([np.logspace(-4, 2, 60), np.linspace(100.0, _alpha_omega(beam, 600.0), 3000)])
        raw = delta_explicit(beam, w)
        assert np.all(np.isfinite(raw))
        scale = np.array([modal_oracle.delta_scale(beam, v) for v in w])
        norm = beam.determinant(w)
        err = np.abs(raw / scale - norm) / local_scale(norm)
        # round-off below ~9e3 rad/s; above, the two kappa formulas of characteristic_roots (used by the raw
        # form) and of the normalised kernel differ through the root error of the xfail test in
        # test_modal_roots.py (up to ~5e-10 here, near alpha ~ 110)
        assert np.all(err[w < 9e3] <= 1e-12)
        assert np.all(err <= 2e-9)
        # and so the signs agree wherever the function is not within round-off of a zero
        clear = np.abs(norm) > 1e-8 * local_scale(norm)
        assert np.array_equal(np.sign(norm[clear]), np.sign(raw[clear]))
        assert clear.mean() > 0.95


def test_raw_scalings(banerjee_wing, modal_oracle):
    """Both raw forms are the paper's Delta = |B| / (alpha beta gamma), checked against the oracle's own B of
    eq. (25) (typed in from the paper, numpy.roots for the cubic, shares no code with the package). Tolerance:
    LU of B is accurate to ~eps times the Hadamard bound of |B| (hadamard_scale); 1e-11 of it leaves room for
    the oracle's own LU and roots."""
    w = np.linspace(1.0, 900.0, 60)
    had, r = hadamard_scale(banerjee_wing, w)
    abg = r.alpha * r.beta * r.gamma
    ref = np.array([np.linalg.det(modal_oracle.b_matrix(banerjee_wing, v)[0]) for v in w])
    for form in ("explicit", "numeric"):
        raw = banerjee_wing.determinant(w, form=form, scaling="raw")
        assert np.all(np.abs(raw * abg - ref) <= 1e-11 * had), form
    assert banerjee_wing.determinant(0.0, scaling="raw") == 0.0
    assert banerjee_wing.determinant(np.array([0.0]), form="numeric", scaling="raw")[0] == 0.0


def test_raw_numeric_scalar_omega(banerjee_wing):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        v = banerjee_wing.determinant(10.0, form="numeric", scaling="raw")
        d = det_b(banerjee_wing, 10.0)
    r = characteristic_roots(banerjee_wing, 10.0)
    assert isinstance(v, float) and isinstance(d, float)
    assert v == pytest.approx(d / (r.alpha[0] * r.beta[0] * r.gamma[0]), rel=1e-15)
    assert banerjee_wing.determinant(0.0, form="numeric", scaling="raw") == 0.0


def test_b_matrix_scalar_shape(banerjee_wing):
    assert b_matrix(banerjee_wing, 10.0).shape == (6, 6)


def test_raw_undefined_for_x_alpha_zero(banerjee_wing):
    beam = banerjee_wing.with_(x_alpha=0.0)
    for form in ("explicit", "numeric"):
        with pytest.raises(BeamPropertyError, match="x_alpha"):
            beam.determinant(10.0, form=form, scaling="raw")
    for fn in (delta_explicit, det_b, b_matrix):
        with pytest.raises(BeamPropertyError):
            fn(beam, 10.0)


def test_continuous_through_x_alpha_zero(banerjee_wing):
    w = np.linspace(0.5, 5000.0, 4000)
    f0 = banerjee_wing.with_(x_alpha=0.0).determinant(w)
    scale = local_scale(f0, 20)
    for form in ("explicit", "numeric"):
        f9 = banerjee_wing.with_(x_alpha=1e-9).determinant(w, form=form)
        assert np.all(np.abs(f9 - f0) <= 1e-12 * scale)
    # the change is O(x_alpha^2) (Delta depends on x_alpha only through mu = m x^2 / I)
    d3 = np.abs(banerjee_wing.with_(x_alpha=1e-3).determinant(w) - f0)
    d4 = np.abs(banerjee_wing.with_(x_alpha=1e-4).determinant(w) - f0)
    ratio = np.max(d3) / np.max(d4)
    assert 80 < ratio < 120
    assert np.max(d3 / scale) < 1e-2


def test_even_in_x_alpha(banerjee_wing):
    w = np.linspace(0.0, 3000.0, 1201)
    for form in ("explicit", "numeric"):
        fp = banerjee_wing.determinant(w, form=form)
        fm = banerjee_wing.with_(x_alpha=-0.18).determinant(w, form=form)
        assert np.all(np.abs(fp - fm) <= 1e-13 * local_scale(fp))
    # the raw Delta contains k^2 ~ 1/x_alpha^2: even as well
    np.testing.assert_allclose(
        delta_explicit(banerjee_wing, w[1:]), delta_explicit(banerjee_wing.with_(x_alpha=-0.18), w[1:]), rtol=1e-12
    )


def test_sign_changes_of_normalised_are_natural_frequencies(banerjee_wing):
    w = np.linspace(1.0, 700.0, 7000)
    f = banerjee_wing.determinant(w)
    idx = np.nonzero(np.sign(f[:-1]) != np.sign(f[1:]))[0]
    # the six frequencies below 700 rad/s (independent mpmath roots of eq. 29, see test_modal_frequencies.py)
    ref = np.array([49.614724582195999, 97.03542595832545, 248.87356631597333, 355.58750495799528,
                    451.45496737895139, 610.31671131779074])
    assert idx.size == 6
    assert np.all((w[idx] <= ref) & (ref <= w[idx + 1]))


def test_shape_and_scalar_handling(banerjee_wing):
    w = np.array([[10.0, 20.0], [30.0, 40.0]])
    for form in ("explicit", "numeric"):
        out = banerjee_wing.determinant(w, form=form)
        assert out.shape == (2, 2)
        assert out[1, 0] == pytest.approx(banerjee_wing.determinant(30.0, form=form), rel=1e-15)


@pytest.mark.parametrize("kwargs", [dict(form="implicit"), dict(scaling="log"), dict(form="Explicit")])
def test_bad_form_or_scaling(kwargs, banerjee_wing):
    from modal import FrequencyRequestError

    with pytest.raises(FrequencyRequestError) as info:  # a ValueError, in the modal hierarchy
        banerjee_wing.determinant(10.0, **kwargs)
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


@pytest.mark.parametrize("omega, shown", [(-1.0, "-1.0"), (math.nan, "nan"), (math.inf, "inf"), ([1.0, -2.0], "-2.0"),
                                          (np.float64(-7.0), "-7.0"), ("fast", "'fast'")])
def test_bad_omega(omega, shown, banerjee_wing):
    from modal import FrequencyRequestError

    for form in ("explicit", "numeric"):
        with pytest.raises(FrequencyRequestError) as info:
            banerjee_wing.determinant(omega, form=form)
        assert f"got {shown}" in str(info.value) and "np." not in str(info.value)


def test_no_floating_point_warnings(banerjee_wing):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for form in ("explicit", "numeric"):
            banerjee_wing.determinant(OMEGA_LOG, form=form)
            banerjee_wing.with_(x_alpha=0.0).determinant(OMEGA_LOG, form=form)
