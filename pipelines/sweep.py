"""Parametric and Monte Carlo studies: many flutter cases from one study file, in one HDF5 table.

A study's ``[sweep]`` table (kind "grid" or "random", ``samples``, ``seed``) and its ``[sweep.parameters]``
sub-tables define the cases::

    [sweep]
    kind = "random"
    samples = 40
    seed = 7
    [sweep.parameters]
    GJ = { distribution = "normal", mean = 9.876e5, std = 4.0e4 }
    x_alpha = { distribution = "uniform", low = 0.15, high = 0.22 }
    # grid: density = { values = [1.225, 0.9] }  or  elastic_axis = { start = -0.4, stop = -0.2, num = 5 }

* grid: the cartesian product of the parameters' values, the first parameter varying slowest.
* random: ``normal`` (mean, std), ``uniform`` (low, high), ``lognormal`` (median, sigma: ``ln p`` is normal with
  mean ``ln(median)`` and standard deviation ``sigma``). The cases draw their values in blocks of
  :data:`RANDOM_BLOCK`, one generator per block (:func:`_draw`), parameters in the order written, so a case's
  values depend only on the seed and its index: never on the chunk sizes, the executor, the number of workers or
  the order cases finish in. They are made a chunk at a time (:meth:`SweepSpec.rows`), the results checkpointed
  chunk by chunk and the file assembled from the checkpoint a chunk at a time: the sweep's memory does not grow
  with its cases.

Any structure or aerodynamics key can be swept (:data:`pipelines.study.SWEEPABLE`: ``EI, GJ, m, I_alpha,
x_alpha, L, semi_chord, elastic_axis, density, altitude, mach``; the six structure keys in a uniform study only,
``mach`` with the doublet lattice only, each case at its own Mach number); the other keys of a study are refused
with the reason (:data:`pipelines.study.NOT_SWEEPABLE`). A study with ``[[structure.segments]]``
sweeps a key of one segment as ``"segments.N.KEY"`` and any study with ``[[structure.masses]]`` a key of one mass
as ``"masses.N.KEY"``, N counted from 1 in the order the tables are written (``segments.2.GJ``, ``masses.1.mass``,
``segments.3.semi_chord``; quoted or not: TOML reads an unquoted dotted key as nested tables, which
:func:`pipelines.study.sweep_parameters` flattens again); the names are checked when the study is loaded
(:func:`pipelines.study.sweep_parameter`). Every case's structure is built by
:func:`pipelines.study.build_structure`, the builder of :attr:`pipelines.study.Study.structure`, and its sections by
:func:`pipelines.run.sections_from`. Every case runs :func:`aero.analysis.analyse` with the study's ``[flutter]`` modes, method and
speed range, and gets a status of :data:`STATUSES` (0 flutter, 1 no flutter up to speed_max, 2 unstable below
speed_min, 3 failed). A case whose values are non-physical or unsolvable (a :class:`modal.ModalError` or
:class:`aero.errors.AeroError`: c <= 0, a density <= 0, no convergence, ...) is "failed" with the reason; it never
stops the sweep. Any other exception is a bug and propagates as itself. Ctrl-C, SIGTERM, a killed worker or a lost
Dask scheduler stop the sweep with :class:`SweepInterrupted`, keeping the checkpoint (:class:`_Checkpoint`) for
``--resume``. docs/sweeps.md describes the file, the checkpoint and the signals.
"""

from __future__ import annotations

import math
import re
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from aero.continuation import PATHS as CONTINUATION_PATHS
from aero.flutter import STATUSES as FLUTTER_STATUSES

from .errors import OutputError, PipelineError, StudyError, one_line
from .study import (SCHEMA, SWEEPABLE, TABLE_ARRAYS, attached_masses, limits_of, rule_problem, sweep_parameter,
                    sweep_parameters)

__all__ = ["SweepSpec", "sweep_spec", "CASE_COLUMNS", "CASE_DTYPE", "STATUSES", "STATUS", "evaluate_cases",
           "run_sweep", "load_sweep", "SweepResults", "SweepInterrupted", "MAX_CASES", "max_workers", "PATH_CODES",
           "nominal_seed", "nominal_analysis", "sweep_gradient", "verify_sweep", "verify_cases", "VerifyReport",
           "load_statistics", "load_verify", "SweepTally", "counted", "duration_text"]

#: the most cases a sweep may have [-], checked before any value is generated. The sweep itself streams (values
#: drawn per chunk, results checkpointed and assembled chunk by chunk: its memory does not grow with the cases);
#: what limits it is :func:`load_sweep`, which reads every column whole (about 60 bytes a case with two swept
#: parameters: 600 MB at 10^7), the file's size (the same) and the time (10^7 cases at 1 ms are 3 hours on 1 core)
MAX_CASES = 10_000_000
#: the largest [sweep] seed [-]: the sweep file keeps it as a signed 64-bit integer
MAX_SEED = 2**63 - 1
#: cases per random block: block b of a random sweep draws its values from one generator
#: (``numpy.random.SeedSequence(seed, spawn_key=(b,))``); a constant of the file format, never of a run
RANDOM_BLOCK = 1024
#: local worker processes (and LocalCluster workers) allowed per core: each worker holds about 240 MB
WORKERS_PER_CORE = 4


def max_workers() -> int:
    """The most local worker processes (or LocalCluster workers) a sweep may start [-]:
    :data:`WORKERS_PER_CORE` times ``os.cpu_count()``."""
    import os

    return WORKERS_PER_CORE * (os.cpu_count() or 1)

# the plain (undotted) sweepable parameters are pipelines.study.SWEEPABLE; a segment's or a mass's keys are
# "segments.N.KEY", "masses.N.KEY"
_SPECS = {**{k: SCHEMA["structure"][k] for k in SWEEPABLE if k in SCHEMA["structure"]},
          **{k: SCHEMA["aerodynamics"][k] for k in SWEEPABLE if k in SCHEMA["aerodynamics"]}}


def _spec(name: str):
    """The schema entry (:class:`pipelines.study.Key`) of a swept parameter, plain or ``segments.N.KEY`` /
    ``masses.N.KEY`` (names already checked by :func:`pipelines.study.sweep_parameter`)."""
    head, dot, rest = name.partition(".")
    if dot:
        return TABLE_ARRAYS[("structure", head)][rest.partition(".")[2]]
    return _SPECS[name]


class _Units(dict):
    """Parameter name -> unit: the plain parameters, and ``segments.N.KEY`` / ``masses.N.KEY`` by their KEY."""

    def __missing__(self, name):
        head, dot, rest = str(name).partition(".")
        index, dot2, key = rest.partition(".")
        if dot and dot2 and index.isdigit() and key in TABLE_ARRAYS.get(("structure", head), {}):
            return TABLE_ARRAYS[("structure", head)][key].unit
        raise KeyError(name)

    def get(self, name, default=None):
        try:
            return self[name]
        except KeyError:
            return default


#: the unit of every sweepable parameter, plain or dotted (``UNITS["segments.2.GJ"] == "N m^2"``)
UNITS = _Units({k: v.unit for k, v in _SPECS.items()})
#: result columns of every case: name -> unit
CASE_COLUMNS = {"flutter_speed": "m/s", "flutter_frequency": "rad/s", "reduced_frequency": "-",
                "divergence_speed": "m/s"}
