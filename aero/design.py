r"""A design use of the exact gradients: the smallest torsional rigidity GJ with a given flutter margin.

    minimise   GJ / GJ_0
    subject to R(Z, theta(GJ)) = 0            (the whole chain of :mod:`aero.sensitivity`: modes and flutter)
               V_f(Z) >= (1 + margin) V_ref

solved by IPOPT (``casadi.nlpsol``) in the simultaneous form: the modal and flutter unknowns Z are NLP
variables and the chain's equations are equality constraints, so IPOPT sees exact first and second
derivatives. The optimum is then verified by a plain re-analysis: new exact modes of the beam with the optimal
GJ, a new flutter solution, and the margin measured on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ._casadi import DeferredInterrupts
from .errors import FlutterError
from .sensitivity import FlutterSystem

__all__ = ["MarginDesign", "minimum_torsional_stiffness"]


@dataclass(frozen=True)
class MarginDesign:
    """The result of :func:`minimum_torsional_stiffness`.

    Attributes
    ----------
    GJ : float
        Optimal torsional rigidity [N m^2].
    GJ_nominal : float
        Starting value [N m^2].
    target_speed : float
        Required flutter speed ``(1 + margin) V_ref`` [m/s].
    speed_optimiser : float
        Flutter speed at the optimum according to the NLP [m/s].
    speed_reanalysis : float
        Flutter speed of the beam with the optimal GJ by a fresh analysis [m/s].
    iterations : int
        IPOPT iterations.
    status : str
        IPOPT's return status.
    """

    GJ: float
    GJ_nominal: float
    target_speed: float
    speed_optimiser: float
    speed_reanalysis: float
    iterations: int
    status: str


def minimum_torsional_stiffness(basis, section, result, margin: float = 0.15, reference_speed: float | None = None,
                                reanalyse=None) -> MarginDesign:
    """Smallest GJ [N m^2] whose flutter speed is ``(1 + margin)`` times ``reference_speed`` (default: ``result``'s).

    Parameters
    ----------
    basis : modal.basis.ModalBasis
        Mass-normalised modes of the nominal beam.
    section : aero.section.Section
        Aerodynamic section.
    result : aero.flutter.FlutterResult
        Nominal flutter point (any method).
    margin : float
        Required margin [-], e.g. 0.15 for 15 %.
    reference_speed : float, optional
        V_ref [m/s]; default the nominal flutter speed.
    reanalyse : callable, optional
        ``reanalyse(beam) -> FlutterResult`` for the verification; default: the analysis chain
        (:func:`aero.analysis.analyse`, same number of modes and method ``result.method``, no diagram) over
        ``0.1 .. 2`` times the target speed.
    """
    system = FlutterSystem(basis, section, result)
    v_ref = float(reference_speed if reference_speed is not None else result.speed)
    target = (1.0 + margin) * v_ref
    gj0 = float(system.theta0[1])
    g = ca.SX.sym("g")
    theta = ca.vertcat(system.theta0[0], g * gj0, *[float(v) for v in system.theta0[2:]])
    R = ca.substitute(system.R_sym, system.theta_sym, theta)
    Z = system.Z_sym
    x = ca.vertcat(g, Z)
    nz = Z.shape[0]
    cons = ca.vertcat(R, Z[system.index_speed])
    nr = R.shape[0]
    nlp = {"x": x, "f": g, "g": cons}
    solver = ca.nlpsol("gj_design", "ipopt", nlp, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
        "ipopt.constr_viol_tol": 1e-12,
    })
    lbx = np.full(nz + 1, -np.inf)
    lbx[0] = 0.05  # GJ stays positive
    lbg = np.concatenate([np.zeros(nr), [target]])
    ubg = np.concatenate([np.zeros(nr), [np.inf]])
    with DeferredInterrupts():  # CasADi would swallow a Ctrl-C raised during IPOPT (aero._casadi)
        sol = solver(x0=np.concatenate([[1.0], system.Z0]), lbx=lbx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    if not stats.get("success", False):
        raise FlutterError(f"IPOPT did not find the minimum GJ for a {100 * margin:.1f} % margin: "
                           f"{stats.get('return_status')}")
    xs = np.asarray(sol["x"]).ravel()
    gj = xs[0] * gj0
    v_nlp = float(xs[1 + system.index_speed])
    beam = basis.beam.with_(GJ=gj)
    if reanalyse is None:
        from .analysis import analyse

        def reanalyse(b):
            return analyse(b, section, modes=basis.n, method=result.method, speed_min=0.1 * target,
                           speed_max=2.0 * target, curves=False).result

    check = reanalyse(beam)
    if not check.flutters:
        raise FlutterError(f"re-analysis with GJ = {gj:.6g} N m^2 found no flutter point: {check.message}")
    return MarginDesign(float(gj), gj0, target, v_nlp, float(check.speed), int(stats.get("iter_count", -1)),
                        str(stats.get("return_status")))
