r"""Exact sensitivities of the flutter point by the implicit function theorem, through the modes and the aerodynamics.

The chain ``theta -> (omega_i, modes) -> P -> (V_f, omega_f)`` is differentiated stage by stage, each stage by
the implicit function theorem on its own equations, with no second copy of any numerics:

1. **Modes** (:class:`modal.derivatives.ModalDerivatives`): for each mode the assembled exact dynamic
   stiffness system ``K(omega_i, theta) u_i = 0`` with a normalisation (nodal freedoms + omega per mode); its
   bordered Jacobian gives ``du_i/dtheta`` and ``domega_i/dtheta``. Every structural parameter: each segment's
   ``EI, GJ, m, I_alpha, x_alpha, L`` and each point mass's station, mass, offset and inertia.
2. **Generalised matrices** ``P`` of the flutter equation (:func:`aero.flutter.direct.parameter_layout`):
   ``M = I`` and ``K = diag(omega^2)`` (identities of exact mass-normalised modes, for every theta), and the
   span integrals of each segment, :func:`aero.strip.span_integrals` of the mass-normalised shapes at the
   quadrature nodes, which move with the segment lengths and mass stations. Their derivative along each
   structural parameter is one complex-step evaluation of the modal chain (:mod:`modal.derivatives`) and of
   that same function; the aerodynamic parameters (semichord, elastic axis, density) enter ``P`` directly.
3. **Flutter point**: the direct residual ``F(x, P) = 0`` of :mod:`aero.flutter.direct`,
   ``x = (V, omega, Re q, Im q)``; with CasADi's exact Jacobians ``dx/dtheta = -F_x^{-1} F_P dP/dtheta``.

Parameters: the structural names of :func:`modal.derivatives.parameter_names` (``EI, ..., L`` for a uniform
beam; ``segments.<s>.<key>`` and ``masses.<p>.<key>`` otherwise), then ``semi_chord, elastic_axis`` (one
segment) or ``segments.<s>.semi_chord, segments.<s>.elastic_axis`` (each segment's section), and ``density``.
The reduced frequency is defined on the root segment's semichord, so ``b_ref`` moves with the root's semichord.

Doublet lattice (:class:`DLMFlutterSystem`, ``aero=`` a :class:`aero.dlm.GeneralisedDLM`): the same chain with the
doublet-lattice ``Q_hh(k)`` in place of the span integrals. Its AIC matrices belong to the planform, so the
structural parameters act only through the exact modes at the box points, and the density scales ``Q_hh``; the
parameters are the structural ones and ``density``, and a segment length (which moves the tip, hence the grid)
has no derivative there (NaN).

Progress (:mod:`modal.progress`): :func:`sensitivities` is a stage of three steps (the linearised chain, the
derivatives of the modes, the parameter Jacobian and the solve), the columns of the parameter Jacobian and a new
CasADi Jacobian are stages of their own; on a 500-segment wing the columns and the derivatives of the modes
take most of the time.

Ctrl-C: CasADi loses a ``KeyboardInterrupt`` raised inside its native calls, so they run under
:class:`aero._casadi.DeferredInterrupts`, which delivers a pending interrupt after each call.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import casadi as ca
import numpy as np

from modal.derivatives import ModalDerivatives
from modal.progress import progress

from ._casadi import DeferredInterrupts as _Interrupts
from .errors import AeroInputError
from .dlm.generalised import box_values, project, table_spline
from .flutter.direct import (dlm_flutter_residual, dlm_parameter_layout, dlm_parameter_vector, flutter_residual,
                             parameter_layout)
from .strip import _segment_sections, span_integrals

__all__ = ["PARAMETERS", "Sensitivities", "FlutterSystem", "DLMFlutterSystem", "sensitivities", "parameter_names"]

log = logging.getLogger(__name__)
#: the words of the column loop's progress stage
_COLUMNS = "sensitivities: parameter Jacobian columns"

STRUCTURAL = ("EI", "GJ", "m", "I_alpha", "x_alpha", "L")
AERODYNAMIC = ("semi_chord", "elastic_axis", "density")
#: the parameters of a uniform wing (one segment, no point masses)
PARAMETERS = STRUCTURAL + AERODYNAMIC
_AERO_UNITS = {"semi_chord": "m", "elastic_axis": "-", "density": "kg/m^3"}
#: the largest residual of the flutter equation [-] at which a given flutter point is taken as a solution of the
#: strip-theory problem of the given modes and sections (a converged direct point: ~1e-14; a p-k or k point,
#: refined: ~1e-12)
RESIDUAL_TOL = 1e-8


@dataclass(frozen=True)
class Sensitivities:
    """Derivatives of the flutter point with respect to the parameters (SI units).

    Attributes
    ----------
    parameters : tuple of str
        Names (module docstring).
    values : dict
        Nominal value of each parameter [its unit].
    units : dict
        Unit of each parameter.
    flutter_speed : dict
        ``dV_f/dp`` [m/s per unit of p].
    flutter_frequency : dict
        ``domega_f/dp`` [rad/s per unit of p].
    """

    parameters: tuple
    values: dict
    flutter_speed: dict
    flutter_frequency: dict
    units: dict = None


def _aero_names(S: int) -> tuple:
    if S == 1:
        return AERODYNAMIC
    return tuple(f"segments.{s + 1}.{k}" for s in range(S) for k in ("semi_chord", "elastic_axis")) + ("density",)


def parameter_names(structure, segments: int | None = None) -> tuple:
    """All parameter names of a wing (module docstring), structural first."""
    from modal.derivatives import parameter_names as structural

    S = len(structure.segments) if segments is None else segments
    return structural(structure) + _aero_names(S)


_JACOBIANS: dict = {}
#: the direct residual of each aerodynamic model and the layout of its parameter vector (aero.flutter.direct)
_RESIDUALS = {"strip": (flutter_residual, parameter_layout), "dlm": (dlm_flutter_residual, dlm_parameter_layout)}


def _jacobians(n: int, ref: int, m: int, model: str = "strip"):
    """``(F, dF/dx, dF/dP)`` of ``model``'s direct residual as one CasADi function, built once per (model, n,
    ref, m): ``m`` is the segment count (strip theory) or the table's knot count (doublet lattice)."""
    key = (model, n, ref, m)
    if key not in _JACOBIANS:
        residual, layout = _RESIDUALS[model]
        what = "segments" if model == "strip" else "knots"
        with progress(f"sensitivities: CasADi Jacobians ({n} modes, {m} {what})", lines=False):
            x = ca.SX.sym("x", 2 * n + 2)
            P = ca.SX.sym("P", layout(n, m)["size"])
            F = residual(x, P, n, ref, m)
            _JACOBIANS[key] = ca.Function(f"{model}_flutter_jacobians", [x, P],
                                          [F, ca.jacobian(F, x), ca.jacobian(F, P)])
    return _JACOBIANS[key]