#: the status of a case; its code is its index: 0 flutter, 1 no flutter up to speed_max, 2 unstable below
#: speed_min (the flutter speed lies below the range searched), 3 failed (non-physical or unsolvable sample)
STATUSES = tuple(FLUTTER_STATUSES) + ("failed",)
#: status name -> code
STATUS = {name: code for code, name in enumerate(STATUSES)}
_STATUS_CODES = ", ".join(f"{code}: {name}" for code, name in enumerate(STATUSES))
#: the path a case took (:data:`aero.continuation.PATHS`); its code is its index: 0 the full path only (no
#: continuation: method other than "casadi", --verify, a nominal wing without flutter, a failed case), 1 the
#: continued point accepted, 2 .. 6 continuation rejected (Newton failed or left the range, MAC to the nominal
#: flutter vector, not a stable-to-unstable crossing, an instability below the point, unstable at speed_min)
#: and the full path answered
PATH_CODES = ", ".join(f"{code}: {name}" for code, name in enumerate(CONTINUATION_PATHS))
#: one case's results: CASE_COLUMNS (float64), its status code (int64) and its path code (int8, PATH_CODES)
CASE_DTYPE = np.dtype([(name, "<f8") for name in CASE_COLUMNS] + [("status", "<i8"), ("path", "i1")])
_DISTRIBUTIONS = {"normal": ("mean", "std"), "uniform": ("low", "high"), "lognormal": ("median", "sigma")}


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: its cases' values are generated on demand, a range at a time (:meth:`rows`).

    Attributes
    ----------
    kind : str
        "grid", "random" or "sobol".
    names : tuple of str
        Swept parameters, in the order written.
    cases : int
        Number of cases [-].
    seed : int or None
        Seed of a random sweep (sobol: of the scrambled Sobol' points).
    axes : tuple of ndarray
        Grid: each parameter's values [SI units], the first varying slowest.
    distributions : tuple of (str, float, float)
        Random and sobol: each parameter's ``(kind, a, b)`` (normal mean, std; uniform low, high; lognormal
        median, sigma).
    base_samples : int
        Sobol: the base sample count N of the Saltelli design (:func:`pipelines.statistics.saltelli_design`),
        ``cases = N (d + 2)``; 0 otherwise.
    """

    kind: str
    names: tuple
    cases: int
    seed: int | None = None
    axes: tuple = ()
    distributions: tuple = ()
    base_samples: int = 0

    @property
    def tables(self) -> dict:
        """Random and sobol: the distributions as ``[sweep.parameters]`` tables, ``{name: {"distribution":
        "normal", "mean": ..., "std": ...}}`` (the form of :mod:`pipelines.statistics`) [SI units]."""
        return {n: {"distribution": k, _DISTRIBUTIONS[k][0]: a, _DISTRIBUTIONS[k][1]: b}
                for n, (k, a, b) in zip(self.names, self.distributions)}

    def rows(self, start: int, stop: int) -> np.ndarray:
        """The values of the cases ``start .. stop - 1``, (stop - start, parameters) [SI units]: a case's values
        depend only on the sweep and its index, never on the range asked for."""
        start, stop = max(0, int(start)), min(self.cases, int(stop))
        if stop <= start:
            return np.zeros((0, len(self.names)))
        if self.kind == "grid":
            index = np.unravel_index(np.arange(start, stop), tuple(len(a) for a in self.axes))
            return np.stack([a[i] for a, i in zip(self.axes, index)], axis=1)
        if self.kind == "sobol":  # the rows of statistics.saltelli_design, a range at a time
            from .statistics import saltelli_rows

            return saltelli_rows(self.tables, self.base_samples, self.seed, start, stop)
        return _draw(self.seed, start, stop, self.distributions)

    @property
    def values(self) -> np.ndarray:
        """The value of every parameter in every case, (cases, parameters) [SI units], all at once (read-only;
        :func:`run_sweep` uses :meth:`rows`, a chunk at a time)."""
        return _ro(self.rows(0, self.cases))


def _number(fname, name, key, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise StudyError(f"{fname}: [sweep.parameters] {name}.{key} = {v!r}: expected a finite number "
                         f"[{UNITS[name]}]")
    return float(v)


def _outside(name, v) -> str | None:
    """Why the value ``v`` of the parameter ``name`` breaks its key's rule or plausibility limits
    (:func:`pipelines.study.rule_problem`, the check of the study's own values), or None."""
    problem = rule_problem(name, _spec(name), float(v))
    return None if problem is None else f"{name} = {float(v)!r}: {problem}"


def _plausible(fname, name, key, v):
    """``v``, a value of parameter ``name`` given as ``key``: a one-line :class:`StudyError` outside its limits."""
    v = _number(fname, name, key, v)
    problem = _outside(name, v)
    if problem is not None:
        raise StudyError(f"{fname}: [sweep.parameters] {name}.{key}: {problem}")
    return v


def _too_many(fname, what, n) -> StudyError:
    return StudyError(f"{fname}: [sweep] {what} = {n} cases: at most pipelines.sweep.MAX_CASES = {MAX_CASES} "
                      "cases per sweep (load_sweep reads every column whole; split the sweep)")


def sweep_spec(study) -> SweepSpec:
    """The :class:`SweepSpec` of ``study``'s ``[sweep]`` table; :class:`StudyError` (one line) when ill-posed."""
    fname = study.path.name
    sw = study.tables.get("sweep")
    if not sw:
        raise StudyError(f"{fname}: no [sweep] table (kind = \"grid\", \"random\" or \"sobol\", and [sweep.parameters])")
    kind = sw.get("kind", "grid")
    params = sweep_parameters(study)  # "segments.2.GJ", written quoted or as TOML's nested tables
    if not params:
        raise StudyError(f"{fname}: [sweep.parameters] is empty; add e.g. GJ = {{ values = [9e5, 1e6] }}")
    if "density" in params and "altitude" in params:
        raise StudyError(f"{fname}: [sweep.parameters] sweep either density or altitude, not both")
    # a one-line StudyError for a name that is not a sweepable parameter; a one-segment wing's keys by either
    # name ("GJ" or "segments.1.GJ") become the name its study form uses
    params = {_canonical(name, sweep_parameter(study, name)): spec for name, spec in params.items()}
    names = tuple(params)
    for name in names:
        if not isinstance(params[name], dict):
            raise StudyError(f"{fname}: [sweep.parameters] {name} must be a table such as "
                             f"{{ values = [...] }} or {{ distribution = \"normal\", mean = ..., std = ... }}")
    if kind == "grid":
        if "samples" in sw:
            raise StudyError(f"{fname}: [sweep] samples applies to kind = \"random\" or \"sobol\", not grid")
        for key in ("limit_speed", "confidence"):
            if key in sw:
                raise StudyError(f"{fname}: [sweep] {key} = {sw[key]!r}: the statistics of a sweep need a sample of "
                                 "the inputs' distributions (kind = \"random\" or \"sobol\"), not a grid")
        axes = [_grid_axis(fname, n, params[n]) for n in names]
        cases = math.prod(len(a) for a in axes)
        if cases > MAX_CASES:
            raise _too_many(fname, "the grid of " + " x ".join(str(len(a)) for a in axes), cases)
        return SweepSpec("grid", names, cases, axes=tuple(_ro(a) for a in axes))
    samples = sw.get("samples")
    if samples is None:
        raise StudyError(f"{fname}: [sweep] kind = {kind!r} needs samples (a whole number >= 1"
                         + ("; sobol: a power of 2 >= 16)" if kind == "sobol" else ")"))
    if samples > MAX_CASES:
        raise _too_many(fname, "samples", samples)
    seed = sw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise StudyError(f"{fname}: [sweep] seed = {seed!r}: expected a whole number 0 .. {MAX_SEED} (2^63 - 1: "
                         "the file stores it as a 64-bit integer)")
    if kind == "sobol":
        if isinstance(samples, bool) or samples < 16 or samples & (samples - 1):
            low = 1 << max(4, samples.bit_length() - 1)
            raise StudyError(f"{fname}: [sweep] samples = {samples!r}: kind = \"sobol\" takes the base sample count "
                             f"N of its Saltelli design, a power of 2 >= 16 (e.g. {low} or {2 * low}); the sweep "
                             "runs N (d + 2) cases")
        if len(names) < 2:
            raise StudyError(f"{fname}: [sweep] kind = \"sobol\" with one parameter ({names[0]}): its Sobol' indices "
                             "are 1 by definition; give at least 2 in [sweep.parameters] (or kind = \"random\")")
        for name in names:
            if "distribution" not in params[name]:
                raise StudyError(f"{fname}: [sweep.parameters] {name} = {_table_text(params[name])}: kind = \"sobol\" "
                                 "takes a distribution for every parameter, e.g. { distribution = \"normal\", "
                                 "mean = ..., std = ... }")
        if samples * (len(names) + 2) > MAX_CASES:
            raise _too_many(fname, f"samples (d + 2) = {samples} x {len(names) + 2}", samples * (len(names) + 2))
    dists = [_distribution(fname, n, params[n]) for n in names]
    if kind == "sobol":
        return SweepSpec("sobol", names, samples * (len(names) + 2), seed, distributions=tuple(dists),
                         base_samples=samples)
    return SweepSpec("random", names, samples, seed, distributions=tuple(dists))


def _table_text(table: dict) -> str:
    """A ``[sweep.parameters]`` table as TOML writes it inline: ``{ values = [1.0, 2.0] }``."""
    return "{ " + ", ".join(f"{k} = {v!r}" for k, v in table.items()) + " }"


def _exp(x: float) -> float:
    """``math.exp``, inf where it overflows (a lognormal sample far outside the limits: that case fails)."""
    try:
        return math.exp(x)
    except OverflowError:
        return math.inf


def _draw(seed: int, start: int, stop: int, dists) -> np.ndarray:
    """The random values of the cases ``start .. stop - 1``, (stop - start, parameters).

    The cases are drawn in blocks of :data:`RANDOM_BLOCK`: block b (cases ``b * RANDOM_BLOCK ...``) has one
    generator, ``numpy.random.Generator(PCG64(SeedSequence(seed, spawn_key=(b,))))`` (numpy's independent child
    streams of the seed), which draws each parameter's column in the order written: ``RANDOM_BLOCK`` standard
    uniforms ``u`` (uniform) or standard normals ``z`` (normal, lognormal). normal(a, b) is ``a + b z``,
    uniform(a, b) ``a + (b - a) u`` and lognormal(median, sigma) ``exp(ln(median) + sigma z)`` (by ``math.exp``,
    whose result does not depend on the CPU's vector unit; inf where it overflows). So a case's values depend only
    on the seed and its index, and a chunk costs a few microseconds instead of one generator per case (~16 us a
    case, the scheme of format version 2)."""
    out = np.empty((max(stop - start, 0), len(dists)))
    first = start // RANDOM_BLOCK
    for b in range(first, (stop - 1) // RANDOM_BLOCK + 1 if stop > start else first):
        block = _random_block(seed, tuple(dists), b)
        lo, hi = max(start, b * RANDOM_BLOCK), min(stop, (b + 1) * RANDOM_BLOCK)
        out[lo - start : hi - start] = block[lo - b * RANDOM_BLOCK : hi - b * RANDOM_BLOCK]
    return out


@lru_cache(maxsize=4)
def _random_block(seed: int, dists: tuple, b: int) -> np.ndarray:
    """The values of random block ``b`` (:func:`_draw`), (RANDOM_BLOCK, parameters), read-only."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(b,))))
    values = np.empty((RANDOM_BLOCK, len(dists)))
    for j, (kind, a, b_) in enumerate(dists):
        if kind == "uniform":
            values[:, j] = a + (b_ - a) * rng.random(RANDOM_BLOCK)
        elif kind == "normal":
            values[:, j] = a + b_ * rng.standard_normal(RANDOM_BLOCK)
        else:  # lognormal: exp by math.exp (numpy's exp may differ in the last bit between CPUs)
            values[:, j] = [_exp(x) for x in (math.log(a) + b_ * rng.standard_normal(RANDOM_BLOCK)).tolist()]
    return _ro(values)


def _ro(a):
    a.setflags(write=False)
    return a


def _canonical(name: str, where: tuple) -> str:
    """The name the case builder uses for a parameter that :func:`pipelines.study.sweep_parameter` placed at
    ``where = (table, index, key, spec)``."""
    table, index, key, _ = where
    if table == "structure":
        return key
    if table in ("segments", "masses"):
        return f"{table}.{index + 1}.{key}"
    return name


def _grid_axis(fname, name, p):
    keys = set(p)
    if "distribution" in p:
        raise StudyError(f"{fname}: [sweep.parameters] {name}: a distribution needs kind = \"random\"")
    if "values" in keys:
        if keys != {"values"}:
            raise StudyError(f"{fname}: [sweep.parameters] {name}: give values or start/stop/num, not both")
        vals = p["values"]
        if not isinstance(vals, list) or not vals:
            raise StudyError(f"{fname}: [sweep.parameters] {name}.values must be a non-empty list [{UNITS[name]}]")
        return np.array([_plausible(fname, name, "values", v) for v in vals])
    if keys != {"start", "stop", "num"}:
        raise StudyError(f"{fname}: [sweep.parameters] {name}: give values = [...] or start, stop and num "
                         f"(got {', '.join(sorted(keys)) or 'nothing'})")
    num = p["num"]
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise StudyError(f"{fname}: [sweep.parameters] {name}.num = {num!r}: the range is empty; need a whole "
                         "number >= 1")
    start, stop = _plausible(fname, name, "start", p["start"]), _plausible(fname, name, "stop", p["stop"])
    if num > MAX_CASES:
        raise _too_many(fname, f"{name}.num", num)
    return np.linspace(start, stop, num)


#: a random parameter's distribution keeps its central part within its key's plausibility limits: normal
#: ``mean -+ PLAUSIBLE_SPREAD std``, lognormal ``median exp(-+ PLAUSIBLE_SPREAD sigma)`` (3: 0.27 % of a normal's
#: draws lie beyond, and fail by those limits); a uniform's low and high lie within them
PLAUSIBLE_SPREAD = 3.0


def _distribution(fname, name, p):
    """``(kind, a, b)`` of a ``[sweep.parameters]`` distribution table (:func:`pipelines.statistics.parse_distribution`)
    within the parameter's plausibility limits: its location (mean, median; uniform: low and high) and its spread
    (:data:`PLAUSIBLE_SPREAD`); a one-line :class:`StudyError` otherwise."""
    from .statistics import parse_distribution

    dist, a, b = parse_distribution(f"{fname}: [sweep.parameters]", name, p, StudyError, UNITS[name])
    a_key, b_key = _DISTRIBUTIONS[dist]
    _plausible(fname, name, a_key, a)  # the location: mean, median; uniform: low and high
    if dist == "uniform":
        _plausible(fname, name, b_key, b)
    else:
        _plausible_spread(fname, name, dist, a, b)
    return dist, a, b


def _plausible_spread(fname, name, dist, a, b) -> None:
    """A one-line :class:`StudyError` when a normal ``(mean a, std b)`` or lognormal ``(median a, sigma b)``
    reaches beyond the plausibility limits of ``name`` within :data:`PLAUSIBLE_SPREAD` standard deviations,
    naming the largest std or sigma that does not (its location ``a`` already lies within them)."""
    limit = limits_of(_spec(name))
    if limit is None:
        return
    (lo, hi), why = limit
    k, unit = PLAUSIBLE_SPREAD, UNITS[name]
    if dist == "normal":
        low, high = a - k * b, a + k * b
        top = min(a - lo, hi - a) / k
        span, key = f"mean -+ {k:g} std = {low:g} .. {high:g}", "std"
    else:  # lognormal: ln p normal (ln median, sigma)
        low, high = a * _exp(-k * b), a * _exp(k * b)
        top = min(math.log(a / lo) if lo > 0 else math.inf, math.log(hi / a)) / k
        span, key = f"median exp(-+ {k:g} sigma) = {low:g} .. {high:g}", "sigma"
    if lo <= low and high <= hi:
        return
    step = 10.0 ** (math.floor(math.log10(top)) - 2) if top > 0 else 1.0
    top = math.floor(top / step) * step  # 3 digits, rounded down: the value named is accepted
    raise StudyError(f"{fname}: [sweep.parameters] {name}.{key} = {b!r}: {span} [{unit}] reaches beyond the "
                     f"plausible range {lo:g} to {hi:g} [{unit}] ({why}), and the cases there fail; need {key} <= "
                     f"{top:.3g} for this {'mean' if dist == 'normal' else 'median'}")


# ----------------------------------------------------------------------------------------- evaluating cases
def evaluate_cases(base: dict, names, rows, modes=None, method=None, speed_min=None, speed_max=None,
                   continuation: bool = True):
    """The analysis of each case: a :data:`CASE_DTYPE` record per row and a list of reasons.

    Parameters
    ----------
    base : dict
        The study's structure and aerodynamics values [SI units]: the uniform ``[structure]`` keys or
        ``segments`` (a list of dicts, root to tip), optionally ``masses`` (a list of dicts), and the
        ``[aerodynamics]`` keys.
    names : sequence of str
        The swept parameters, in the order of ``rows``' columns: plain keys, ``segments.N.KEY`` or
        ``masses.N.KEY`` (N from 1).
    rows : ndarray, (cases, parameters)
        The swept values of each case [SI units].
    modes : int, optional
        Exact modes [-] (default: :data:`aero.analysis.DEFAULT_MODES`).
    method : str, optional
        Flutter solver, one of :data:`aero.flutter.METHODS` (default: :data:`aero.analysis.DEFAULT_METHOD`).
    speed_min, speed_max : float, optional
        Airspeed range [m/s] (default: :func:`aero.flutter.speed_range`).
    continuation : bool
        For method ``"casadi"``: seed every case's direct point from the nominal wing's flutter point
        (:func:`nominal_seed`, the study's own values) through :func:`aero.continuation.continue_flutter`, with
        the full path as its fallback; False runs the full path for every case (``--verify`` does).

    Returns
    -------
    records : ndarray of CASE_DTYPE, (cases,)
        Flutter speed [m/s], frequency [rad/s], reduced frequency [-], divergence speed [m/s] (NaN where there is
        none), status code (:data:`STATUS`) and path code (:data:`PATH_CODES`).
    reasons : list of str
        Why a case did not flutter or failed ("" for a flutter point).

    A sampled value outside its key's plausibility limits (:func:`pipelines.study.limits_of`) makes the case
    "failed" with that reason before any solver runs. Every other case runs :func:`aero.analysis.analyse`, the
    chain ``aeromodal flutter`` runs, in two stages: the modes of every case of the chunk (:func:`_modal_stage`,
    batched) and then each case's flutter analysis on its modes: with continuation, the uniform strip-theory
    cases of the chunk together (:func:`_flutter_stage`, the same answers as each case's ``analyse``; the
    segmented and doublet-lattice ones, and any the batch leaves out, through ``analyse`` one by one). Only the
    domain errors that mean "this sample is non-physical or unsolvable" (:class:`modal.ModalError`,
    :class:`aero.errors.AeroError`) make a case "failed"; anything else is a bug and propagates. Runs in a
    worker process (local or Dask); a pure function of its inputs: every case is seeded from the same nominal
    point, never from another case, so its result does not depend on the chunk, the workers or the order.
    """
    from aero.analysis import DEFAULT_METHOD, analyse
    from aero.errors import AeroError
    from modal import ModalError

    from .run import aero_options, sections_from
    from .study import build_structure

    options = {k: v for k, v in (("method", method), ("speed_min", speed_min), ("speed_max", speed_max))
               if v is not None}
    out = np.zeros(len(rows), dtype=CASE_DTYPE)
    for column in CASE_COLUMNS:
        out[column] = np.nan
    reasons = [""] * len(rows)
    segmented = "segments" in base
    aero = aero_options(base)  # the doublet-lattice model and the study's Mach number, once per chunk
    machs = {}  # index -> the case's Mach number, when mach is swept
    seed = None
    if continuation and (method or DEFAULT_METHOD) == "casadi":
        seed = nominal_seed(base, modes, method, speed_min, speed_max)

    def failed(i, exc):
        out["status"][i] = STATUS["failed"]
        reasons[i] = one_line(f"{type(exc).__name__}: {exc}")

    cases = []  # (index, structure, sections) of the cases that reach the solvers
    for i, row in enumerate(rows):
        p, implausible = _case_values(base, names, row)
        if implausible is not None:  # a sample beyond the study schema's limits: the solvers would overflow
            out["status"][i] = STATUS["failed"]
            reasons[i] = f"StudyError: {implausible}"
            continue
        if "mach" in names:
            machs[i] = {"mach": p["mach"]}
        try:
            cases.append((i, build_structure(p), sections_from(p, p.get("segments"))))  # Study.structure's builder
        except (ModalError, AeroError) as exc:
            failed(i, exc)
    bases = _modal_stage([s for _, s, _ in cases], modes)
    ready = []  # (index, structure, sections, basis) of the cases with modes
    for (i, structure, sections), basis in zip(cases, bases):
        if isinstance(basis, Exception):
            failed(i, basis)
        else:
            ready.append((i, structure, sections, basis))
    batched = {}  # index -> (model, divergence, result, continuation) of the batched flutter stage
    if seed is not None and not segmented and not aero:
        batched = _flutter_stage(ready, seed, options)
    for i, structure, sections, basis in ready:
        try:
            # curves=False: for "casadi" the direct point is seeded by the nominal point (continuation) or by the
            # k-method instead of the p-k diagram; all solve the same equation there
            # (test_a_sweep_case_equals_aeromodal_flutter checks 1e-12)
            a = analyse(structure, sections[0], curves=False, basis=basis, sections=sections if segmented else None,
                        seed=seed, continued=batched.get(i), **options, **{**aero, **machs.get(i, {})})
        except (ModalError, AeroError) as exc:
            failed(i, exc)
            continue
        r = a.result
        vdiv = a.divergence_speed
        out["divergence_speed"][i] = np.nan if vdiv is None else vdiv
        out["status"][i] = STATUS[r.status]
        if a.continuation is not None:
            out["path"][i] = a.continuation.path
        if r.status == "flutter":
            out["flutter_speed"][i], out["flutter_frequency"][i] = r.speed, r.frequency
            out["reduced_frequency"][i] = r.reduced_frequency
        else:
            reasons[i] = one_line(r.message)
    return out, reasons


def _flutter_stage(ready, seed, options) -> dict:
    """The flutter stage of a chunk's uniform strip-theory cases (``ready``: ``(index, structure, sections,
    basis)``), continued from ``seed`` together: ``{index: (model, divergence, result or None, continuation)}``
    for :func:`aero.analysis.analyse`'s ``continued``, which then finishes each case (the full path after a
    rejection) as it would have without the batch.

    The same stages as :func:`~aero.analysis.analyse`: each case's :meth:`aero.flutter.FlutterModel.from_basis`
    and :func:`aero.divergence.divergence_speed`, then :func:`aero.continuation.continue_flutter_many` for all
    of them (its batched eigenproblems, p-k roots and Newton solves, the same numbers as one case at a time). A
    case whose model or divergence raises is left out (``analyse`` then runs it and says why), and so is every
    case if the batch raises a domain error (each then answers, or fails, on its own)."""
    from aero.continuation import continue_flutter_many
    from aero.divergence import divergence_speed
    from aero.errors import AeroError
    from aero.flutter import FlutterModel
    from modal import ModalError

    index, models, divs = [], [], []
    for i, structure, sections, basis in ready:
        try:
            model = FlutterModel.from_basis(basis, sections[0])
            div = divergence_speed(model.aero, basis)
        except (ModalError, AeroError):
            continue
        index.append(i)
        models.append(model)
        divs.append(div)
    try:
        continued = continue_flutter_many(models, seed, options.get("speed_min"), options.get("speed_max"),
                                          [float(d.speed) if d.diverges else None for d in divs])
    except (ModalError, AeroError):
        return {}
    return {i: (model, div, result, how) for i, model, div, (result, how) in zip(index, models, divs, continued)}


def _case_values(base: dict, names, row) -> tuple:
    """The study values of one case, ``base`` with the swept values of ``row`` put in (``segments.N.KEY`` and
    ``masses.N.KEY`` into copies of those tables, altitude replacing density and the reverse), and the first
    value's reason to lie outside its plausibility limits (None when all are plausible)."""
    p = dict(base)
    implausible = None
    copied = set()
    for name, v in zip(names, row.tolist()):
        implausible = implausible or _outside(name, v)
        head, dot, rest = name.partition(".")
        if dot:  # segments.N.KEY or masses.N.KEY, N from 1
            if head not in copied:  # copy only the tables a case changes
                p[head] = [dict(t) for t in base[head]]
                copied.add(head)
            index, _, key = rest.partition(".")
            p[head][int(index) - 1][key] = v
            continue
        p[name] = v
        if name == "altitude":
            p.pop("density", None)
        elif name == "density":
            p.pop("altitude", None)
    return p, implausible


