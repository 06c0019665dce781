"""modal.shapes: eq. (37)/(38) mode ratios, eqs. (45)-(46) shapes, and the stable null-space form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modal.roots import characteristic_roots
from modal.shapes import evaluate, explicit_ratios, explicit_shape, numeric_ratios, stable_coefficients


@pytest.fixture(scope="module")
def wing_omega(banerjee_wing):
    return banerjee_wing.natural_frequencies(12).omega


def _paper_args_from_oracle(modal_oracle, beam, omega):
    """alpha, beta, gamma, k's of eq. (18) and the functions of eq. (26), all from the oracle (labels: beta <= gamma)."""
    al, be, ga, a, b, c = modal_oracle.cubic_roots(beam, omega)
    ka, kb, kg = modal_oracle.ks(beam, al, be, ga, b)
    return al, be, ga, ka, kb, kg, math.cosh(al), math.sinh(al), math.cos(be), math.sin(be), math.cos(ga), math.sin(ga)


def test_explicit_ratios_eq_38_solve_eq_37(banerjee_wing, wing_omega, modal_oracle):
    """Eq. (38) as coded, fed with the oracle's quantities, solves the oracle's eq. (37) (first 6 modes)."""
    for w in wing_omega[:6]:
        args = _paper_args_from_oracle(modal_oracle, banerjee_wing, w)
        R = np.array([float(v) for v in explicit_ratios(*args)])
        B, _ = modal_oracle.b_matrix(banerjee_wing, w)
        # eq. (37): rows 1-5 of eq. (25) with A_1 = 1 moved to the right-hand side
        R_own = np.linalg.solve(B[:5, 1:], -B[:5, 0])
        np.testing.assert_allclose(R, R_own, rtol=0, atol=1e-10 * np.abs(R_own).max())
        # and the sixth condition (Psi'(1) = 0, not used by eq. 37) holds because omega is a natural frequency
        A = np.concatenate([[1.0], R_own])
        assert abs(B[5] @ A) <= 1e-10 * np.abs(B[5]).max() * np.abs(A).max()


def test_explicit_ratios_vs_numeric_ratios(banerjee_wing, wing_omega):
    r = characteristic_roots(banerjee_wing, wing_omega[:6])
    args = (r.alpha, r.beta, r.gamma, *r.kappa, np.cosh(r.alpha), np.sinh(r.alpha), np.cos(r.beta), np.sin(r.beta),
            np.cos(r.gamma), np.sin(r.gamma))
    Re = np.stack(explicit_ratios(*args), axis=-1)
    Rn = numeric_ratios(banerjee_wing, wing_omega[:6])
    assert Rn.shape == (6, 5)
    scale = np.abs(Rn).max(axis=1, keepdims=True)
    assert np.all(np.abs(Re - Rn) <= 1e-10 * scale)
    # eq. (38) is homogeneous of degree 0 in the k's: passing k = kappa / x_alpha gives the same ratios
    k = r.kappa / banerjee_wing.x_alpha
    Rk = np.stack(explicit_ratios(r.alpha, r.beta, r.gamma, *k, *args[6:]), axis=-1)
    assert np.all(np.abs(Rk - Re) <= 1e-13 * scale)


def _fit(a, b):
    """Least-squares factor t minimising ||t a - b||."""
    return float(np.vdot(a, b) / np.vdot(a, a))


def test_explicit_shape_vs_stable_first_ten_modes(banerjee_wing, wing_omega):
    xi = np.linspace(0.0, 1.0, 241)
    He, Pe = explicit_shape(banerjee_wing, wing_omega[:10], xi)
    modes = stable_coefficients(banerjee_wing, wing_omega[:10])
    Hs, Ps = evaluate(modes, xi)
    for i in range(10):
        # one factor for both H and Psi: this also checks the coupling ratios k of eq. (17)-(18)
        t = _fit(np.concatenate([He[i], Pe[i]]), np.concatenate([Hs[i], Ps[i]]))
        assert np.abs(t * He[i] - Hs[i]).max() <= 1e-10 * np.abs(Hs[i]).max(), i + 1
        assert np.abs(t * Pe[i] - Ps[i]).max() <= 1e-10 * np.abs(Ps[i]).max(), i + 1


