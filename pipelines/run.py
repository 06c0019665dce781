"""A study's stages, in order (structure -> modes -> generalised aerodynamics -> divergence -> flutter), through
the one analysis chain, :func:`aero.analysis.analyse`.

Each stage takes the previous stage's typed object; nothing here does I/O.
"""

from __future__ import annotations

import logging

from .errors import StudyError

log = logging.getLogger(__name__)

__all__ = ["section_of", "flutter_study", "chain_options", "run_study"]


def section_of(study):
    """The :class:`aero.section.Section` of a study's ``[aerodynamics]`` table."""
    from aero.errors import AeroError
    from aero.section import Section

    aero = study.tables.get("aerodynamics")
    name = study.path.name
    if not aero:
        raise StudyError(f"{name}: a flutter analysis needs [aerodynamics] with semi_chord [m], elastic_axis [-] and "
                         "density [kg/m^3] or altitude [m]")
    for key in ("semi_chord", "elastic_axis"):
        if key not in aero:
            raise StudyError(f"{name}: [aerodynamics] missing key {key!r}")
    if "density" not in aero and "altitude" not in aero:
        raise StudyError(f"{name}: [aerodynamics] needs 'density' [kg/m^3] or 'altitude' [m]")
    try:
        return Section(aero["semi_chord"], aero["elastic_axis"], density=aero.get("density"),
                       altitude=aero.get("altitude"))
    except AeroError as exc:
        raise StudyError(f"{name}: [aerodynamics] {exc}") from None


def flutter_study(study, method: str | None = None, sweep: bool = True, basis=None,
                  sensitivities: bool = False):
    """Run the flutter stages of ``study`` through the one analysis chain: the :class:`aero.analysis.Analysis`
    of :func:`aero.analysis.analyse` (modes, model, divergence, result, sweep, sensitivities, times).

    The method comes from the argument, else ``[flutter] method``, else :data:`aero.analysis.DEFAULT_METHOD`;
    ``basis`` (the exact modes) is computed from the study unless given; ``sweep`` asks for the sweep behind
    the V-g diagram.
    """
    from aero.analysis import analyse
    from aero.errors import FlutterInputError

    try:
        return analyse(study.beam, section_of(study), **chain_options(study, method), curves=sweep, basis=basis,
                       sensitivities=sensitivities)
    except FlutterInputError as exc:  # a [flutter] value the chain refuses: say where it came from
        raise StudyError(f"{study.path.name}: [flutter] {exc}") from None


def chain_options(study, method: str | None = None) -> dict:
    """The analysis-chain options a study sets (``[flutter]`` modes, method, speed_min, speed_max); the chain's
    own defaults fill the rest. ``method`` (the command line's) overrides the study's."""
    from aero.analysis import DEFAULT_METHOD, DEFAULT_MODES

    return {"modes": study.get("flutter", "modes", DEFAULT_MODES),
            "method": method or study.get("flutter", "method", DEFAULT_METHOD),
            "speed_min": study.get("flutter", "speed_min"), "speed_max": study.get("flutter", "speed_max")}


def run_study(study, method: str | None = None, sensitivities: bool | None = None):
    """All stages of ``study``: returns ``(RunRecord, {stage: wall time [s]})``.

    Modes always; aerodynamics, divergence and flutter when the study has ``[aerodynamics]``; sensitivities
    when asked (argument, else ``[flutter] sensitivities``) and there is a flutter point.
    """
    import time

    from .results import RunRecord

    want = study.get("flutter", "sensitivities", False) if sensitivities is None else sensitivities
    times = {}
    t0 = time.perf_counter()
    basis = study.beam.modes(chain_options(study)["modes"])
    times["modes"] = time.perf_counter() - t0
    log.info("modes: %d certified in %.3f s", basis.n, times["modes"])
    fs = None
    if study.tables.get("aerodynamics"):
        fs = flutter_study(study, method, True, basis, want)
        times.update(fs.times)
        log.info("flutter: %s", fs.result.message)
    return RunRecord(study, basis, fs, None if fs is None else fs.sensitivities, options=f"method={method}"), times