def _modal_stage(structures, modes) -> list:
    """The modal basis of every structure of a chunk, or the domain error (:class:`modal.ModalError`,
    :class:`aero.errors.AeroError`) that refused it, in order: :func:`modal.batch.modes_many`, the modes of all
    the chunk's uniform cantilevers at once (each equal to ``structure.modes(n)`` to round-off, certified by the
    same count; anything else by its own ``modes``). Should a structure of the chunk raise, the chunk is done one
    structure at a time, so that only that case fails, with the error its own ``modes`` raises."""
    from aero.analysis import DEFAULT_MODES, validate_modes
    from aero.errors import AeroError
    from modal import ModalError
    from modal.batch import modes_many

    try:
        n = validate_modes(DEFAULT_MODES if modes is None else modes)
    except AeroError as exc:
        return [exc] * len(structures)
    try:
        return list(modes_many(structures, n))
    except (ModalError, AeroError):
        pass
    out = []
    for s in structures:
        try:
            out.append(s.modes(n))
        except (ModalError, AeroError) as exc:
            out.append(exc)
    return out


#: the nominal seeds of this process, by study values and options (:func:`nominal_seed`)
_NOMINAL: dict = {}


def nominal_analysis(base: dict, modes=None, method=None, speed_min=None, speed_max=None,
                     sensitivities: bool = False):
    """The nominal wing's :class:`aero.analysis.Analysis`: the study's own values ``base`` through the sweep's
    chain (:func:`aero.analysis.analyse`, ``curves=False``, the full path), with ``sensitivities`` (dV_f/dp,
    domega_f/dp) when asked: the seed of continuation (:func:`nominal_seed`) and the gradient of the sweep's
    FOSM statistics. Raises the chain's domain errors (:class:`modal.ModalError`, :class:`aero.errors.AeroError`)."""
    from aero.analysis import analyse

    from .run import aero_options, sections_from
    from .study import build_structure

    options = {k: v for k, v in (("modes", modes), ("method", method), ("speed_min", speed_min),
                                 ("speed_max", speed_max)) if v is not None}
    sections = sections_from(base, base.get("segments"))
    return analyse(build_structure(base), sections[0], curves=False, sensitivities=sensitivities,
                   sections=sections if "segments" in base else None, **options, **aero_options(base))


def sweep_gradient(base: dict, names, derivatives) -> dict:
    """``{name: derivative}`` along each swept parameter ``name`` from the chain's derivatives (the FOSM gradient).

    The chain names its derivatives by the structure (:func:`aero.sensitivity.parameter_names`), a sweep by the
    study's tables; they differ in two places, where the derivative along the swept parameter is taken from the
    chain's: a one-segment wing given as ``[[structure.segments]]`` sweeps ``segments.1.KEY``, which the chain
    names ``KEY``; on a stepped wing ``semi_chord`` and ``elastic_axis`` are the ``[aerodynamics]`` defaults, and
    the derivative along a default is the sum of those of the segments that take it (0 when every segment gives
    its own). The chain's air is its density: an ``altitude``'s derivative is ``d/drho drho/dh`` at the altitude of
    ``base`` (:func:`_density_slope`). A name the chain has no derivative for (a segment length with the doublet
    lattice) is NaN.

    Parameters
    ----------
    base : dict
        The study's values (:func:`_case_values`' form): ``segments`` when the wing is given by segments.
    names : sequence of str
        The swept parameters (:attr:`SweepSpec.names`).
    derivatives : mapping
        ``{chain name: derivative}``, e.g. ``Analysis.sensitivities.flutter_speed`` [output per input unit].
    """
    segments = base.get("segments")
    out = {}
    for name in names:
        head, _, rest = name.partition(".")
        if segments is not None and len(segments) == 1 and head == "segments":
            chain = (rest.partition(".")[2],)
        elif segments is not None and len(segments) > 1 and name in ("semi_chord", "elastic_axis"):
            chain = tuple(f"segments.{s}.{name}" for s, t in enumerate(segments, 1) if name not in t)
        else:
            chain = (name,)
        if name == "altitude" and "altitude" not in derivatives:
            out[name] = float(derivatives.get("density", math.nan)) * _density_slope(float(base["altitude"]))
            continue
        out[name] = math.fsum(float(derivatives.get(c, math.nan)) for c in chain)
    return out


#: the altitude step [m] of the central difference of the ISA density (:func:`_density_slope`)
ALTITUDE_STEP = 1.0


def _density_slope(altitude: float) -> float:
    """``drho/dh`` [kg/m^4] of the ISA (:func:`aero.atmosphere.isa`) at ``altitude`` [m], by a central difference of
    :data:`ALTITUDE_STEP` (one-sided at the model's ends): rho is smooth within a layer (a scale height of 6 to
    10 km), so the difference is exact to about 1e-8 relative; at a layer boundary it is the mean of the two sides."""
    from aero.atmosphere import MAX_ALTITUDE, MIN_ALTITUDE, isa

    lo, hi = max(MIN_ALTITUDE, altitude - ALTITUDE_STEP), min(MAX_ALTITUDE, altitude + ALTITUDE_STEP)
    return (isa(hi).density - isa(lo).density) / (hi - lo)


def nominal_seed(base: dict, modes=None, method=None, speed_min=None, speed_max=None):
    """The nominal wing's flutter point (:class:`aero.flutter.FlutterResult`), from which continuation seeds
    every case of a sweep: the study's own values ``base`` analysed by the full path (:func:`aero.analysis.analyse`,
    ``curves=False``). None when the nominal wing has no flutter point in its range or cannot be analysed (then
    every case takes the full path). Computed once per process and study values (a worker keeps it for every
    chunk it runs)."""
    from aero.errors import AeroError
    from modal import ModalError

    key = repr((sorted(base.items()), modes, method, speed_min, speed_max))
    if key not in _NOMINAL:
        try:
            a = nominal_analysis(base, modes, method, speed_min, speed_max)
            seed = a.result if a.result.flutters else None
        except (ModalError, AeroError):
            seed = None
        if len(_NOMINAL) >= 8:
            _NOMINAL.clear()
        _NOMINAL[key] = seed
    return _NOMINAL[key]


#: the seed of the cases ``--verify`` recomputes (:func:`verify_sweep`): case choice reproducible for a sweep
VERIFY_SEED = 12
#: the largest relative difference [-] of V_f or omega_f between a case's answer and the full path's that
#: ``--verify`` accepts
VERIFY_TOL = 1e-9


@dataclass(frozen=True)
class VerifyReport:
    """Cases of a sweep recomputed by the full path (:func:`verify_sweep`).

    Attributes
    ----------
    fraction : float
        The fraction of the cases asked for [-], 0 < fraction <= 1.
    cases : ndarray of int
        The indices of the cases recomputed (sorted).
    speed_difference, frequency_difference : float
        The largest relative difference [-] of V_f and of omega_f over the recomputed flutter cases (0 if none).
    disagreements : tuple of dict
        Every case whose status differs or whose V_f or omega_f differs by more than :data:`VERIFY_TOL`:
        ``case`` (index), ``values`` (name -> swept value [SI]), ``path`` (the path code it took, -1 unknown),
        and ``status``, ``flutter_speed`` [m/s], ``flutter_frequency`` [rad/s] of the sweep (``sweep``), of
        the full path (``full``) and of the arbiter (``dense``: the k-method on :data:`VERIFY_DENSE_POINTS`
        reduced frequencies, crossings refined), whose verdict the report's lines give.
    seconds : float
        Wall time of the recomputation [s] (NaN for a report read back from a file, :func:`load_verify`).
    """

    fraction: float
    cases: np.ndarray
    speed_difference: float
    frequency_difference: float
    disagreements: tuple
    seconds: float

    def lines(self) -> list:
        """The report as text lines: the summary, then one line per disagreement."""
        took = f" in {self.seconds:.2f} s" if math.isfinite(self.seconds) else ""
        n = len(self.disagreements)
        out = [f"verify: {counted(self.cases.size, 'case')} ({self.fraction:g} of the sweep, seed {VERIFY_SEED}) "
               f"recomputed by the full path{took}: largest relative difference V_f {self.speed_difference:.2e}, "
               f"omega_f {self.frequency_difference:.2e}; {n} disagree{'s' if n == 1 else ''} (status, or more "
               f"than {VERIFY_TOL:g})"]
        for d in self.disagreements:
            values = ", ".join(f"{k} = {v:.8g}" for k, v in d["values"].items())
            path = CONTINUATION_PATHS[d["path"]] if 0 <= d["path"] < len(CONTINUATION_PATHS) else "unknown"

            def show(r):
                return (f"{STATUSES[r['status']]}, V_f {r['flutter_speed']:.9g} m/s, omega_f "
                        f"{r['flutter_frequency']:.9g} rad/s")

            line = (f"  case {d['case']} ({values}; path {d['path']}: {path}): sweep {show(d['sweep'])}; full path "
                    f"{show(d['full'])}")
            if "dense" in d:  # the arbiter (a report read back from a file has none)
                line += f"; dense k-method ({VERIFY_DENSE_POINTS} points) {show(d['dense'])}: {_verdict(d)}"
            out.append(line)
        return out

    def attributes(self) -> dict:
        """The report as HDF5 attributes (plain numbers and strings), for the writer of the result file:
        ``verify_fraction``, ``verify_seed``, ``verify_cases``, ``verify_speed_difference``,
        ``verify_frequency_difference``, ``verify_disagreements`` (count) and ``verify_disagreeing_cases``
        (comma-separated indices)."""
        return {"verify_fraction": float(self.fraction), "verify_seed": VERIFY_SEED,
                "verify_cases": int(self.cases.size), "verify_speed_difference": float(self.speed_difference),
                "verify_frequency_difference": float(self.frequency_difference),
                "verify_disagreements": len(self.disagreements),
                "verify_disagreeing_cases": ",".join(str(d["case"]) for d in self.disagreements)}


def _verdict(d) -> str:
    """Which of the sweep and the full path the dense arbiter of a disagreement ``d`` agrees with."""
    def same(r):
        return r["status"] == d["dense"]["status"] and (
            r["status"] != STATUS["flutter"] or abs(r["flutter_speed"] / d["dense"]["flutter_speed"] - 1) <= VERIFY_TOL)

    sweep, full = same(d["sweep"]), same(d["full"])
    return {(True, False): "the sweep's answer is the first onset", (False, True): "the full path's answer is the "
            "first onset", (True, True): "both agree with it"}.get((sweep, full), "neither agrees with it")


def verify_cases(cases: int, fraction: float) -> np.ndarray:
    """The indices of the cases ``--verify FRACTION`` recomputes: ``ceil(fraction * cases)`` distinct cases
    (at least one), drawn by ``numpy.random.default_rng([VERIFY_SEED, cases])`` and sorted, so a sweep's
    choice is reproducible."""
    if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 < fraction <= 1:
        raise PipelineError(f"--verify {fraction!r}: need a fraction 0 < FRACTION <= 1 of the cases")
    k = min(cases, max(1, math.ceil(fraction * cases)))
    return np.sort(np.random.default_rng([VERIFY_SEED, cases]).choice(cases, size=k, replace=False))


def verify_sweep(study, results, fraction: float, path=None) -> VerifyReport:
    """Recompute a reproducible random ``fraction`` of a finished sweep's cases by the full path (no continuation,
    :func:`evaluate_cases` with ``continuation=False``, in this process) and compare them with its answers.

    Parameters
    ----------
    study : Study
        The sweep's study.
    results : SweepResults
        The sweep's results (:func:`load_sweep` of its file).
    fraction : float
        Fraction of the cases [-], 0 < fraction <= 1 (:func:`verify_cases` picks them).
    path : ndarray of int, optional
        The path code of every case (the ``path`` column of :func:`run_sweep`'s records), for the report.
    """
    idx = verify_cases(results.cases, fraction)
    names = tuple(results.parameters)
    rows = np.stack([np.asarray(results.parameters[n], dtype=float)[idx] for n in names], axis=1)
    mine = {c: np.asarray(getattr(results, c))[idx] for c in ("flutter_speed", "flutter_frequency")}
    return _verify(study, fraction, names, idx, rows, np.asarray(results.status)[idx], mine,
                   None if path is None else np.asarray(path)[idx])