def test_explicit_shape_boundary_conditions(banerjee_wing, wing_omega):
    """Eqs. (45)-(46) with A_1 = 1: H(0) = 0 and Psi(0) = 0 (eq. 23), H'(0) = 0 by finite differences."""
    H, P = explicit_shape(banerjee_wing, wing_omega[:6], np.array([0.0, 1e-6, 2e-6, 0.5, 1.0]))
    assert np.all(np.abs(H[:, 0]) <= 1e-12 * np.abs(H).max(axis=1))
    assert np.all(np.abs(P[:, 0]) <= 1e-12 * np.abs(P).max(axis=1))
    slope0 = (-3 * H[:, 0] + 4 * H[:, 1] - H[:, 2]) / 2e-6  # one-sided, O(h^2)
    slope_scale = np.abs(H[:, 4] - H[:, 0])
    assert np.all(np.abs(slope0) <= 1e-6 * slope_scale)


def test_stable_residual_small_at_frequencies_only(banerjee_wing, wing_omega):
    on = stable_coefficients(banerjee_wing, wing_omega)
    assert on.residual.shape == (12,) and np.all(on.residual < 1e-13)
    off = stable_coefficients(banerjee_wing, 0.5 * (wing_omega[:-1] + wing_omega[1:]))
    assert np.all(off.residual > 1e-6)


def test_stable_coefficients_structure(banerjee_wing, wing_omega):
    m = stable_coefficients(banerjee_wing, wing_omega[:5])
    assert m.coefficients.shape == (5, 6) and m.wavenumbers.shape == (5, 3) and m.direction.shape == (5, 3, 2)
    np.testing.assert_allclose(np.linalg.norm(m.direction, axis=-1), 1.0, rtol=1e-15)
    assert m.radius_of_gyration == pytest.approx(math.sqrt(8.65 / 35.75), rel=1e-15)
    assert m.length == 6.0
    scaled = m.scaled([2.0, -1.0, 1.0, 1.0, 3.0])
    H1, P1 = evaluate(m, [0.3, 0.9])
    H2, P2 = evaluate(scaled, [0.3, 0.9])
    np.testing.assert_allclose(H2, H1 * np.array([2.0, -1.0, 1.0, 1.0, 3.0])[:, None], rtol=1e-15)
    np.testing.assert_allclose(P2, P1 * np.array([2.0, -1.0, 1.0, 1.0, 3.0])[:, None], rtol=1e-15)


def test_numeric_ratios_scalar_and_array(banerjee_wing, wing_omega):
    one = numeric_ratios(banerjee_wing, wing_omega[2])
    many = numeric_ratios(banerjee_wing, wing_omega[:4])
    np.testing.assert_allclose(np.reshape(one, -1), many[2], rtol=1e-13)


def test_evaluate_orders_compiled_and_numpy_agree_with_the_derivative_basis(goland_wing, monkeypatch):
    """The shared-trigonometry evaluation (compiled, and its numpy fallback) against the six basis functions
    differentiated one by one (_basis_derivatives, eq. 15-17 with cos(r xi + d pi/2)), to round-off."""
    import modal.shapes as sh

    c = sh.stable_coefficients(goland_wing, goland_wing.natural_frequencies(120).omega)
    xi = np.linspace(0.0, 1.0, 101)
    orders = (0, 1, 2, 3)
    compiled = sh.evaluate_orders(c, xi, orders)
    monkeypatch.setattr(sh, "HAVE_NUMBA", False)
    plain = sh.evaluate_orders(c, xi, orders)
    p = c.direction[:, sh._ROOT_OF, 0] * c.coefficients
    q = c.direction[:, sh._ROOT_OF, 1] * c.coefficients
    for d, (Hc, Pc), (Hp, Pp) in zip(orders, compiled, plain):
        f = sh._basis_derivatives(c.wavenumbers, xi, d)
        H = np.einsum("nj,njx->nx", p, f) * c.radius_of_gyration / c.length**d
        P = np.einsum("nj,njx->nx", q, f) / c.length**d
        for got in (Hc, Hp):  # tolerance: the phase shift d pi/2 rounds the argument (~eps * r * d)
            assert np.max(np.abs(got - H)) <= 1e-12 * np.max(np.abs(H))
        for got in (Pc, Pp):
            assert np.max(np.abs(got - P)) <= 1e-12 * np.max(np.abs(P))