class FlutterSystem:
    """The chain's equations at a numerical solution, linearised for the implicit function theorem.

    Parameters
    ----------
    basis : modal basis
        Mass-normalised modes of the structure ``basis.beam`` (CantileverBeam or SegmentedBeam).
    section : aero.section.Section
        The aerodynamic section (density; default semichord and elastic axis of every segment).
    result : aero.flutter.FlutterResult
        A flutter point (any method) of the model built from ``basis`` and the sections.
    sections : sequence of Section, optional
        One section per segment (as :meth:`aero.strip.GeneralisedAero.from_basis`).
    """

    def __init__(self, basis, section, result, sections=None):
        n, ref = self._linearise(basis, result)
        self.S = S = basis.quadrature.n_segments
        self.sections = _segment_sections(section, sections, S)
        self.names = self.modal.names + _aero_names(S)
        b = [s.semi_chord for s in self.sections]
        a = [s.elastic_axis for s in self.sections]
        aero_values = [v for s in range(S) for v in (b[s], a[s])] + [self.sections[0].density]
        if S == 1:
            aero_values = [b[0], a[0], self.sections[0].density]
        self.theta0 = np.concatenate([self.modal.theta0, aero_values])
        self.units = {**self.modal.units}
        for name in _aero_names(S):
            self.units[name] = _AERO_UNITS[name.rsplit(".", 1)[-1]]
        with _Interrupts():
            self._F = _jacobians(n, ref, S)
        self.P0 = self._pack(*self.modal.perturbed(None)[1:]).real
        self.index_speed, self.index_frequency = 0, 1
        residual = self.check()
        if not residual <= RESIDUAL_TOL:  # not a strip-theory flutter point of these modes and sections
            raise AeroInputError(
                f"the flutter point V = {result.speed:.6g} m/s does not solve the strip-theory flutter equation of "
                f"these modes and sections (residual {residual:.1e} > {RESIDUAL_TOL:.0e}): sensitivities are for "
                "strip theory, with the sections the point was found with (for a doublet-lattice point pass aero=, its "
                "model's GeneralisedDLM)")

    def _linearise(self, basis, result) -> tuple[int, int]:
        """The part both models share: the checks of the flutter point and the modes, the modal derivatives, and
        the solution ``x0 = (V, omega, Re q, Im q)`` normalised on its largest component ``ref``; ``(n, ref)``."""
        if not result.flutters:
            raise AeroInputError(f"sensitivities need a flutter point; the result has none ({result.message!r})")
        if basis.normalization != "mass":
            raise AeroInputError(f"sensitivities need mass-normalised modes, got normalization = {basis.normalization!r}")
        self.modal = ModalDerivatives(basis.beam, basis)
        self.n = basis.n
        vec = np.asarray(result.vector, dtype=complex)
        self.ref = int(np.argmax(np.abs(vec)))
        vec = vec / vec[self.ref]
        self.x0 = np.concatenate([[result.speed, result.frequency], vec.real, vec.imag])
        return self.n, self.ref

    def _pack(self, omega, H, Psi, y, weights, segment):
        """The parameter vector P of the direct residual from the (possibly complex) modes (module docstring)."""
        del y
        n, S = self.n, self.S
        order = np.argsort(segment, kind="stable")  # nodes of a segment contiguous
        ints = span_integrals(H[:, order], Psi[:, order], weights[order], segment[order], S)
        b = np.array([s.semi_chord for s in self.sections])
        a = np.array([s.elastic_axis for s in self.sections])
        M = np.eye(n).ravel(order="F")
        K = np.diag(omega**2).ravel(order="F")
        parts = [M, K] + [ints[s, i].ravel(order="F") for s in range(S) for i in range(4)]
        return np.concatenate(parts + [b, a, [self.sections[0].density, b[0]]])

    def check(self) -> float:
        """Largest residual of the flutter equation at the numerical solution with the recomputed ``P`` [-]."""
        with _Interrupts():
            F = np.asarray(self._F(self.x0, self.P0)[0]).ravel()
        return float(np.max(np.abs(F)))

    def parameter_jacobian(self) -> np.ndarray:
        """``dP/dtheta`` (len(P), len(theta)): structural columns by the complex step, aerodynamic ones direct."""
        md = self.modal
        p_s = md.theta0.size
        lay = parameter_layout(self.n, self.S)
        out = np.zeros((lay["size"], self.theta0.size))
        with progress(_COLUMNS, total=p_s, lines=False) as stage:
            for j in range(p_s):
                h, *rest = md.perturbed(j)
                out[:, j] = np.imag(self._pack(*rest)) / h
                stage.step(j + 1)
        col = p_s
        b0, a0 = lay["b"].start, lay["a"].start
        if self.S == 1:
            out[b0, col] = out[lay["b_ref"].start, col] = 1.0
            out[a0, col + 1] = 1.0
            out[lay["rho"].start, col + 2] = 1.0
        else:
            for s in range(self.S):
                out[b0 + s, col + 2 * s] = 1.0
                if s == 0:
                    out[lay["b_ref"].start, col] = 1.0
                out[a0 + s, col + 2 * s + 1] = 1.0
            out[lay["rho"].start, col + 2 * self.S] = 1.0
        return out

    def derivatives(self) -> np.ndarray:
        """``dx/dtheta`` (2n + 2, len(theta)) of the flutter point ``x = (V, omega, Re q, Im q)``."""
        dP = self.parameter_jacobian()
        with _Interrupts():
            _, Fx, FP = self._F(self.x0, self.P0)
        Fx, FP = np.asarray(Fx), np.asarray(FP)
        return -np.linalg.solve(Fx, FP @ dP)