def _verify_chunks(study, spec, chunks, fraction: float) -> VerifyReport:
    """:func:`verify_sweep` of a sweep whose results are still the checkpoint's ``chunks`` (``(start, records,
    reasons)`` in case order): :func:`run_sweep` checks before it writes the file, so the report is part of it.
    Holds the chosen cases only (and one chunk)."""
    idx = verify_cases(spec.cases, fraction)
    rows = np.empty((idx.size, len(spec.names)))
    picked = np.zeros(idx.size, dtype=CASE_DTYPE)
    for start, records, _ in chunks:
        lo, hi = np.searchsorted(idx, [start, start + len(records)])
        if hi > lo:
            rows[lo:hi] = spec.rows(start, start + len(records))[idx[lo:hi] - start]
            picked[lo:hi] = records[idx[lo:hi] - start]
    mine = {c: picked[c] for c in ("flutter_speed", "flutter_frequency")}
    return _verify(study, fraction, spec.names, idx, rows, picked["status"], mine, picked["path"])


def _verify(study, fraction, names, idx, rows, status, mine, path) -> VerifyReport:
    """Recompute the cases ``idx`` (values ``rows``) by the full path; compare with the sweep's ``status`` and
    ``mine`` (flutter_speed, flutter_frequency) of the same cases; ``path`` their path codes or None."""
    import time

    from .run import chain_options

    opts = chain_options(study)
    t0 = time.perf_counter()
    full, _ = evaluate_cases(_base_values(study), names, rows, opts["modes"], opts["method"], opts["speed_min"],
                             opts["speed_max"], continuation=False)
    seconds = time.perf_counter() - t0
    flutters = (status == STATUS["flutter"]) & (full["status"] == STATUS["flutter"])
    diff = {}
    for c in mine:
        d = np.zeros(idx.size)
        d[flutters] = np.abs(mine[c][flutters] / full[c][flutters] - 1.0)
        diff[c] = d
    bad = (status != full["status"]) | (diff["flutter_speed"] > VERIFY_TOL) | (diff["flutter_frequency"] > VERIFY_TOL)
    disagreements = tuple(
        {"case": int(idx[i]), "values": {n: float(rows[i, j]) for j, n in enumerate(names)},
         "path": int(path[i]) if path is not None else -1,
         "sweep": {"status": int(status[i]), **{c: float(mine[c][i]) for c in mine}},
         "full": {"status": int(full["status"][i]), **{c: float(full[c][i]) for c in mine}},
         "dense": _dense_answer(study, names, rows[i], opts)}
        for i in np.nonzero(bad)[0])
    return VerifyReport(float(fraction), idx, float(diff["flutter_speed"].max(initial=0.0)),
                        float(diff["flutter_frequency"].max(initial=0.0)), disagreements, seconds)


#: reduced frequencies [-] of the arbiter of a disagreement (:func:`_dense_answer`): 40x the full path's seed sweep
VERIFY_DENSE_POINTS = 4000


def _dense_answer(study, names, row, opts) -> dict:
    """The arbiter of a case where the sweep and the full path disagree: the case's flutter point by the k-method
    on :data:`VERIFY_DENSE_POINTS` reduced frequencies, every crossing refined (the same model and speed range as
    the full path). Both the full path and continuation miss an instability narrower than their sampling (a hump
    near its birth); the dense sweep says which of the two found the first stable-to-unstable crossing.
    ``{"status", "flutter_speed" [m/s], "flutter_frequency" [rad/s]}``, NaN speeds when it has none."""
    from aero.analysis import analyse
    from aero.errors import AeroError
    from aero.flutter import flutter
    from modal import ModalError

    from .run import aero_options, sections_from
    from .study import build_structure

    p, implausible = _case_values(_base_values(study), names, np.asarray(row, dtype=float))
    nan = {"status": STATUS["failed"], "flutter_speed": math.nan, "flutter_frequency": math.nan}
    if implausible is not None:
        return nan
    try:
        sections = sections_from(p, p.get("segments"))
        extra = {"sections": sections} if "segments" in p else {}
        extra.update(aero_options(p))
        a = analyse(build_structure(p), sections[0], modes=opts["modes"], method="casadi", curves=False,
                    speed_min=opts["speed_min"], speed_max=opts["speed_max"], **extra)
        lo, hi = a.result.speed_range
        r = flutter(a.model, method="k", speed_min=lo, speed_max=hi, points=VERIFY_DENSE_POINTS,
                    divergence_speed=a.divergence_speed)
    except (ModalError, AeroError):
        return nan
    return {"status": STATUS[r.status], "flutter_speed": float(r.speed) if r.flutters else math.nan,
            "flutter_frequency": float(r.frequency) if r.flutters else math.nan}


# ------------------------------------------------------------------------------------------------- running
FORMAT = "aeromodal-sweep"
#: 2: statuses of aero.flutter.STATUSES + "failed" (1 had 0 flutter, 1 no flutter, 2 failed); /input/includes.
#: 3: random values drawn per block of RANDOM_BLOCK cases (2: one generator per case), the reasons as per-case
#: codes into a table of distinct reasons (reason_code, reason_table; 2: one string per case), every CASE_DTYPE
#: column; written a block at a time. 4: the /statistics group (and /verify with --verify); kind "sobol".
#: Versions 1 to 3 are still read.
FORMAT_VERSION = 4


class SweepInterrupted(PipelineError):
    """A sweep stopped before the end (Ctrl-C, SIGTERM, a killed worker, a lost scheduler); ``--resume``
    continues it from its checkpoint.

    ``exit_status`` is the command's exit status: 130 for Ctrl-C and 143 for SIGTERM (as for every other command),
    2 for a lost worker or scheduler.
    """

    def __init__(self, message: str, exit_status: int = 2):
        super().__init__(message)
        self.exit_status = exit_status


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: the sweep stops, keeping its checkpoint."""


def _base_values(study) -> dict:
    """The study's structure and aerodynamics values, as plain (picklable) dicts: the uniform keys or
    ``segments``, ``masses`` (lists of dicts), and the ``[aerodynamics]`` keys."""
    structure = study.tables.get("structure", {})
    base = {k: v for k, v in structure.items() if k not in ("segments", "masses")}
    if "segments" in structure:
        base["segments"] = [dict(t) for t in structure["segments"]]
    if "masses" in structure:  # a mass at a segment end moves with that end in every case (docs/conventions.md)
        base["masses"] = attached_masses(structure)
    base.update(study.tables.get("aerodynamics", {}))
    if "panels" in base:  # a read-only mapping of the study: a plain dict crosses to worker processes
        base["panels"] = dict(base["panels"])
    if base.get("matched_point"):
        raise StudyError(f"{study.path.name}: [aerodynamics] matched_point: a sweep analyses each case at the "
                         "study's Mach number; give mach instead (or run the matched point with aeromodal flutter)")
    if study.segmented:
        from .run import sections_of

        sections_of(study)  # every segment has a semichord and an elastic axis, the air a density: else one line
        return base
    missing = [k for k in ("semi_chord", "elastic_axis") if k not in base]
    if missing or ("density" not in base and "altitude" not in base):
        raise StudyError(f"{study.path.name}: a sweep needs [aerodynamics] semi_chord, elastic_axis and density "
                         "or altitude")
    return base


def _chunk_task(base, names, rows, modes, method, speed_min, speed_max, start, continuation=True):
    out, reasons = evaluate_cases(base, names, rows, modes, method, speed_min, speed_max, continuation)
    return start, out, reasons


def counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless ``n`` is 1: ``counted(1, "case") == "1 case"``, ``counted(0, "flutter
    case") == "0 flutter cases"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def duration_text(seconds: float) -> str:
    """A duration [s] as a person reads it: ``"6.2 ms"``, ``"310 ms"``, ``"2.9 s"``, ``"45 s"``, ``"12 min 5 s"``,
    ``"1 h 12 min"``, ``"50 d 7 h"`` (the two largest units, the second rounded; a zero second unit left out);
    ``"?"`` when not finite."""
    if not math.isfinite(seconds):
        return "?"
    seconds = max(0.0, float(seconds))
    if seconds < 0.00995:
        return f"{1e3 * seconds:.2g} ms"
    if seconds < 0.9995:
        return f"{round(1e3 * seconds)} ms"
    if seconds < 9.95:
        return f"{seconds:.2g} s"
    units = ((86400, "d"), (3600, "h"), (60, "min"), (1, "s"))
    for (big, name), (small, small_name) in zip(units, units[1:]):
        n = round(seconds / small)  # in the smaller unit, rounded
        if n * small >= big:
            a, b = divmod(n, big // small)
            return f"{a} {name}" + (f" {b} {small_name}" if b else "")
    return f"{round(seconds)} s"


def _rate_text(cases: int, seconds: float) -> str:
    """The rate of ``cases`` computed in ``seconds``: ``"41.3 cases/s"``, or the time a case below 1 case/s."""
    if cases <= 0 or not seconds > 0:
        return "no rate"
    rate = cases / seconds
    return f"{rate:.1f} cases/s" if rate >= 1.0 else f"{duration_text(seconds / cases)} a case"


#: a sweep whose first estimate (:class:`_Progress`) is longer than this [s] says so in one warning: a day
LONG_SWEEP = 86400.0


@dataclass(frozen=True)
class SweepTally:
    """What one :func:`run_sweep` computed, for its report.

    Attributes
    ----------
    cases : int
        Cases of the sweep [-].
    before : int
        Cases finished before this run, read from the checkpoint of an interrupted one (``--resume``) [-].
    computed : int
        Cases computed by this run [-].
    seconds : float
        Wall time of computing them [s] (the file's assembly and statistics not included).
    """

    cases: int
    before: int
    computed: int
    seconds: float

    def text(self) -> str:
        """One clause: ``"3000 cases computed in 73.20 s (41.0 cases/s)"``, after a resume ``"1000 cases computed
        in this run in 24.10 s (41.5 cases/s); 2000 done before the interruption (the checkpoint's)"``."""
        if not self.computed:
            return f"none computed in this run: all {counted(self.cases, 'case')} done before (the checkpoint's)"
        done = (f"{counted(self.computed, 'case')} computed{' in this run' if self.before else ''} in "
                f"{self.seconds:.2f} s ({_rate_text(self.computed, self.seconds)})")
        if self.before:
            done += f"; {self.before} done before the interruption (the checkpoint's)"
        return done


class _Progress:
    """The progress of a running sweep: the time left, a one-line bar on a terminal (silent otherwise), and one
    warning when the sweep will take longer than :data:`LONG_SWEEP`.

    The time left is estimated from the cases timed in warm workers (:meth:`timed`: the tasks a worker process
    ran after its first), ``cases left x mean time a case / workers``, once they cover :data:`PILOT_CHUNK` cases.
    Before that there is no estimate ("ETA ?"): what a case costs depends on the study (modes, method, segments,
    panels), from a millisecond to minutes, and a worker's first task also pays its start-up (imports, compiled
    kernels, casadi functions, the nominal flutter point that seeds continuation): 0.9 to 1.4 s for 8 three-mode
    Goland cases against 6.5 to 11.5 ms a case later (two runs, ``--workers 1`` on the shared 2-core machine), an
    estimate 12 to 18 times too long. A task also has a fixed cost of about 10 ms, so the one-case task that
    follows (sized from the first) gives 2 to 3 times too long, the first 8 warm cases 1.4 to 1.7 times. The
    first estimate therefore exists a fraction of a second after a worker's first task is back (in a pool the
    warm tasks are :data:`PILOT_CHUNK` cases already), and that is where a long sweep is told of."""

    def __init__(self, total, done, stream, enabled, sizer):
        import time

        self.total, self.done, self.stream, self.enabled, self.sizer = total, done, stream, enabled, sizer
        self.t0, self.start_done, self._time = time.perf_counter(), done, time.perf_counter
        self.warm_cases, self.warm_seconds = 0, 0.0  # cases timed in warm workers, and their time [s]
        self.told = False  # whether the first estimate has been looked at

    def timed(self, cases: int, seconds: float, warm: bool) -> None:
        """A task of ``cases`` cases took ``seconds`` [s] in its worker; ``warm``: not the worker's first."""
        if warm and cases > 0:
            self.warm_cases += cases
            self.warm_seconds += seconds

    def left(self) -> float:
        """The estimated time left [s]; NaN before the warm tasks cover :data:`PILOT_CHUNK` cases."""
        if self.warm_cases < min(PILOT_CHUNK, self.total - self.start_done):
            return math.nan
        return (self.total - self.done) * (self.warm_seconds / self.warm_cases) / max(1, self.sizer.workers)

    def update(self, k):
        self.done += k
        left = self.left()
        if not self.told and math.isfinite(left):
            self.told = True
            if left > LONG_SWEEP:
                self._warn_long(left)
        if not self.enabled:
            return
        dt = max(self._time() - self.t0, 1e-9)
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        self.stream.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{counted(self.total, 'case')}, "
                          f"{_rate_text(self.done - self.start_done, dt)}, ETA {duration_text(left)}   ")
        self.stream.flush()

    def _warn_long(self, left: float) -> None:
        import logging

        workers = max(1, self.sizer.workers)
        if self.enabled:
            self.stream.write("\n")  # off the bar's line
        logging.getLogger("aeromodal").warning(
            "this sweep will take about %s: %s left at %s a case on %s (timed after each worker's first task); "
            "fewer cases ([sweep] samples, a coarser grid) or more workers (--workers, or a Dask cluster with "
            "--scheduler) make it shorter, and Ctrl-C keeps the finished cases for --resume",
            duration_text(left), counted(self.total - self.done, "case"),
            duration_text(self.warm_seconds / self.warm_cases), counted(workers, "worker"))

    def close(self):
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# ---------------------------------------------------------------------------------------------- checkpoint
CHECKPOINT_FORMAT = "aeromodal-sweep-checkpoint"
#: 2: chunks of any size (each file says where it starts and holds its cases), the values of format 3's draw
#: (:func:`_draw`); version 1 (fixed chunks, one generator per case) is refused with the hint --force
CHECKPOINT_VERSION = 2
_HEADER = "header.json"
_CHUNK = re.compile(r"^chunk-(?P<start>[0-9]{9,})\.json$")
#: a temporary of a checkpoint file (pipelines._io.atomic_path names them so)
_TEMPORARY = re.compile(r"^\.(?:header\.json|chunk-[0-9]{9,}\.json)\.[A-Za-z0-9_-]+\.[0-9]+\.[a-z0-9_]+\.part$")


_RESUME_HINT = ("the checkpoint keeps every chunk finished before: free some space, then run again with "
                "--resume")


def _write_file(path, text: str) -> None:
    """Write ``path`` whole or not at all (:func:`pipelines._io.atomic_path`: a temporary beside it, fsync,
    rename); a failed write (disk full, ...) is one line naming ``path``, finished chunks kept for --resume."""
    from ._io import atomic_path

    with atomic_path(path, force=True, hint=_RESUME_HINT, clean=False) as tmp:  # finished() cleans once
        tmp.write_text(text, encoding="utf-8")


class _Checkpoint:
    """The checkpoint of a running sweep: the directory ``<output>.part/``, valid at every instant.

    * ``header.json``: format, version, input digest, cases, kind, parameters. The directory is created under a
      temporary name with its header and then renamed into place, so ``<output>.part`` always has a header.
    * ``chunk-<start>.json``: the records and reasons of the cases ``start ...`` of one finished chunk (any number of
      cases: the chunk sizes of a run are chosen as it goes, :class:`_ChunkSizer`), each written through
      :func:`pipelines._io.atomic_path` (a temporary ``.chunk-<start>.json.<host>.<pid>.<random>.part``, fsynced and
      renamed): a half-written chunk is never visible. Floats are written by ``repr``, which reads back to the same
      bits. The swept values are not stored: they are a function of the sweep and the case index.

    Nothing is ever rewritten in place, so a kill at any moment leaves a readable checkpoint. Temporaries of dead
    writers are removed when the checkpoint is read (:meth:`finished`), and the staging directory of a creation
    killed before its rename by the next creation. Nothing of a chunk is held in memory once written: the final
    file is assembled by reading the chunks back one at a time (:meth:`read`).
    """

    def __init__(self, path, header):
        self.path, self.header = path, header

    @classmethod
    def create(cls, path, header: dict) -> "_Checkpoint":
        import json
        import os
        import shutil
        import tempfile

        from ._io import remove_stale_staging, temporary_prefix

        remove_stale_staging(path)  # directories of creations killed before their rename
        tmp = Path(tempfile.mkdtemp(prefix=temporary_prefix(path), suffix=".part", dir=path.parent))
        try:
            _write_file(tmp / _HEADER, json.dumps(header, sort_keys=True))
            os.rename(tmp, path)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return cls(path, header)

    @classmethod
    def open(cls, path, header: dict) -> "_Checkpoint":
        """The checkpoint at ``path`` if it belongs to the sweep described by ``header``; a one-line error
        (:class:`OutputError` unreadable, :class:`StudyError` another study's) otherwise."""
        import json

        what = f"{path.name}"
        if not path.is_dir():
            raise OutputError(f"{what} is not a sweep checkpoint directory of this aeromodal version (an older "
                              "sweep's checkpoint file?): pass --force to discard it and start again")
        try:
            found = json.loads((path / _HEADER).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise OutputError(f"{what}/{_HEADER} is missing or unreadable ({type(exc).__name__}): not a sweep "
                              "checkpoint; pass --force to discard it and start again") from None
        if not isinstance(found, dict) or found.get("format") != CHECKPOINT_FORMAT:
            raise OutputError(f"{what} is not an aeromodal sweep checkpoint: pass --force to discard it and start "
                              "again")
        if found.get("version") != CHECKPOINT_VERSION:
            raise OutputError(f"{what} is a checkpoint of version {found.get('version')!r}, this aeromodal writes "
                              f"{CHECKPOINT_VERSION}: pass --force to discard it and start again")
        if any(found.get(k) != header[k] for k in ("input_digest", "cases", "parameters", "kind")):
            raise StudyError(f"{what}: the checkpoint belongs to another sweep: the study, its includes or the "
                             "aeromodal code changed since (input digest differs), or its cases or parameters differ; "
                             "pass --force to discard it and start again")
        return cls(path, found)

    def _chunk_path(self, start):
        return self.path / f"chunk-{start:09d}.json"

    def _load(self, path, start, cases):
        """``(records, reasons)`` of the chunk file ``path`` that starts at case ``start``; ValueError (or
        OSError, KeyError, TypeError) when it is not one of this sweep's."""
        import json

        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        n = len(doc["rows"])
        if doc["start"] != start or n < 1 or start + n > cases or len(doc["reasons"]) != n:
            raise ValueError("wrong cases")
        records = np.array([tuple(r) for r in doc["rows"]], dtype=CASE_DTYPE)
        return records, [str(r) for r in doc["reasons"]]

    def finished(self, cases: int) -> list:
        """``[(start, count), ...]``, in case order, of the runs of adjacent readable finished chunks (each read to
        check it, not kept); a chunk file that does not read back as one of this sweep's, or overlaps one before
        it, is logged and removed (its cases are computed again: each case is a pure function of the inputs)."""
        import logging
        import os

        from ._io import remove_stale

        log = logging.getLogger("aeromodal")
        remove_stale(self.path / "*")  # temporaries of writers killed mid-chunk
        starts = sorted(int(m["start"]) for m in map(_CHUNK.match, os.listdir(self.path)) if m is not None)
        out, end = [], 0
        for start in starts:
            path = self._chunk_path(start)
            try:
                if start < end:
                    raise ValueError(f"overlaps the chunk before, which ends at case {end}")
                n = len(self._load(path, start, cases)[1])
            except (OSError, ValueError, KeyError, TypeError) as exc:
                log.warning("%s/%s is not a readable chunk of this sweep (%s); computing its cases again",
                            self.path.name, path.name, exc)
                path.unlink(missing_ok=True)  # so that the chunks read back in order (:meth:`chunks`) skip it
                continue
            if out and out[-1][0] + out[-1][1] == start:  # one run of adjacent chunks: one entry
                out[-1] = (out[-1][0], out[-1][1] + n)
            else:
                out.append((start, n))
            end = start + n
        return out

    def chunks(self, cases: int):
        """``(start, records, reasons)`` of every chunk in case order, read back one at a time: each chunk file
        names the next one (the case after its last), so nothing of the ones before is kept."""
        start = 0
        while start < cases:
            records, reasons = self.read(start, cases)
            yield start, records, reasons
            start += len(reasons)
            del records, reasons

    def read(self, start: int, cases: int):
        """``(records, reasons)`` of the finished chunk starting at case ``start`` (checked by :meth:`finished`)."""
        path = self._chunk_path(start)
        try:
            return self._load(path, start, cases)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise OutputError(f"{self.path.name}/{path.name} changed while the sweep was written ({one_line(exc)}): "
                              "run again with --resume") from None

    def record(self, start: int, records, reasons) -> None:
        """Store one finished chunk (atomically)."""
        import json

        doc = {"start": int(start), "rows": records.tolist(), "reasons": list(reasons)}
        _write_file(self._chunk_path(start), json.dumps(doc))

    def remove(self) -> None:
        _remove_checkpoint(self.path)


def _remove_checkpoint(path) -> None:
    """Delete a checkpoint: an old-format checkpoint file, or this format's directory and only the files it
    writes; anything else in it is the user's and stops the removal with :class:`OutputError`."""
    import os

    if not path.is_dir() or path.is_symlink():
        path.unlink()
        return
    for entry in os.scandir(path):
        if entry.name == _HEADER or _CHUNK.match(entry.name) or _TEMPORARY.match(entry.name):
            os.unlink(entry.path)
    try:
        path.rmdir()
    except OSError:
        raise OutputError(f"{path.name} holds files aeromodal did not write; move them away and run again") from None


# ------------------------------------------------------------------------------------------------- running
def _whole(name: str, value, default=None) -> int:
    """``value`` as a count >= 1: a one-line :class:`PipelineError` for a number < 1, TypeError for a non-int."""
    import numbers

    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 1:
        raise PipelineError(f"{name} {int(value)}: need a whole number >= 1")
    return int(value)


#: per-task overhead [s] of each executor, measured on the 2-core machine (docs/sweeps.md, "Chunk sizes"): the
#: scheduling of one task (local pool ~1 ms, Dask LocalCluster 3.5 to 12 ms) plus the parent's checkpoint write
#: of its chunk (~2 ms, fsync included); "process" is --workers 1 (no scheduling)
TASK_OVERHEAD = {"process": 0.002, "local": 0.003, "dask": 0.015}
#: a task lasts at least this many times its executor's overhead, so that the overhead stays under 1/20 = 5 %
OVERHEAD_FACTOR = 20
#: a task lasts at most about this long [s]: what a kill loses per worker, and the progress bar's step
TASK_SECONDS_MAX = 10.0
#: cases of a task before any case has been timed
PILOT_CHUNK = 8
#: cases of a task at most (one chunk's values, records and JSON are held at once)
CHUNK_MAX = 8192
#: tasks per worker at least over what is left to assign, so that the workers finish together
TASKS_PER_WORKER = 2


class _ChunkSizer:
    """The number of cases of the next task: ``fixed`` when the user gave one, otherwise chosen from the measured
    cost of a case (the least time per case of the tasks finished so far: the first task of a worker also pays its
    start-up) so that a task lasts ``OVERHEAD_FACTOR`` times its executor's :data:`TASK_OVERHEAD`, at most
    :data:`TASK_SECONDS_MAX` and :data:`CHUNK_MAX` cases, and the cases left to assign make at least
    :data:`TASKS_PER_WORKER` tasks per worker (not in this process, ``--workers 1``). Before the first task is
    back, :data:`PILOT_CHUNK` cases."""

    def __init__(self, fixed, workers: int, executor: str):
        self.fixed, self.workers, self.overhead = fixed, max(1, workers), TASK_OVERHEAD[executor]
        self.balance = executor != "process"  # in this process one task follows the other: nothing to balance
        self.per_case = None  # [s]

    def observe(self, cases: int, seconds: float) -> None:
        if cases > 0 and seconds > 0:
            t = seconds / cases
            self.per_case = t if self.per_case is None else min(self.per_case, t)

    def size(self, unassigned: int) -> int:
        if self.fixed is not None:
            n = self.fixed
        else:
            if self.per_case is None:
                n = PILOT_CHUNK
            else:
                n = math.ceil(OVERHEAD_FACTOR * self.overhead / self.per_case)
                n = min(n, max(1, int(TASK_SECONDS_MAX / self.per_case)))
            n = min(n, CHUNK_MAX)
            if self.balance:
                n = min(n, math.ceil(unassigned / (TASKS_PER_WORKER * self.workers)))
        n = max(1, min(n, unassigned))
        return n


class _Tasks:
    """The tasks of a sweep, made one at a time as the executor asks for them (so that only the chunks in flight
    are in memory): the cases of ``ranges`` (``[(start, stop), ...]``, the ones without a finished chunk) cut into
    chunks by ``sizer``; ``make(start, stop)`` is the task of the cases ``start .. stop - 1``. Each task's time
    goes to ``sizer`` and to ``progress`` (a :class:`_Progress`, optional)."""

    def __init__(self, ranges, sizer: _ChunkSizer, make, progress=None):
        self.ranges, self.sizer, self.make, self.progress = list(ranges), sizer, make, progress

    def observe(self, cases: int, seconds: float, warm: bool = False) -> None:
        """A task of ``cases`` cases took ``seconds`` [s]; ``warm``: its worker had run a task before."""
        self.sizer.observe(cases, seconds)
        if self.progress is not None:
            self.progress.timed(cases, seconds, warm)

    def __iter__(self):
        unassigned = sum(b - a for a, b in self.ranges)
        for a, b in self.ranges:
            while a < b:
                n = min(self.sizer.size(unassigned), b - a)
                yield self.make(a, a + n)
                a += n
                unassigned -= n


#: tasks this process has run (:func:`_timed_chunk_task`): the first one also pays the process's start-up
_TASKS_RUN = 0


def _timed_chunk_task(*task):
    """``(seconds, warm, result)``: :func:`_chunk_task`'s result, the time it took [s] (for :class:`_ChunkSizer`
    and :class:`_Progress`) and whether this process had run a task before (its first pays the start-up)."""
    import time

    global _TASKS_RUN
    warm = _TASKS_RUN > 0
    t0 = time.perf_counter()
    result = _chunk_task(*task)
    seconds = time.perf_counter() - t0
    _TASKS_RUN += 1
    return seconds, warm, result


def _gaps(done, cases: int) -> list:
    """The ranges ``[(start, stop), ...]`` of the cases not covered by ``done`` (sorted ``(start, count)``)."""
    out, at = [], 0
    for start, n in done:
        if start > at:
            out.append((at, start))
        at = max(at, start + n)
    if at < cases:
        out.append((at, cases))
    return out


def run_sweep(study, output, workers: int | None = None, scheduler: str | None = None, dask_local: bool = False,
              resume: bool = False, force: bool = False, chunk: int | None = None, progress=None, load: bool = True,
              verify: float | None = None, on_verify=None, on_done=None, _stop_after=None):
    """Run every case of ``study``'s sweep; write ``output`` (HDF5) in case order; return the final arrays.

    Parameters
    ----------
    study : Study
        With ``[sweep]``, ``[structure]`` and ``[aerodynamics]``; ``[flutter]`` modes, method, speed_min and
        speed_max apply to every case.
    output : path-like
        Result file [path]. While running, finished chunks are checkpointed in the directory ``<output>.part``
        (see :class:`_Checkpoint`); the final file is assembled from them chunk by chunk (atomically) when every
        case is done.
    workers : int, optional
        Processes (local) or Dask workers [-], >= 1; default all cores. 1 runs in this process.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``).
    dask_local : bool
        Start a Dask LocalCluster with ``workers`` workers.
    resume : bool
        Continue from the checkpoint of an interrupted run, without recomputing finished cases.
    force : bool
        Overwrite an existing ``output``; discard an existing checkpoint unless ``resume``.
    chunk : int, optional
        Cases per task [-], >= 1; default: chosen as the sweep runs (:class:`_ChunkSizer`: scheduling overhead
        under 5 %). The file does not depend on it.
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).
    load : bool
        Return the records and reasons (read back from ``output``); False returns ``(spec, None, None)`` and the
        memory of the sweep does not grow with its cases.
    verify : float, optional
        ``--verify FRACTION``: when every case is done, recompute this fraction of them by the full path
        (:func:`verify_sweep`'s check, on the checkpoint) and store the report in the file (``/verify``).
    on_verify : callable, optional
        Called with the :class:`VerifyReport` before the file is written (the CLI prints it).
    on_done : callable, optional
        Called with a :class:`SweepTally` (the cases computed by this run, those finished before it, and the
        time) when every case is done, before the file is written (the CLI reports it).

    Returns
    -------
    spec : SweepSpec
    records : ndarray of CASE_DTYPE, (cases,) or None
        Per case: flutter_speed [m/s], flutter_frequency [rad/s], reduced_frequency [-], divergence_speed [m/s],
        status (:data:`STATUS`), and any further :data:`CASE_DTYPE` column.
    reasons : list of str or None
        Why each case did not flutter or failed ("" for a flutter point).

    Ctrl-C, SIGTERM, a killed worker and a lost Dask scheduler or worker raise :class:`SweepInterrupted` and keep
    the checkpoint; any other exception (a bug) propagates as itself.
    """
    import os
    import sys
    import time

    from ._io import check_target
    from .results import input_digest

    if scheduler is not None and scheduler_problem(scheduler):
        raise PipelineError(scheduler_problem(scheduler))
    spec = sweep_spec(study)
    base = _base_values(study)
    workers = _whole("--workers", workers, os.cpu_count() or 1)
    if not scheduler and workers > max_workers():
        raise PipelineError(f"--workers {workers}: at most {max_workers()} local workers "
                            f"({WORKERS_PER_CORE} x {os.cpu_count() or 1} cores; each takes about 240 MB)")
    chunk = _whole("chunk", chunk)
    if verify is not None:
        verify_cases(spec.cases, verify)  # a bad fraction: one line before any work
    out = Path(output)
    part = out.with_name(out.name + ".part")
    digest = input_digest(study)
    header = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "input_digest": digest,
              "cases": spec.cases, "parameters": list(spec.names), "kind": spec.kind}
    if resume and out.is_file() and part.exists():
        if _finished_before(out, part, header):  # killed after writing the result, before removing the checkpoint
            if on_done is not None:
                on_done(SweepTally(spec.cases, spec.cases, 0, 0.0))
            return _returned(spec, out, load)
    check_target(out, force, inputs=[study.path, *study.included])
    if os.path.lexists(part) and not resume:
        if not force:
            raise StudyError(f"{part.name} exists (an interrupted sweep): pass --resume to continue it or --force "
                             "to start again")
        _remove_checkpoint(part)
    if resume and os.path.lexists(part):
        try:
            ck = _Checkpoint.open(part, header)
        except PipelineError:
            if not force:
                raise
            _remove_checkpoint(part)  # --resume --force: a checkpoint that cannot be continued is discarded
            ck = _Checkpoint.create(part, header)
    else:
        ck = _Checkpoint.create(part, header)
    done = ck.finished(spec.cases)  # [(start, count)] of the runs of finished chunks: the chunks stay on disk
    count = sum(n for _, n in done)  # finished cases (a number: nothing grows with the chunks)
    from .run import chain_options

    opts = chain_options(study)  # the study's [flutter] options, read where aeromodal flutter reads them
    modes, method, vmin, vmax = opts["modes"], opts["method"], opts["speed_min"], opts["speed_max"]
    executor = "dask" if scheduler or dask_local else "local" if workers > 1 else "process"
    sizer = _ChunkSizer(chunk, workers, executor)
    before = count
    bar = _Progress(spec.cases, count, sys.stderr, sys.stderr.isatty() if progress is None else progress, sizer)
    tasks = _Tasks(_gaps(done, spec.cases), sizer,
                   lambda a, b: (base, spec.names, spec.rows(a, b), modes, method, vmin, vmax, a), bar)

    def record(start, records, reasons):
        ck.record(start, records, reasons)
        nonlocal count
        count += len(reasons)
        bar.update(len(reasons))

    def stopped(why, status=2):
        bar.close()
        return SweepInterrupted(f"sweep {why} after {count} of {counted(spec.cases, 'case')}; the checkpoint "
                                f"{part.name} keeps them: run again with --resume", status)

    lost = _lost_worker_errors(scheduler or dask_local)
    try:
        with _interrupts_once():
            _execute(tasks, record, workers, scheduler, dask_local, _stop_after)
    except KeyboardInterrupt as exc:
        term = isinstance(exc, _Terminated)
        raise stopped("interrupted" + (" (SIGTERM)" if term else ""), 143 if term else 130) from None
    except lost as exc:
        raise stopped(f"stopped ({type(exc).__name__}: {one_line(exc)})") from None
    except _ConnectFailed:
        if not count:  # nothing to resume: leave no checkpoint that would refuse the next run
            ck.remove()
        raise
    bar.close()
    if on_done is not None:
        on_done(SweepTally(spec.cases, before, count - before, time.perf_counter() - bar.t0))
    report = None
    if verify is not None:
        report = _verify_chunks(study, spec, ck.chunks(spec.cases), verify)
        if on_verify is not None:
            on_verify(report)
    _write_sweep(out, study, spec, ck.chunks(spec.cases), verify=report)
    ck.remove()
    return _returned(spec, out, load)


def _returned(spec, out, load: bool):
    """What :func:`run_sweep` returns: ``(spec, records, reasons)`` read back from ``out``, or ``(spec, None,
    None)``."""
    if not load:
        return spec, None, None
    r = load_sweep(out)
    return spec, r.records, list(r.reason_text)


def _finished_before(out, part, header) -> bool:
    """Whether ``out`` is the result of the sweep of ``header`` whose checkpoint ``part`` was not yet removed
    (killed in between); if so the checkpoint is removed."""
    import h5py

    from .results import ResultsFileError

    try:
        _Checkpoint.open(part, header)
        with h5py.File(out, "r") as f:
            if f.attrs.get("format") != FORMAT or int(f.attrs.get("format_version", 1)) != FORMAT_VERSION:
                return False
            same = (_text(f["input"].attrs.get("input_digest", "")) == header["input_digest"]
                    and int(f.attrs["cases"]) == header["cases"])
    except (PipelineError, ResultsFileError, OSError, KeyError, ValueError, TypeError):
        return False
    if same:
        _remove_checkpoint(part)
    return same


def _lost_worker_errors(dask: bool) -> tuple:
    """The exceptions that mean "a worker or the scheduler was lost": the sweep can resume."""
    from concurrent.futures.process import BrokenProcessPool

    errors = [BrokenProcessPool]
    if dask:
        from concurrent.futures import CancelledError

        try:
            from distributed import KilledWorker
            from distributed.comm.core import CommClosedError
        except ImportError:  # pragma: no cover - run_sweep reports a missing Dask
            pass
        else:
            errors += [KilledWorker, CommClosedError, CancelledError]  # CancelledError: the scheduler dropped them
    return tuple(errors)


@contextmanager
def _interrupts_once():
    """While the sweep runs (main thread only): the first Ctrl-C or SIGTERM raises KeyboardInterrupt
    (:class:`_Terminated` for SIGTERM); later ones are ignored, so that a user pressing Ctrl-C again and again
    cannot break the bounded shutdown that keeps the checkpoint and stops the workers.

    A SIGTERM is passed on as a SIGINT (``signal.raise_signal``), whose handler raises :class:`_Terminated`: a
    case computed in this process (``--workers 1``) may be inside a CasADi call, which clears an exception raised
    there (the sweep went on, or stopped with CasADi's RuntimeError, exit 70), and
    :class:`aero._casadi.DeferredInterrupts` holds a SIGINT back until the call returns."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    first, raised = [], []  # the first signal; whether the interrupt has been raised

    def handler(signum, frame):
        if raised:
            return
        if not first:
            first.append(signum)
            if signum == signal.SIGTERM:
                signal.raise_signal(signal.SIGINT)  # raised by the SIGINT handler, which CasADi's calls defer
                return
        elif signum != signal.SIGINT:  # a second SIGTERM while the first one's SIGINT is held back
            return
        raised.append(signum)
        raise _Terminated() if first[0] == signal.SIGTERM else KeyboardInterrupt()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def _signals_deferred(*signums):
    """Block ``signums`` in this thread (POSIX): processes started meanwhile inherit the block, so a Ctrl-C sent
    to the terminal's process group never reaches a worker; this process gets it when the block ends."""
    import signal
    import threading

    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, signums)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _worker_init(parent: int) -> None:
    """Initializer of a local worker process: ignore Ctrl-C (the parent stops the sweep and the workers) and
    die with the parent (``parent``, its pid) however it ends, SIGKILL included."""
    import os
    import signal
    import sys
    import threading
    import time

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:  # the kernel kills this process when the thread that started it ends (run_sweep's, which waits)
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl: the watcher below still works
            pass
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)

    def watch():  # portable: poll the parent pid; an orphan is re-parented
        while True:
            time.sleep(0.2)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="aeromodal-parent-watch", daemon=True).start()