def _is_length(name: str) -> bool:
    return name.rsplit(".", 1)[-1] == "L"


class DLMFlutterSystem(FlutterSystem):
    r"""The chain's equations at a doublet-lattice flutter point, linearised for the implicit function theorem.

    The doublet-lattice ``Q_hh(k) = (rho b_ref^2 / 2) Phi_f^T diag(A) Q_half(k / b_ref, M) (D_alpha - i (k /
    b_ref) D_z)`` (:mod:`aero.dlm.generalised`) depends on the structure only through the mode values at the
    boxes: the AIC matrices belong to the planform. So along a structural parameter::

        dQ_hh/dtheta = scale [dPhi_f^T diag(A) Q_half W + Phi_f^T diag(A) Q_half dW],   W = D_alpha - i k_r D_z

    with the derivatives of the exact modes at the (fixed) box points
    (:meth:`modal.derivatives.ModalDerivatives.perturbed_at`), projected on the same cached AIC matrices
    (:func:`aero.dlm.generalised.project`); its cubic spline over the table's reduced frequencies (linear in the
    table, :func:`~aero.dlm.generalised.table_spline`) and ``dK = diag(2 omega domega)`` make ``dP/dtheta`` of the
    direct residual (:func:`aero.flutter.direct.dlm_flutter_residual`), whose exact CasADi Jacobians give
    ``dx/dtheta = -F_x^{-1} F_P dP/dtheta``. The density scales ``Q_hh``.

    Parameters: the structural ones of :func:`modal.derivatives.parameter_names`, then ``density``. A segment
    length moves the wing tip, so it changes the panel grid and with it the AIC matrices, which panelaero does
    not differentiate: its derivative is not available (NaN), as the station of a mass on an interior segment
    boundary (NaN for both models). The semichords and elastic axes shape the planform too and are not
    parameters here. The table's reduced frequencies are held fixed (the default table depends on the panels
    only, :func:`aero.dlm.generalised.default_table`).

    Parameters
    ----------
    basis : modal basis
        Mass-normalised modes of the structure ``basis.beam`` (CantileverBeam or SegmentedBeam).
    aero : aero.dlm.GeneralisedDLM
        The doublet-lattice aerodynamics the flutter point was found with (the model's ``aero``).
    result : aero.flutter.FlutterResult
        A flutter point (any method) of that model.
    """

    def __init__(self, basis, aero, result):
        n, ref = self._linearise(basis, result)
        if aero.n != n:
            raise AeroInputError(f"the doublet-lattice table has {aero.n} modes, the basis {n}")
        self.aero = aero
        self.S = len(basis.beam.segments)
        self.names = self.modal.names + ("density",)
        self.density = float(aero.section.density)
        self.theta0 = np.concatenate([self.modal.theta0, [self.density]])
        self.units = {**self.modal.units, "density": _AERO_UNITS["density"]}
        self.b_ref = float(aero.reference_semi_chord)
        self.scale = 0.5 * self.density * self.b_ref**2
        self.layout = dlm_parameter_layout(n, aero.ks.size)
        with _Interrupts():
            self._F = _jacobians(n, ref, aero.ks.size, "dlm")
        _, w, H, Psi = self.modal.perturbed_at(None, aero.grid.boxes["y"])
        self.boxes = box_values(H.real, Psi.real, aero.grid)
        self.table0 = self._project(self.boxes[0], *self.boxes[1:], "sensitivities: the table of the modes at the "
                                    "boxes")
        self.P0 = dlm_parameter_vector(np.eye(n), np.diag(w.real**2), table_spline(aero.ks, self.table0), self.b_ref)
        self.index_speed, self.index_frequency = 0, 1
        residual = self.check()
        if not residual <= RESIDUAL_TOL:
            raise AeroInputError(
                f"the flutter point V = {result.speed:.6g} m/s does not solve the doublet-lattice flutter equation of "
                f"these modes and this table (residual {residual:.1e} > {RESIDUAL_TOL:.0e}): give the model's own "
                "aero and a point found with it")

    def _project(self, Phi, Da, Dz, task=None):
        """:func:`aero.dlm.generalised.project` on this table's grid, Mach number and reduced frequencies
        (``task``: the words of its progress stage)."""
        a = self.aero
        return project(a.grid, a.mach, a.ks, self.b_ref, self.scale, Phi, Da, Dz, task)

    def _vector(self, dK, dtable):
        """The derivative of P for ``dK`` [1/s^2] and ``dtable`` [-]: knots and ``b_ref`` held fixed."""
        n, lay = self.n, self.layout
        out = dlm_parameter_vector(np.zeros((n, n)), dK, table_spline(self.aero.ks, dtable), 0.0)
        out[lay["x"]] = 0.0
        return out

    def parameter_jacobian(self) -> np.ndarray:
        """``dP/dtheta`` (len(P), len(theta)): the structural columns from the modes at the boxes (class
        docstring), the density's from the scaling; NaN for a parameter whose derivative is not available."""
        md, n = self.modal, self.n
        p_s = md.theta0.size
        out = np.full((self.layout["size"], self.theta0.size), np.nan)
        cols, dws, dPhi, dDa, dDz = [], [], [], [], []
        with progress(_COLUMNS, total=p_s, lines=False) as stage:
            for j in range(p_s):
                stage.step(j)
                if _is_length(md.names[j]):
                    continue
                h, ws, H, Psi = md.perturbed_at(j, self.aero.grid.boxes["y"])
                if np.any(np.isnan(ws)):
                    continue
                d = box_values(H.imag / h, Psi.imag / h, self.aero.grid)
                cols.append(j)
                dws.append(ws.imag / h)
                for acc, v in zip((dPhi, dDa, dDz), d):
                    acc.append(v)
            stage.step(p_s)
        if cols:
            Phi, Da, Dz = self.boxes
            t_left = self._project(np.concatenate(dPhi, axis=1), Da, Dz,
                                   "sensitivities: mode derivatives on the AIC matrices")  # (K, n p, n)
            t_right = self._project(Phi, np.concatenate(dDa, axis=1), np.concatenate(dDz, axis=1),
                                    "sensitivities: mode derivatives on the AIC matrices")  # (K, n, n p)
            w = self.modal.omega0
            for c, (j, dw) in enumerate(zip(cols, dws)):
                sl = slice(c * n, (c + 1) * n)
                out[:, j] = self._vector(np.diag(2.0 * w * dw), t_left[:, sl, :] + t_right[:, :, sl])
        out[:, p_s] = self._vector(np.zeros((n, n)), self.table0 / self.density)
        return out