def _stop_pool(pool, grace: float = 2.0) -> None:
    """Stop ``pool`` now, in bounded time: cancel what is queued, terminate and then kill its processes, join
    the pool's manager thread with a timeout. Further Ctrl-Cs during this are ignored (it cannot hang)."""
    import signal
    import threading
    import time

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        processes = list((getattr(pool, "_processes", None) or {}).values())
        manager = getattr(pool, "_executor_manager_thread", None)
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
        deadline = time.monotonic() + grace
        for p in processes:
            p.join(max(0.0, deadline - time.monotonic()))
        for p in processes:
            if p.is_alive():
                p.kill()
                p.join(1.0)
        if manager is not None:
            manager.join(grace)  # so that the interpreter's atexit join of it returns at once
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _dask_quiet():
    """Whether Dask's INFO logging is to be silenced: unless the "aeromodal" logger is at INFO or below (-v)."""
    import logging

    return logging.getLogger("aeromodal").getEffectiveLevel() > logging.INFO


#: the environment of a local worker process: one BLAS / numba thread each (with their default thread pools, two
#: workers on two cores spin against each other, measured 7x slower per case)
SINGLE_THREADED = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}


@contextmanager
def environment(values: dict):
    """Set the environment variables ``values`` (name -> text) inside the block, and restore each one (or its
    absence) after it, whatever happens."""
    import os

    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _execute(tasks, record, workers, scheduler, dask_local, stop_after):
    """Run the tasks of ``tasks`` (a :class:`_Tasks`, made as they are submitted: at most two per worker in
    flight, so that the chunks in memory do not grow with the cases) and hand each result to ``record`` as it
    arrives (any order); each task's time goes back to ``tasks.observe`` for the size of the next ones."""
    count = 0

    def handle(timed):
        nonlocal count
        seconds, warm, result = timed
        tasks.observe(len(result[2]), seconds, warm)
        record(*result)
        count += 1
        if stop_after is not None and count >= stop_after:
            raise KeyboardInterrupt  # tests: simulate Ctrl-C after some tasks

    if scheduler or dask_local:
        _execute_dask(tasks, handle, workers, scheduler, dask_local)
        return
    if workers == 1:
        for t in tasks:
            handle(_timed_chunk_task(*t))
        return
    import multiprocessing
    import os
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from itertools import islice

    # fresh worker interpreters with one BLAS / numba thread each (SINGLE_THREADED)
    with environment(SINGLE_THREADED):  # kept until the pool is shut down: workers start lazily, at submission
        import signal

        pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_worker_init, initargs=(os.getpid(),))
        try:
            source = iter(tasks)
            with _signals_deferred(signal.SIGINT, signal.SIGTERM):  # workers are started here, immune to Ctrl-C
                pending = {pool.submit(_timed_chunk_task, *t) for t in islice(source, 2 * workers)}
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    handle(fut.result())
                pending |= {pool.submit(_timed_chunk_task, *t) for t in islice(source, len(finished))}
        except BaseException:
            _stop_pool(pool)
            raise
        pool.shutdown(wait=True)


#: the forms of a Dask scheduler address accepted: ``[scheme://]host:port``, host a name, IPv4 or [IPv6]
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_ADDRESS = re.compile(r"^(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
                      r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
                      r":(?P<port>[0-9]{1,5})$")


def scheduler_problem(address) -> str | None:
    """Why ``address`` is not a Dask scheduler address of the form ``[scheme://]host:port`` (scheme one of
    :data:`SCHEDULER_SCHEMES`, port 1..65535), or None. Only the form is checked; connecting is :func:`run_sweep`'s."""
    m = _ADDRESS.match(address) if isinstance(address, str) else None
    if m is not None and (m["scheme"] or "tcp").lower() in SCHEDULER_SCHEMES and 1 <= int(m["port"]) <= 65535:
        return None
    return (f"--scheduler {address!r} is not a Dask scheduler address: expected [scheme://]host:port, e.g. "
            f"tcp://127.0.0.1:8786 (scheme {', '.join(SCHEDULER_SCHEMES)}; port 1 to 65535)")


class _ConnectFailed(PipelineError):
    """The Dask scheduler could not be reached: nothing ran."""


#: the script every LocalCluster worker runs as it starts (a Dask worker preload, given as its text): ignore
#: Ctrl-C. The terminal sends it to the whole process group; this process stops the sweep and the cluster, and the
#: workers' own handler (asyncio's) printed a KeyboardInterrupt traceback each. (Blocking SIGINT while the
#: cluster starts, as for the local pool, does not reach them: Dask's threads that start them unblock it.)
_DASK_WORKER_PRELOAD = ("import signal\n"
                        "signal.signal(signal.SIGINT, signal.SIG_IGN)  # aeromodal: the sweep stops on Ctrl-C\n")


def _execute_dask(tasks, handle, workers, scheduler, dask_local):
    import logging

    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise PipelineError("Dask is not installed: pip install 'aeromodal[dask]' (dask[distributed])") from None
    quiet = _dask_quiet()
    dlog = logging.getLogger("distributed")
    saved = dlog.level
    if quiet:  # Dask's own config logs INFO (nanny, scheduler, worker lines) through our handler: keep errors
        dlog.setLevel(logging.ERROR)
    cluster = client = None
    try:
        if dask_local:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR if quiet else False, preload=[_DASK_WORKER_PRELOAD],
                                   env={k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                         "NUMBA_NUM_THREADS")})
        try:
            client = Client(cluster if cluster is not None else scheduler)
        except (OSError, TimeoutError) as exc:
            import dask

            timeout = dask.config.get("distributed.comm.timeouts.connect", "?")
            raise _ConnectFailed(f"cannot connect to the Dask scheduler {scheduler!r}: tried for {timeout} "
                                 f"(distributed.comm.timeouts.connect) and got {one_line(exc)}; check that the "
                                 "scheduler runs at that address (--scheduler)") from None
        from itertools import islice

        if not dask_local:  # a cluster of its own: as many tasks in flight as it has worker threads, twice
            workers = max(1, sum(client.nthreads().values()))
            tasks.sizer.workers = workers
        source = iter(tasks)
        futures = as_completed([client.submit(_timed_chunk_task, *t, pure=False)
                                for t in islice(source, 2 * workers)])
        try:
            for fut in futures:  # at most two tasks per worker in flight: one more as each one ends
                handle(fut.result())
                for t in islice(source, 1):
                    futures.add(client.submit(_timed_chunk_task, *t, pure=False))
        except BaseException:
            client.cancel(list(futures.futures))
            raise
    finally:
        if client is not None:
            client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)
        dlog.setLevel(saved)


#: cases per write of the sweep file: the assembly re-blocks the chunks (of any size) into blocks of this many
#: cases, so that the file's bytes do not depend on how the cases were chunked
WRITE_BLOCK = 4096
#: distinct reasons remembered while the file is assembled (each is stored once in ``reason_table``); a reason
#: beyond that many distinct ones gets a new entry even when it repeats, so that the memory stays bounded
REASON_MEMO = 4096


class _DeferredWriteErrors:
    """The file object that h5py's ``fileobj`` driver writes the sweep file through: a write that fails for lack of
    space or permission (an errno of :data:`pipelines._io.WRITE_ERRNOS`) is remembered instead of raised inside
    HDF5 (an HDF5 object whose writes failed prints tracebacks and can crash the interpreter at exit), and the
    file position moves on as if written. :func:`_streamed_hdf5` raises it, naming the file, once HDF5 has closed
    it cleanly."""

    def __init__(self, path):
        self.path, self.error = Path(path), None
        self._f = open(path, "r+b", buffering=0)

    def _failed(self, exc) -> None:
        from ._io import WRITE_ERRNOS

        if not isinstance(exc, OSError) or exc.errno not in WRITE_ERRNOS:
            raise exc
        if self.error is None:
            self.error = exc

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        if self.error is None:
            try:
                done = 0
                while done < len(view):
                    done += self._f.write(view[done:]) or 0
                return len(view)
            except OSError as exc:
                self._failed(exc)
        self._f.seek(len(view), 1)
        return len(view)

    def readinto(self, b) -> int:
        view = memoryview(b).cast("B")
        n = self._f.readinto(view) or 0
        view[n:] = bytes(len(view) - n)  # past the end (a write that failed): zeros, as HDF5 expects of new space
        return len(view)

    def read(self, size=-1) -> bytes:
        return self._f.read(size)

    def seek(self, offset, whence=0) -> int:
        return self._f.seek(offset, whence)

    def tell(self) -> int:
        return self._f.tell()

    def truncate(self, size=None) -> int:
        try:
            return self._f.truncate(size)
        except OSError as exc:
            self._failed(exc)
            return self._f.tell() if size is None else size

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._f.close()


@contextmanager
def _streamed_hdf5(path):
    """Yield a new HDF5 file (``h5py.File``) written straight to ``path`` a piece at a time (libver v108, no
    creation order tracking, as :func:`pipelines.store.hdf5_image`), through :class:`_DeferredWriteErrors`: a
    full disk is one ``OSError`` naming ``path`` after HDF5 has closed the file, never a failed HDF5 object."""
    import h5py

    Path(path).touch()
    raw = _DeferredWriteErrors(path)
    try:
        f = h5py.File(raw, "w", libver=("v108", "v108"), track_order=False)
        try:
            yield f
        finally:
            f.close()
    finally:
        raw.close()
    if raw.error is not None:
        e = raw.error
        raise OSError(e.errno, e.strerror, str(path))


def _column(f, name: str, cases: int, dtype, units: str, description: str):
    """An empty dataset of ``cases`` entries (contiguous, no time stamps) with its ``units`` and ``description``."""
    ds = f.create_dataset(name, shape=(cases,), dtype=dtype, track_times=False)
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    return ds


def _write_sweep(out, study, spec, chunks, verify=None):
    """Write the sweep file ``out`` (atomically: a temporary beside it, renamed when complete) from ``chunks``:
    the cases (:func:`_assemble`), then their statistics (:func:`_write_statistics`, read back from the
    temporary) and the ``--verify`` report ``verify`` (:class:`VerifyReport`) if any (:func:`_write_verify`)."""
    from ._io import atomic_path

    hint = (f"{out.name} is left as it was and the checkpoint {out.name}.part keeps every case: free some space, "
            "then run again with --resume")
    with atomic_path(out, force=True, hint=hint) as tmp:
        with _streamed_hdf5(tmp) as f:
            _assemble(f, study, spec, chunks)
            _write_statistics(f, study, spec)
            if verify is not None:
                _write_verify(f, verify)


def _assemble(f, study, spec, chunks) -> None:
    """Write the sweep into the empty HDF5 file ``f`` from ``chunks``, an iterable of ``(start, records,
    reasons)`` (:data:`CASE_DTYPE` records) in case order that covers every case once.

    One chunk is taken at a time and its cases go out in blocks of :data:`WRITE_BLOCK` (the swept values of a
    block generated by :meth:`SweepSpec.rows`): what is held does not grow with the cases, and the bytes do not
    depend on the chunk sizes. Every group and dataset is closed when the function ends
    (:class:`pipelines.store.Opened`), so the bytes do not depend on Python's garbage collector either. The layout
    is docs/sweeps.md's ("The file")."""
    from .results import input_digest, provenance
    from .store import Opened, new_group, put

    cases = spec.cases
    f.attrs.update(format=FORMAT, format_version=FORMAT_VERSION, kind=spec.kind, cases=cases,
                   seed=-1 if spec.seed is None else spec.seed, parameters=",".join(spec.names),
                   status_codes=_STATUS_CODES)
    with Opened() as opened:
        g = opened(new_group(f, "input"))
        put(g, "study", study.text, "-", "the study file, verbatim")
        put(g, "includes", [Path(p).read_text(encoding="utf-8") for p in study.included] or [""], "-",
            "included files, verbatim, in order")
        g.attrs["input_digest"] = input_digest(study)
        g.attrs["study_file"] = study.path.name
        g.attrs["included_files"] = ",".join(Path(p).name for p in study.included)
        p = opened(new_group(f, "provenance"))
        for k, v in provenance().items():
            p.attrs[k] = v
    with Opened() as opened:
        _CaseWriter(f, spec, opened).write(chunks)


class _CaseWriter:
    """The per-case datasets of a sweep file (:func:`_assemble`), filled a block of :data:`WRITE_BLOCK` cases at
    a time; ``opened`` (:class:`pipelines.store.Opened`) closes them."""

    def __init__(self, f, spec, opened):
        import h5py

        self.spec = spec
        cases = spec.cases
        self.params = [opened(_column(f, name, cases, "<f8", UNITS[name], f"swept {name}, one entry per case"))
                       for name in spec.names]
        self.columns = {}
        for name in CASE_DTYPE.names:
            if name == "status":
                ds = _column(f, name, cases, "<i8", "-", _STATUS_CODES)
            elif name == "path":
                ds = _column(f, name, cases, CASE_DTYPE[name], "-", f"path per case ({PATH_CODES})")
            else:
                ds = _column(f, name, cases, CASE_DTYPE[name], CASE_COLUMNS.get(name, "-"),
                             f"{name.replace('_', ' ')} per case (NaN: none)")
            self.columns[name] = opened(ds)
        self.codes = opened(_column(f, "reason_code", cases, "<i4", "-",
                                    "per case, its row of reason_table (0: none, a flutter point)"))
        self.table = opened(f.create_dataset("reason_table", shape=(1,), maxshape=(None,), chunks=(1024,),
                                             dtype=h5py.string_dtype("utf-8"), track_times=False))
        self.table.attrs["units"] = "-"
        self.table.attrs["description"] = "why a case did not flutter or failed; row 0 '-': none"
        self.table[0] = "-"
        self.memo, self.rows, self.new = {"-": 0}, 1, []  # new: reasons of the block not yet in reason_table
        self.block = np.zeros(WRITE_BLOCK, dtype=CASE_DTYPE)
        self.block_codes = np.zeros(WRITE_BLOCK, dtype="<i4")
        self.fill, self.at = 0, 0  # cases in the block, first case of the block

    def code_of(self, text) -> int:
        code = self.memo.get(text or "-")
        if code is None:
            code, self.rows = self.rows, self.rows + 1
            self.new.append(text)
            if len(self.memo) < REASON_MEMO:
                self.memo[text] = code
        return code

    def flush(self) -> None:
        at, fill = self.at, self.fill
        values = self.spec.rows(at, at + fill)
        for j, ds in enumerate(self.params):
            ds[at : at + fill] = values[:, j]
        for name, ds in self.columns.items():
            ds[at : at + fill] = self.block[name][:fill]
        self.codes[at : at + fill] = self.block_codes[:fill]
        if self.new:
            self.table.resize((self.rows,))
            self.table[self.rows - len(self.new) : self.rows] = self.new
            self.new.clear()
        self.at, self.fill = at + fill, 0

    def write(self, chunks) -> None:
        for start, records, reasons in chunks:
            n = len(records)
            if start != self.at + self.fill or len(reasons) != n:
                raise RuntimeError(f"sweep chunks out of order: case {start} after {self.at + self.fill}")  # a bug
            i = 0
            while i < n:  # the reasons coded block by block: what a flush writes depends only on the cases before
                k = min(WRITE_BLOCK - self.fill, n - i)
                self.block[self.fill : self.fill + k] = records[i : i + k]
                self.block_codes[self.fill : self.fill + k] = [self.code_of(r) for r in reasons[i : i + k]]
                self.fill, i = self.fill + k, i + k
                if self.fill == WRITE_BLOCK:
                    self.flush()
            del records, reasons  # hold no chunk while the next one is read
        if self.fill:
            self.flush()
        if self.at != self.spec.cases:
            raise RuntimeError(f"sweep chunks cover {self.at} of {self.spec.cases} cases")  # a bug


#: the statistics' default confidence level [-] (``[sweep] confidence``)
CONFIDENCE = 0.95
#: cases read at a time when the statistics count the statuses and paths of a file [-]
_COUNT_BLOCK = 1 << 16


def _put_attrs(group, values: dict) -> None:
    """``values`` (flat, :meth:`pipelines.statistics.Summary.as_dict` and the like) as the group's attributes:
    numbers as float64 or int64, text as UTF-8."""
    for k, v in values.items():
        if isinstance(v, (bool, np.bool_)):
            v = int(v)
        group.attrs[k] = v if isinstance(v, str) else np.int64(v) if isinstance(v, (int, np.integer)) else \
            np.float64(v)


def _result_group(parent, name: str, values=None, why: str | None = None, **extra) -> None:
    """A group of ``/statistics``, written and closed: ``available = 1`` and ``values``' attributes, or
    ``available = 0`` and ``reason`` (one line: why the statistic could not be computed)."""
    from .store import Opened, new_group

    with Opened() as opened:
        g = opened(new_group(parent, name))
        g.attrs["available"] = np.int64(why is None)
        if why is not None:
            g.attrs["reason"] = one_line(why)
        else:
            _put_attrs(g, values)
        _put_attrs(g, extra)


def _counts(ds, cases: int, size: int) -> np.ndarray:
    """The number of cases with each code 0 .. size - 1 of the integer dataset ``ds``, read a block at a time."""
    out = np.zeros(size, dtype=np.int64)
    for at in range(0, cases, _COUNT_BLOCK):
        out += np.bincount(ds[at : at + _COUNT_BLOCK].astype(np.int64), minlength=size)[:size]
    return out


def _speed_max(study, f, status, sample: int):
    """The top of the speed range [m/s] each case of ``sample`` searched, for :func:`pipelines.statistics.exceedance`
    (it matters only for the cases without flutter up to speed_max): the study's ``[flutter] speed_max``, else the
    chain's per-case default, :data:`aero.flutter.SPEED_MAX_FACTOR` times the case's divergence speed (the
    ``divergence_speed`` column; :func:`aero.flutter.speed_range`). Returns ``(speed_max, None)`` or ``(None, why)``
    when a case's range cannot be known from the file: no divergence, so the default is ``1.5 max(omega_n) b``,
    whose frequencies the file does not keep."""
    from aero.flutter import SPEED_MAX_FACTOR

    top = study.get("flutter", "speed_max")
    if top is not None:
        return float(top), None
    none = status == STATUS["no flutter up to speed_max"]
    if not np.any(none):
        return None, None
    vdiv = f["divergence_speed"][:sample]
    unknown = int(np.count_nonzero(none & ~np.isfinite(vdiv)))
    if unknown:
        return None, (f"{counted(unknown, 'case')} without flutter up to a default speed_max and without "
                      f"divergence (speed_max = {SPEED_MAX_FACTOR:g} max(omega_n) b, not in the file): whether their "
                      "flutter speed lies below limit_speed is unknown; give [flutter] speed_max >= limit_speed")
    return SPEED_MAX_FACTOR * vdiv, None


def _speed_min(study, status):
    """The bottom of the speed range [m/s] the cases searched, for :func:`pipelines.statistics.exceedance` (it
    matters only for the cases unstable below speed_min): the study's ``[flutter] speed_min``; else None for strip
    theory (the chain's default, a thousandth of speed_max, below any limit). The doublet lattice's default
    (:func:`aero.dlm.resolved_speed`, set by the panels and each case's highest mode) is not in the file: with
    such cases the probability is unknown. Returns ``(speed_min, None)`` or ``(None, why)``."""
    low = study.get("flutter", "speed_min")
    if low is not None:
        return float(low), None
    unstable = int(np.count_nonzero(status == STATUS["unstable below speed_min"]))
    if unstable and (study.tables.get("aerodynamics") or {}).get("model") == "dlm":
        return None, (f"{counted(unstable, 'case')} unstable below the doublet lattice's default speed_min "
                      "(aero.dlm.resolved_speed, not in the file): whether their flutter speed lies below "
                      "limit_speed is unknown; give [flutter] speed_min <= limit_speed")
    return None, None


def _write_statistics(f, study, spec) -> None:
    """The ``/statistics`` group of the sweep file ``f`` (its columns already written), docs/sweeps.md
    "Statistics in the file": the counts of the statuses and paths; for a random or sobol sweep the
    :mod:`pipelines.statistics` of V_f and omega_f, P(V_f < limit_speed), the Sobol' indices (sobol) and FOSM at
    the nominal point. Reads one column at a time (a float64 column: 8 MB per 10^6 cases), so what is held does
    not grow beyond a column; a statistic that cannot be computed has ``available = 0`` and its ``reason``."""
    from .store import Opened, new_group

    with Opened() as opened:
        _statistics(opened(new_group(f, "statistics")), f, study, spec)