def sensitivities(basis, section, result, sections=None, aero=None) -> Sensitivities:
    """``dV_f/dp`` and ``domega_f/dp`` for every parameter p of the wing (module docstring).

    Parameters
    ----------
    basis : modal basis
        Mass-normalised modes of the structure ``basis.beam``.
    section : aero.section.Section
        The aerodynamic section (density [kg/m^3]; semichord [m] and elastic axis [-] of every segment).
    result : aero.flutter.FlutterResult
        The flutter point.
    sections : sequence of Section, optional
        One section per segment (strip theory).
    aero : aero.dlm.GeneralisedDLM, optional
        The doublet-lattice aerodynamics the point was found with: then the derivatives are the doublet-lattice
        problem's (:class:`DLMFlutterSystem`: structural parameters and density); otherwise strip theory's.
    """
    log.info("sensitivities: %d exact modes and the flutter point, by the implicit function theorem", basis.n)
    if aero is not None:
        from .dlm.generalised import GeneralisedDLM

        if not isinstance(aero, GeneralisedDLM):
            raise AeroInputError(f"aero must be the doublet-lattice model's GeneralisedDLM (or None for strip "
                                 f"theory), got {type(aero).__name__}")
    with progress(f"sensitivities ({basis.n} modes)", total=3) as stage:
        stage.step(0, "modal systems, flutter equation")
        system = FlutterSystem(basis, section, result, sections) if aero is None else \
            DLMFlutterSystem(basis, aero, result)
        stage.step(1, f"mode derivatives, {system.modal.theta0.size} parameters")
        system.modal.derivatives()  # what the first column would compute, as a stage of its own
        stage.step(2, "parameter Jacobian, solve")
        D = system.derivatives()
        stage.step(3, "")
    names = system.names
    values = dict(zip(names, system.theta0.tolist()))
    dv = dict(zip(names, D[system.index_speed].tolist()))
    dw = dict(zip(names, D[system.index_frequency].tolist()))
    return Sensitivities(names, values, dv, dw, system.units)