def _statistics(g, f, study, spec) -> None:
    """The content of the ``/statistics`` group ``g`` of the sweep file ``f`` (:func:`_write_statistics`)."""
    from aero.errors import AeroError
    from modal import ModalError

    from . import statistics as st
    from .run import chain_options
    from .store import put

    sw = study.tables.get("sweep") or {}
    confidence = float(sw.get("confidence", CONFIDENCE))
    limit = sw.get("limit_speed")
    cases = spec.cases
    put(g, "status_counts", _counts(f["status"], cases, len(STATUSES)), "-", f"cases per status ({_STATUS_CODES})")
    put(g, "path_counts", _counts(f["path"], cases, len(CONTINUATION_PATHS)), "-", f"cases per path ({PATH_CODES})")
    if spec.kind == "grid":  # a grid is not a sample of a distribution: counts only
        g.attrs["sample"] = "none: a grid has no statistics beyond the counts"
        return
    sample = 2 * spec.base_samples if spec.kind == "sobol" else cases
    seed = int(spec.seed or 0)
    _put_attrs(g, {"confidence": confidence, "sample_cases": sample, "seed": seed,
                   "sample": ("rows A and B of the Saltelli design (the first 2 N cases)" if spec.kind == "sobol"
                              else "every case")})
    if limit is not None:
        g.attrs["limit_speed"] = float(limit)
    status = f["status"][:sample].astype(np.int8)
    flutter = status == STATUS["flutter"]
    mc = {}
    for column in ("flutter_speed", "flutter_frequency"):
        v = f[column][:sample]
        try:
            s = st.summary(v[flutter], confidence=confidence, seed=seed)
        except PipelineError as exc:  # no case fluttered
            _result_group(g, column, why=str(exc), units=CASE_COLUMNS[column])
        else:
            mc[column] = s
            _result_group(g, column, s.as_dict(), units=CASE_COLUMNS[column])
        if column == "flutter_speed" and limit is not None:
            top, why = _speed_max(study, f, status, sample)
            if why is None:
                low, why = _speed_min(study, status)
            if why is None:
                try:
                    p = st.exceedance(v, float(limit), status, speed_max=top, confidence=confidence,
                                      speed_min=low)
                except PipelineError as exc:
                    why = str(exc)
            _result_group(g, "exceedance", None if why else p.as_dict(), why)
        del v
    if spec.kind == "sobol":
        constant = [n for n, std in st.input_stds(spec.tables).items() if std == 0]  # their indices: undefined
        counts = _counts(f["status"], cases, len(STATUSES))
        every = int(cases - counts[STATUS["flutter"]])
        for column in ("flutter_speed", "flutter_frequency"):
            if every:
                why = (f"{every} of {counted(cases, 'case')} of the design {'has' if every == 1 else 'have'} no "
                       "flutter point ("
                       + ", ".join(f"{int(n)} {name}" for name, n in zip(STATUSES, counts) if n and name != "flutter")
                       + "): Sobol' indices need the output of every case; narrow the distributions or widen the "
                       "speed range")
                _result_group(g, f"sobol_{column}", why=why)
                continue
            r = st.sobol_indices(f[column][()], len(spec.names), spec.base_samples, names=spec.names,
                                 confidence=confidence, seed=seed, constant=constant)
            _result_group(g, f"sobol_{column}", r.as_dict())
    opts = chain_options(study)
    # FOSM is linearised at the inputs' means (the study's own values elsewhere), not at the study's values of the
    # swept keys, which need not be the means
    means = st.input_means(spec.tables)
    at_means, implausible = _case_values(_base_values(study), tuple(means), np.array(list(means.values())))
    try:
        if implausible is not None:
            raise StudyError(implausible)
        a = nominal_analysis(at_means, opts["modes"], opts["method"], opts["speed_min"],
                             opts["speed_max"], sensitivities=True)
        nominal = None if a.result.flutters and a.sensitivities is not None else \
            f"the wing at the inputs' means has no flutter point: {one_line(a.result.message)}"
    except (ModalError, AeroError, StudyError) as exc:
        a, nominal = None, f"the wing at the inputs' means cannot be analysed: {type(exc).__name__}: {exc}"
    for column, value in (("flutter_speed", "speed"), ("flutter_frequency", "frequency")):
        if nominal is not None:
            _result_group(g, f"fosm_{column}", why=nominal)
            continue
        r = st.fosm(sweep_gradient(at_means, spec.names, getattr(a.sensitivities, column)), spec.tables,
                    getattr(a.result, value))
        s = mc.get(column)
        _result_group(g, f"fosm_{column}", r.as_dict(), units=CASE_COLUMNS[column],
                      monte_carlo_std=s.std if s else math.nan,
                      monte_carlo_std_low=s.std_interval[0] if s else math.nan,
                      monte_carlo_std_high=s.std_interval[1] if s else math.nan,
                      **{f"nominal.{n}": float(means[n]) for n in spec.names})


#: the answers a /verify disagreement row holds: the sweep's, the full path's and the dense arbiter's
_VERIFY_SIDES = ("sweep", "full", "dense")


def _write_verify(f, report) -> None:
    """``/verify``: :meth:`VerifyReport.attributes` and a ``disagreements`` table, one row per disagreeing case
    (``case``, ``path``, the sweep's, the full path's and the dense arbiter's status, V_f [m/s] and omega_f
    [rad/s], and the case's swept values [SI units])."""
    from .store import Opened, new_group

    with Opened() as opened:
        g = opened(new_group(f, "verify"))
        _put_attrs(g, report.attributes())
        _disagreements(g, report)


def _disagreements(g, report) -> None:
    """The ``disagreements`` table of the ``/verify`` group ``g`` (:func:`_write_verify`)."""
    names = list(report.disagreements[0]["values"]) if report.disagreements else []
    dtype = np.dtype([("case", "<i8"), ("path", "<i8")]
                     + [(f"{side}_{c}", "<i8" if c == "status" else "<f8") for side in _VERIFY_SIDES
                        for c in ("status", "flutter_speed", "flutter_frequency")]
                     + [(n, "<f8") for n in names])
    rows = np.zeros(len(report.disagreements), dtype=dtype)
    for i, d in enumerate(report.disagreements):
        rows[i]["case"], rows[i]["path"] = d["case"], d["path"]
        for side in _VERIFY_SIDES:
            for c in ("status", "flutter_speed", "flutter_frequency"):
                rows[i][f"{side}_{c}"] = d[side][c]
        for n in names:
            rows[i][n] = d["values"][n]
    ds = g.create_dataset("disagreements", data=rows, track_times=False)
    ds.attrs["units"] = "case, path, status: -; flutter_speed: m/s; flutter_frequency: rad/s; parameters: SI"
    ds.attrs["description"] = "every case --verify found disagreeing (status, or more than VERIFY_TOL)"


@dataclass(frozen=True)
class SweepResults:
    """A sweep file read back.

    Attributes
    ----------
    kind : str
        "grid" or "random".
    parameters : dict
        Swept parameter name -> values, one per case [SI units].
    flutter_speed, flutter_frequency, reduced_frequency, divergence_speed : ndarray
        Per case [m/s], [rad/s], [-], [m/s]; NaN where there is none.
    status : ndarray of int
        Per case, a code of :data:`STATUS` (names in :data:`STATUSES`).
    reason : tuple of str
        Per case, why it did not flutter or failed ("-" for a flutter point).
    seed : int or None
        Seed of a random sweep.
    study_text : str
        The study file, verbatim.
    includes : tuple of (str, str)
        ``(file name, text)`` of each file the study included, in order.
    input_digest : str
        Digest of the study, its includes and the aeromodal version.
    columns : dict
        Every per-case result column of :data:`CASE_DTYPE` the file has, name -> array (the ones above and any
        further column, in their units: :data:`CASE_COLUMNS`).
    """

    kind: str
    parameters: dict
    flutter_speed: np.ndarray
    flutter_frequency: np.ndarray
    reduced_frequency: np.ndarray
    divergence_speed: np.ndarray
    status: np.ndarray
    reason: tuple
    seed: int | None = None
    study_text: str = ""
    includes: tuple = ()
    input_digest: str = ""
    columns: dict = field(default_factory=dict)

    @property
    def cases(self) -> int:
        """Number of cases."""
        return len(self.status)

    @property
    def records(self) -> np.ndarray:
        """The per-case results as one :data:`CASE_DTYPE` array (a column the file predates: NaN, or 0 for an
        integer column)."""
        out = np.zeros(self.cases, dtype=CASE_DTYPE)
        for name in CASE_DTYPE.names:
            if name in self.columns:
                out[name] = self.columns[name]
            elif name == "status" or name in _RESULTS:
                out[name] = getattr(self, name)
            elif out.dtype[name].kind == "f":
                out[name] = np.nan
        return out

    @property
    def reason_text(self) -> tuple:
        """The reasons as :func:`run_sweep` returns them ("" for a flutter point)."""
        return tuple("" if r == "-" else r for r in self.reason)

    def count(self, status: str) -> int:
        """Number of cases with ``status`` (a name of :data:`STATUSES`)."""
        return int(np.count_nonzero(self.status == STATUS[status]))


#: the result columns every sweep file has (format 1 on)
_RESULTS = ("flutter_speed", "flutter_frequency", "reduced_frequency", "divergence_speed")


def load_sweep(path) -> SweepResults:
    """Read a sweep file written by :func:`run_sweep` (format version 1 to 4); :func:`load_statistics` and
    :func:`load_verify` read its statistics and its ``--verify`` report alone."""
    import h5py

    from .results import ResultsFileError

    try:
        with h5py.File(path, "r") as f:
            version = _sweep_file(path, f)
            names = [n for n in str(f.attrs["parameters"]).split(",") if n]
            status = f["status"][()]
            if version == 1:  # 0 flutter, 1 no flutter, 2 failed
                status = np.where(status == 2, STATUS["failed"], status)
            columns = {c: f[c][()] for c in CASE_DTYPE.names if c in f and c != "status"}
            columns["status"] = status
            if version >= 3:  # per case a code into the table of distinct reasons
                table = [_text(t) for t in f["reason_table"][()]]
                reason = tuple(table[c] for c in f["reason_code"][()].tolist())
            else:
                reason = tuple(_text(r) for r in f["reason"][()])
            g = f["input"]
            includes = ()
            if "includes" in g:
                files = [n for n in _text(g.attrs.get("included_files", "")).split(",") if n]
                includes = tuple(zip(files, (_text(t) for t in g["includes"][()])))
            seed = int(f.attrs["seed"])
            return SweepResults(
                str(f.attrs["kind"]), {n: f[n][()] for n in names},
                *(f[c][()] for c in _RESULTS), status, reason, seed=None if seed < 0 else seed,
                study_text=_text(g["study"][()]), includes=includes,
                input_digest=_text(g.attrs.get("input_digest", "")), columns=columns,
            )
    except (OSError, KeyError, ValueError, TypeError, IndexError) as exc:
        if isinstance(exc, ResultsFileError):
            raise
        raise ResultsFileError(f"{str(path)!r} is not a readable sweep file: {one_line(exc)}") from None


def _attrs(obj) -> dict:
    """An HDF5 object's attributes as plain Python values (str, int, float)."""
    out = {}
    for k, v in obj.attrs.items():
        if isinstance(v, (bytes, str)):
            out[k] = _text(v)
        elif isinstance(v, np.integer):
            out[k] = int(v)
        elif isinstance(v, np.floating):
            out[k] = float(v)
        else:
            out[k] = v
    return out


def _sweep_file(path, f) -> int:
    """The format version of the open sweep file ``f``; :class:`pipelines.results.ResultsFileError` for another
    file or a newer version."""
    from .results import ResultsFileError

    if f.attrs.get("format") != FORMAT:
        raise ResultsFileError(f"{str(path)!r} is not an aeromodal sweep file")
    version = int(f.attrs.get("format_version", 1))
    if version > FORMAT_VERSION:
        raise ResultsFileError(f"{str(path)!r} has format_version {version}; this aeromodal reads up to "
                               f"{FORMAT_VERSION}: upgrade aeromodal")
    return version


def load_statistics(path) -> dict | None:
    """The ``/statistics`` group of a sweep file, without its per-case columns: ``{"": root attributes,
    "status_counts": array, "path_counts": array, name: attributes of each statistic's group}`` (each with
    ``available`` and either its values or ``reason``; docs/sweeps.md "Statistics in the file"). None for a
    file without statistics (format <= 3). One-line :class:`pipelines.results.ResultsFileError` for a file that
    is not a readable sweep file."""
    import h5py

    from .results import ResultsFileError

    try:
        with h5py.File(path, "r") as f:
            _sweep_file(path, f)
            if "statistics" not in f:
                return None
            g = f["statistics"]
            out = {"": _attrs(g)}
            for name, item in g.items():
                out[name] = item[()] if isinstance(item, h5py.Dataset) else _attrs(item)
            return out
    except (OSError, KeyError, ValueError, TypeError) as exc:
        if isinstance(exc, ResultsFileError):
            raise
        raise ResultsFileError(f"{str(path)!r} is not a readable sweep file: {one_line(exc)}") from None


def load_verify(path):
    """The ``--verify`` report stored in a sweep file (:class:`VerifyReport`, ``seconds`` NaN: the file keeps no
    time), or None when the sweep ran without ``--verify``."""
    import h5py

    from .results import ResultsFileError

    try:
        with h5py.File(path, "r") as f:
            _sweep_file(path, f)
            if "verify" not in f:
                return None
            g = f["verify"]
            a, rows = _attrs(g), g["disagreements"][()]
            cases = verify_cases(int(f.attrs["cases"]), float(a["verify_fraction"]))
    except (OSError, KeyError, ValueError, TypeError) as exc:
        if isinstance(exc, ResultsFileError):
            raise
        raise ResultsFileError(f"{str(path)!r} is not a readable sweep file: {one_line(exc)}") from None
    columns = rows.dtype.names or ()
    sides = [side for side in _VERIFY_SIDES if f"{side}_status" in columns]  # "dense" since the arbiter
    fixed = {"case", "path"} | {f"{side}_{c}" for side in sides for c in ("status", "flutter_speed",
                                                                          "flutter_frequency")}
    names = [n for n in columns if n not in fixed]
    disagreements = tuple(
        {"case": int(r["case"]), "values": {n: float(r[n]) for n in names}, "path": int(r["path"]),
         **{side: {"status": int(r[f"{side}_status"]), "flutter_speed": float(r[f"{side}_flutter_speed"]),
                   "flutter_frequency": float(r[f"{side}_flutter_frequency"])} for side in sides}}
        for r in rows)
    return VerifyReport(float(a["verify_fraction"]), cases, float(a["verify_speed_difference"]),
                        float(a["verify_frequency_difference"]), disagreements, math.nan)


def _text(v) -> str:
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)
