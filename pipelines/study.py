"""Study files (TOML): schema, includes, validation with errors that say where and what would be right.

A study file has the tables ``[study]``, ``[structure]``, ``[aerodynamics]``, ``[flutter]`` and ``[output]``
(the keys are in :data:`SCHEMA`, each with its unit). SI units throughout.

The structure is either uniform, the six keys ``EI, GJ, m, I_alpha, x_alpha, L`` of ``[structure]``, or
piecewise uniform, one ``[[structure.segments]]`` table per segment from root to tip (the same six keys, and
optionally its own ``semi_chord`` and ``elastic_axis``, else those of ``[aerodynamics]``); never both. Either
form may have point masses, one ``[[structure.masses]]`` table each (``y`` station [m] or a segment end,
``"tip"`` or ``"segments.N.end"``, which the mass moves with when lengths change, docs/conventions.md;
``mass`` [kg], and optionally ``x``, c.g. aft of the elastic axis [m], and ``I_alpha``, pitch inertia about
the elastic axis [kg m^2], both 0 unless given). The keys of these tables are in :data:`TABLE_ARRAYS`; errors name the table
by its index as the user counts them, from 1 (``[[structure.segments]] #2``). :attr:`Study.structure` is a
:class:`modal.CantileverBeam` for the uniform form without masses, else a :class:`modal.SegmentedBeam`, built by
:func:`build_structure` (which the sweep uses for every case).

A top-level ``include = "file.toml"`` (or a list of files) reads shared tables first, resolved beside the
including file and then in the project's ``data/`` folder, each file of the list over the ones before it and the
including file over all of them (:func:`_overlay`; includes of includes likewise):

* single keys override (``density`` and ``altitude`` are one choice: setting either drops the other);
  ``[aerodynamics.panels]`` merges key by key;
* ``[[structure.masses]]`` append: a file adds its stores to those of the wing it includes, the included ones
  first (so ``masses.N`` counts them first, in include order);
* ``[[structure.segments]]`` replace the included structure as a whole, its uniform keys or its segments (a
  different wing; a log line says so, a warning when they replace segments); uniform keys over included segments
  are refused, since a study is either form;
* ``[sweep.parameters]`` replaces the included sweep's parameters as a whole;
* ``[study]`` is never included: a study's name and description are its own (else its file's stem).

Every command prints what it analyses (segments with their lengths, masses with their stations), so nothing an
include contributes is hidden.

``[aerodynamics] model`` chooses Theodorsen strip theory (``"strip"``, the default) or the doublet lattice
(``"dlm"``, :mod:`aero.dlm`), which also takes ``mach`` (0 <= M < 1), ``matched_point = true`` (with
``altitude``: the Mach number iterated to the flutter speed) and one ``[aerodynamics.panels]`` table
(:data:`SUBTABLES`: chordwise, spanwise, spacing, symmetry). Strip theory refuses ``mach > 0``, panels and a
matched point, since it is incompressible.

Every problem is a :class:`~pipelines.errors.StudyError` whose one-line message names the file, the table, the
key and what is expected, e.g. ``wing.toml: [structure] 'Ia' is not a key; did you mean 'I_alpha'?``.
"""

from __future__ import annotations

import difflib
import importlib.resources
import logging
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from aero.solvers import METHODS
from modal import BeamPropertyError, CantileverBeam
from modal.structure import END_TOLERANCE

from .errors import StudyError

log = logging.getLogger(__name__)

__all__ = ["Study", "load_study", "build_structure", "attached_masses", "sweep_parameter", "sweep_parameters",
           "SWEEPABLE", "SWEEPABLE_AERODYNAMICS", "NOT_SWEEPABLE", "SCHEMA", "TABLE_ARRAYS", "UNIFORM_KEYS", "MAX_SEGMENTS",
           "MAX_MASSES", "DATA_DIR", "SUBTABLES", "MAX_CHORDWISE", "MAX_SPANWISE", "MAX_BOXES"]

#: The bundled data sets and studies: the package ``pipelines.data`` (``data/`` of the source tree, mapped by
#: ``package-dir`` in pyproject.toml; inside site-packages after ``pip install``). Includes are resolved here
#: after the including file's own directory.
DATA_DIR = Path(str(importlib.resources.files("pipelines.data")))


@dataclass(frozen=True)
class Key:
    """One key of the schema: its type, unit, whether it is required, and a rule for its value."""

    kind: str  # "float", "int", "str", "bool", "list[str]", "table", "tables" (an array of tables), "subtable"
    unit: str = "-"
    required: bool = False
    rule: str | None = None  # "positive", "nonnegative", "open_unit" (|v| < 1), "subsonic" (0 <= v < 1), or None
    choices: tuple = ()
    description: str = ""
    maximum: object = None  # None, or a function () -> (largest allowed value, where that limit is defined)
    #: the words a float key also takes instead of a number, as written (``N``: a table number from 1)
    words: tuple = ()
    #: plausibility limits ``(lo, hi)`` of a float, inclusive, in ``unit``, and why: far beyond them the solvers
    #: overflow or underflow double precision; inside them they give a result or a one-line domain error
    limits: tuple | None = None
    limits_why: str = ""


#: plausibility limits (SI units), chosen generously around real wings, from paper-strip wind-tunnel models to
#: transport-aircraft wings, so that no real input is refused; far outside them the solvers overflow or
#: underflow double precision (exit 70 "internal error" with RuntimeWarnings before these limits existed)
_RIGIDITY = ((1e-3, 1e12), "from a 1 mm paper strip to a transport-aircraft wing root")
_MASS = ((1e-4, 1e5), "from a paper strip to a transport-aircraft wing")
_INERTIA = ((1e-8, 1e6), "from a paper strip to a transport-aircraft wing")
_LENGTH = ((1e-3, 1e4), "from a 1 mm model to 10 km")
_OFFSET = ((-1e3, 1e3), "a centre of mass within 1 km of the elastic axis")
_DENSITY = ((1e-6, 1e3), "from air above 80 km to water")
_SPEED = ((1e-3, 1e5), "from 1 mm/s to 100 km/s, beyond orbital speed")
_STATION = ((0.0, 1e4), "from the root to 10 km; also at most the span")
_POINT_MASS = ((0.0, 1e6), "from none to 1000 t, beyond any engine, tank or store")
_POINT_INERTIA = ((0.0, 1e8), "from none to 1000 t at 10 m from the elastic axis")

#: the most ``[[structure.segments]]`` and ``[[structure.masses]]`` tables a study may have [-]: each segment adds
#: three nodal freedoms to the assembled dynamic stiffness matrix and each mass (off a boundary) a piece to the
#: quadrature; real wings have a few to a few dozen, and 1000 keep every stage within seconds
MAX_SEGMENTS = 1000
MAX_MASSES = 1000


def _altitude_limits():
    from aero.atmosphere import MAX_ALTITUDE, MIN_ALTITUDE

    return (MIN_ALTITUDE, MAX_ALTITUDE), "the range of the ISA model, aero.atmosphere"


def _flutter_modes_maximum():
    from aero.analysis import MAX_MODES

    return MAX_MODES, "aero.analysis.MAX_MODES, the most modes a flutter analysis takes"


SCHEMA: dict[str, dict[str, Key]] = {
    "study": {
        "name": Key("str", description="short name of the study"),
        "description": Key("str", description="what the study is for, provenance of its data"),
    },
    "structure": {
        "EI": Key("float", "N m^2", True, "positive", description="bending rigidity", limits=_RIGIDITY[0],
                  limits_why=_RIGIDITY[1]),
        "GJ": Key("float", "N m^2", True, "positive", description="torsional rigidity", limits=_RIGIDITY[0],
                  limits_why=_RIGIDITY[1]),
        "m": Key("float", "kg/m", True, "positive", description="mass per unit length", limits=_MASS[0],
                 limits_why=_MASS[1]),
        "I_alpha": Key("float", "kg m", True, "positive", description="polar mass moment of inertia per unit "
                       "length about the elastic axis", limits=_INERTIA[0], limits_why=_INERTIA[1]),
        "x_alpha": Key("float", "m", True, None, description="mass axis aft of the elastic axis", limits=_OFFSET[0],
                       limits_why=_OFFSET[1]),
        "L": Key("float", "m", True, "positive", description="span (cantilever length)", limits=_LENGTH[0],
                 limits_why=_LENGTH[1]),
        "segments": Key("tables", description="piecewise-uniform segments, root to tip, instead of the six keys "
                        "above: one [[structure.segments]] table each"),
        "masses": Key("tables", description="point masses (stores, tanks, engines): one [[structure.masses]] "
                      "table each"),
    },
    "aerodynamics": {
        "semi_chord": Key("float", "m", False, "positive", description="semichord b", limits=_LENGTH[0],
                          limits_why=_LENGTH[1]),
        "elastic_axis": Key("float", "semichords aft of mid-chord", False, "open_unit",
                            description="Theodorsen's a, -1 < a < 1"),
        "density": Key("float", "kg/m^3", False, "positive", description="air density", limits=_DENSITY[0],
                       limits_why=_DENSITY[1]),
        "altitude": Key("float", "m", False, None, description="ISA geopotential altitude, instead of density",
                        limits=_altitude_limits),
        "model": Key("str", "-", False, None, ("strip", "dlm"), "aerodynamic model: Theodorsen strip theory "
                     "(default) or the doublet-lattice method"),
        "mach": Key("float", "-", False, "subsonic", description="Mach number, 0 <= M < 1 (doublet lattice; "
                    "strip theory is incompressible, M = 0)", limits=(0.0, 1.0),
                    limits_why="subsonic: the doublet-lattice method takes 0 <= M < 1"),
        "matched_point": Key("bool", "-", description="iterate the Mach number with the flutter speed at the ISA "
                             "speed of sound of 'altitude' (doublet lattice)"),
        "panels": Key("subtable", description="doublet-lattice panels: one [aerodynamics.panels] table with "
                      "chordwise, spanwise, spacing, symmetry"),
    },
    "flutter": {
        "modes": Key("int", "-", False, "positive", description="number of exact modes",
                     maximum=_flutter_modes_maximum),
        "method": Key("str", "-", False, None, METHODS, "flutter solver"),
        "speed_min": Key("float", "m/s", False, "positive", description="lowest airspeed of the sweeps",
                         limits=_SPEED[0], limits_why=_SPEED[1]),
        "speed_max": Key("float", "m/s", False, "positive", description="highest airspeed searched",
                         limits=_SPEED[0], limits_why=_SPEED[1]),
        "sensitivities": Key("bool", "-", description="compute dV_f/dp and domega_f/dp"),
    },
    "output": {
        "figures": Key("bool", "-", description="write figures"),
        "formats": Key("list[str]", "-", False, None, ("png", "pdf", "svg"), "figure formats"),
    },
    "sweep": {
        "kind": Key("str", "-", False, None, ("grid", "random", "sobol"), "cartesian grid, random samples or a "
                    "Saltelli design for Sobol' indices"),
        "samples": Key("int", "-", False, "positive", description="number of random samples (sobol: the base "
                       "sample count N, a power of 2 >= 16; the sweep runs N (d + 2) cases)"),
        "seed": Key("int", "-", description="seed of the random samples"),
        "limit_speed": Key("float", "m/s", False, "positive", description="design dive speed V_limit: the file "
                           "stores P(V_f < V_limit)"),
        "confidence": Key("float", "-", False, "fraction", description="confidence level of the statistics' "
                          "intervals, 0 < c < 1 (default 0.95)"),
        "parameters": Key("table", "-", description="one sub-table per swept parameter (pipelines.sweep)"),
    },
}
#: the keys of the uniform form of [structure] (one segment): those of a :class:`modal.structure.Segment`
UNIFORM_KEYS = ("EI", "GJ", "m", "I_alpha", "x_alpha", "L")

#: the arrays of tables of a study, ``(table, key) -> {key: Key}``: the keys each of their tables takes
TABLE_ARRAYS: dict[tuple, dict[str, Key]] = {
    ("structure", "segments"): {
        **{k: SCHEMA["structure"][k] for k in UNIFORM_KEYS},
        "L": Key("float", "m", True, "positive", description="length of the segment", limits=_LENGTH[0],
                 limits_why=_LENGTH[1]),
        "semi_chord": Key("float", "m", False, "positive", description="semichord b of the segment (default: "
                          "[aerodynamics] semi_chord)", limits=_LENGTH[0], limits_why=_LENGTH[1]),
        "elastic_axis": Key("float", "semichords aft of mid-chord", False, "open_unit",
                            description="Theodorsen's a of the segment (default: [aerodynamics] elastic_axis)"),
    },
    ("structure", "masses"): {
        "y": Key("float", "m", True, "nonnegative", description="span station, from the root, or \"tip\" or "
                 "\"segments.N.end\" (docs/conventions.md)", limits=_STATION[0], limits_why=_STATION[1],
                 words=("tip", "segments.N.end")),
        "mass": Key("float", "kg", True, "nonnegative", description="mass", limits=_POINT_MASS[0],
                    limits_why=_POINT_MASS[1]),
        "x": Key("float", "m", False, None, description="centre of gravity aft of the elastic axis (default 0)",
                 limits=_OFFSET[0], limits_why=_OFFSET[1]),
        "I_alpha": Key("float", "kg m^2", False, "nonnegative", description="pitch moment of inertia about the "
                       "elastic axis (default 0)", limits=_POINT_INERTIA[0], limits_why=_POINT_INERTIA[1]),
    },
}
#: the keys of the sub-tables of a study, ``(table, key) -> {key: Key}``
SUBTABLES: dict[tuple, dict[str, Key]] = {
    ("aerodynamics", "panels"): {
        "chordwise": Key("int", "-", False, "positive", description="boxes across the chord",
                         maximum=lambda: (MAX_CHORDWISE, "pipelines.study.MAX_CHORDWISE")),
        "spanwise": Key("int", "-", False, "positive", description="strips along the half span",
                        maximum=lambda: (MAX_SPANWISE, "pipelines.study.MAX_SPANWISE")),
        "spacing": Key("str", "-", False, None, ("uniform", "cosine"), "spanwise strip distribution (cosine: "
                       "packed toward the tip)"),
        "symmetry": Key("str", "-", False, None, ("symmetric", "antisymmetric"), "motion of the mirrored half "
                        "wing"),
    },
}
#: the most boxes across the chord, strips along the half span, and boxes on the half wing [-]: the AIC build
#: grows like the square of the boxes (8 x 24 = 192 boxes take about 25 s for a 40-point table, docs/dlm.md);
#: MAX_BOXES (16 x 64) takes about half an hour
MAX_CHORDWISE = 64
MAX_SPANWISE = 256
MAX_BOXES = 1024
_ARRAY_LIMITS = {("structure", "segments"): MAX_SEGMENTS, ("structure", "masses"): MAX_MASSES}
_TOP_LEVEL = ("include",)
#: keys of a table that exclude each other; setting one in a study overrides the others from its includes
_ALTERNATIVES = {"aerodynamics": (("density", "altitude"),)}


def _is_abbreviation(word: str, option: str) -> bool:
    """``word`` abbreviates ``option``: same first letter, and its letters appear in order ("Ia" ~ "I_alpha")."""
    w, o = word.lower().replace("_", ""), option.lower().replace("_", "")
    if not w or not o or w[0] != o[0]:
        return False
    it = iter(o)
    return all(ch in it for ch in w)


def _suggest(word: str, options) -> str:
    options = list(options)
    scored = []
    for o in options:
        ratio = difflib.SequenceMatcher(None, word.lower(), o.lower()).ratio()
        scored.append((_is_abbreviation(word, o) or word.lower() == o.lower(), ratio, o))
    best = max(scored) if scored else None
    if best and (best[0] or best[1] >= 0.5):
        return f"; did you mean {best[2]!r}?"
    return f"; valid: {', '.join(sorted(options))}"


@dataclass(frozen=True)
class Study:
    """A validated study. ``tables`` holds every value after includes; ``text`` is the file verbatim.

    Attributes
    ----------
    path : Path
        The study file.
    text : str
        Its text, verbatim (stored with results for provenance).
    tables : Mapping
        Merged, validated values: ``tables["structure"]["EI"]`` etc. (SI units).
    included : tuple of Path
        Files read through ``include``, in order.
    structure : CantileverBeam or SegmentedBeam
        The structure (:func:`build_structure`): a :class:`modal.CantileverBeam` for the uniform form without
        masses, else a :class:`modal.SegmentedBeam`. ``tables["structure"]["segments"]`` and ``["masses"]``,
        when given, are tuples of the validated tables.
    """

    path: Path
    text: str
    tables: MappingProxyType
    included: tuple
    structure: object = field(repr=False)

    @property
    def beam(self):
        """The structure (an alias of :attr:`structure`, kept for callers written for uniform wings)."""
        return self.structure

    @property
    def segmented(self) -> bool:
        """Whether the structure is given as ``[[structure.segments]]`` tables."""
        return "segments" in self.tables.get("structure", {})

    @property
    def name(self) -> str:
        """The study's name (``[study] name``, else the file's stem)."""
        return self.tables.get("study", {}).get("name", self.path.stem)

    @property
    def description(self) -> str:
        """``[study] description`` or an empty string."""
        return self.tables.get("study", {}).get("description", "")

    def get(self, table: str, key: str, default=None):
        """A validated value, or ``default`` when the study does not set it."""
        return self.tables.get(table, {}).get(key, default)


def _read(path: Path, where: str) -> tuple[str, dict]:
    if path.is_dir():
        raise StudyError(f"{where}{str(path)!r} is a directory, not a study file; give a TOML file")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise StudyError(f"{where}study file {str(path)!r} not found") from None
    except OSError as exc:
        raise StudyError(f"{where}cannot read study file {str(path)!r}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError(f"{where}{str(path)!r} is not a UTF-8 text file (byte 0x{data[exc.start]:02x} at offset "
                         f"{exc.start}); a study is a TOML text file") from None
    if not text.strip():
        raise StudyError(f"{where}study file {str(path)!r} is empty; a study needs a [structure] table "
                         f"(keys: {', '.join(SCHEMA['structure'])}, SI units) or an include")
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{where}{path.name}: not valid TOML: {exc}") from None


def _resolve_include(name, base: Path, fname: str) -> Path:
    if not isinstance(name, str):
        raise StudyError(f"{fname}: 'include' must be a file name or a list of file names, got {name!r}")
    for candidate in (base / name, DATA_DIR / name):
        if candidate.is_file():
            return candidate
    bundled = sorted(p.name for p in DATA_DIR.glob("*.toml"))
    hint = _suggest(name, bundled) if bundled else ""
    raise StudyError(f"{fname}: include = {name!r}: no such file beside the study ({str(base)!r}) or among the "
                     f"bundled data sets ('aeromodal studies' lists them){hint}")


def limits_of(spec: Key):
    """``((lo, hi), why)``: the plausibility limits of a float key [its unit], inclusive, or None."""
    if spec.limits is None:
        return None
    if callable(spec.limits):
        return spec.limits()
    return spec.limits, spec.limits_why


def _check_value(fname: str, table: str, key: str, spec: Key, value, where: str | None = None):
    """``value`` of ``key`` validated against ``spec``; ``where`` (default ``"FILE: [TABLE] KEY = VALUE"``) starts
    the one-line :class:`StudyError` otherwise."""
    if where is None:
        where = f"{fname}: [{table}] {key} = {value!r}"
    unit = f" [{spec.unit}]" if spec.unit != "-" else ""
    if spec.kind == "float":
        if isinstance(value, str) and _is_word(spec, value):
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            words = "".join(f" or {w!r}" for w in spec.words)
            raise StudyError(f"{where}: expected a number{unit}{words}")
        value = float(value)
        if not math.isfinite(value):
            raise StudyError(f"{where}: expected a finite number{unit}")
    elif spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise StudyError(f"{where}: expected a whole number{unit}")
    elif spec.kind == "str":
        if not isinstance(value, str):
            raise StudyError(f"{where}: expected a string")
    elif spec.kind == "bool":
        if not isinstance(value, bool):
            raise StudyError(f"{where}: expected true or false")
    elif spec.kind == "table":
        if not isinstance(value, dict):
            raise StudyError(f"{where}: expected a table, e.g. [{table}.{key}]")
    elif spec.kind == "list[str]":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise StudyError(f"{where}: expected a list of strings")
    elif spec.kind == "tables":
        return _check_tables(fname, table, key, value)
    elif spec.kind == "subtable":
        return _check_subtable(fname, table, key, value)
    problem = rule_problem(key, spec, value)
    if problem is not None:
        raise StudyError(f"{where}: {problem}")
    if spec.choices:
        vals = value if isinstance(value, list) else [value]
        for v in vals:
            if v not in spec.choices:
                raise StudyError(f"{where}: must be one of {', '.join(map(repr, spec.choices))}")
    return value


def rule_problem(key: str, spec: Key, value) -> str | None:
    """Why the number ``value`` of ``key`` breaks the rule, the maximum or the plausibility limits of ``spec`` (one
    phrase, e.g. ``"must be > 0 [N m^2]"``), or None. The one check of a number, for a study's values and for
    every value a sweep gives a key (:func:`pipelines.sweep`'s grid values and cases)."""
    unit = f" [{spec.unit}]" if spec.unit != "-" else ""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return None  # a word (y = "tip") or not a number: the kinds are checked by _check_value
    if spec.rule == "positive" and not value > 0:
        return f"must be > 0{unit}"
    if spec.rule == "nonnegative" and not value >= 0:
        return f"must be >= 0{unit}"
    if spec.rule == "fraction" and not 0.0 < value < 1.0:
        return f"must satisfy 0 < {key} < 1{unit} (e.g. 0.95)"
    if spec.rule == "subsonic" and not 0.0 <= value < 1.0:
        return f"must satisfy 0 <= {key} < 1{unit} (the doublet-lattice method is subsonic)"
    if spec.maximum is not None:
        top, why = spec.maximum()
        if value > top:
            return f"must be from 1 to {top}{unit} ({why})"
    limit = limits_of(spec)
    if limit is not None:
        (lo, hi), why = limit
        if not lo <= value <= hi:
            return f"outside the plausible range {lo:g} to {hi:g}{unit} ({why})"
    if spec.rule == "open_unit" and not -1.0 < value < 1.0:
        return f"must satisfy -1 < {key} < 1{unit} (the elastic axis must lie within the chord)"
    return None


def _is_word(spec: Key, value: str) -> bool:
    """Whether ``value`` is one of the words of ``spec`` (:attr:`Key.words`; ``N`` a table number from 1)."""
    return any(re.fullmatch(re.escape(w).replace("N", "[1-9][0-9]*"), value) for w in spec.words)


def _check_tables(fname: str, table: str, key: str, value) -> tuple:
    """An array of tables (``[[table.key]]``, :data:`TABLE_ARRAYS`) validated: a tuple of read-only tables."""
    name = f"[[{table}.{key}]]"
    schema = TABLE_ARRAYS[(table, key)]
    if isinstance(value, dict):
        raise StudyError(f"{fname}: [{table}.{key}] is a single table; write each of them as {name} (double "
                         "brackets), one per entry")
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise StudyError(f"{fname}: [{table}] {key} = {_short(value)}: expected tables {name}, one per entry, "
                         f"with keys {', '.join(schema)}")
    top = _ARRAY_LIMITS[(table, key)]
    if table == "structure" and key == "segments" and not value:
        raise StudyError(f"{fname}: [{table}] {key} is empty: give at least one {name} table (keys "
                         f"{', '.join(schema)}) or the uniform [{table}] keys {', '.join(UNIFORM_KEYS)}")
    if len(value) > top:
        raise StudyError(f"{fname}: {len(value)} {name} tables: at most {top} (pipelines.study."
                         f"MAX_{key.upper()})")
    out = []
    for i, entry in enumerate(value, 1):
        at = f"{fname}: {name} #{i}"
        for k in entry:
            if k not in schema:
                raise StudyError(f"{at}: {k!r} is not a key of {name}{_suggest(k, schema)}")
        for k, spec in schema.items():
            if spec.required and k not in entry:
                unit = f" [{spec.unit}]" if spec.unit != "-" else ""
                raise StudyError(f"{at}: missing key {k!r} ({spec.description}{unit})")
        checked = {k: _check_value(fname, table, k, schema[k], v, where=f"{at}: {k} = {v!r}")
                   for k, v in entry.items()}
        out.append(MappingProxyType(checked))
    return tuple(out)


def _check_subtable(fname: str, table: str, key: str, value) -> MappingProxyType:
    """A sub-table (``[table.key]``, :data:`SUBTABLES`) validated key by key: a read-only mapping."""
    name = f"[{table}.{key}]"
    schema = SUBTABLES[(table, key)]
    if not isinstance(value, dict):
        raise StudyError(f"{fname}: [{table}] {key} = {_short(value)}: expected a table {name} with keys "
                         f"{', '.join(schema)}")
    for k in value:
        if k not in schema:
            raise StudyError(f"{fname}: {name} {k!r} is not a key of {name}{_suggest(k, schema)}")
    checked = {k: _check_value(fname, table, k, schema[k], v, where=f"{fname}: {name} {k} = {v!r}")
               for k, v in value.items()}
    return MappingProxyType(checked)


def _check_aerodynamics(fname: str, aero, segments: int = 1) -> None:
    """The keys of ``[aerodynamics]`` that depend on each other (model, mach, matched_point, altitude, panels)
    and on the number of structural ``segments`` (the doublet lattice needs a strip per segment): a one-line
    :class:`StudyError` naming the conflict and what would work."""
    model = aero.get("model", "strip")
    if model == "strip":
        if aero.get("mach", 0.0) > 0.0:
            raise StudyError(f"{fname}: [aerodynamics] mach = {aero['mach']!r} with model = 'strip': Theodorsen strip "
                             "theory is incompressible (M = 0); remove mach or set model = 'dlm'")
        for k in ("matched_point", "panels"):
            if k in aero and (k != "matched_point" or aero[k]):
                raise StudyError(f"{fname}: [aerodynamics] {k} applies to the doublet-lattice model only: set "
                                 f"model = 'dlm' or remove {k}")
    if aero.get("matched_point", False):
        if "altitude" not in aero:
            raise StudyError(f"{fname}: [aerodynamics] matched_point = true needs 'altitude' [m] (the ISA speed of "
                             "sound and density there), not density")
        if "mach" in aero:
            raise StudyError(f"{fname}: [aerodynamics] matched_point = true computes the Mach number from the "
                             f"flutter speed; remove mach = {aero['mach']!r}")
    panels = aero.get("panels") or {}
    from aero.dlm import DEFAULT_CHORDWISE, DEFAULT_SPANWISE

    chordwise = panels.get("chordwise", DEFAULT_CHORDWISE)
    spanwise = panels.get("spanwise", DEFAULT_SPANWISE)
    if model == "dlm" and spanwise < segments:
        at = f"{fname}: [aerodynamics.panels]"
        need = (f"the doublet lattice needs at least one strip per segment: this wing has {segments} "
                "[[structure.segments]] tables")
        most = min(MAX_SPANWISE, MAX_BOXES // chordwise)
        given = f"spanwise = {spanwise}" if "spanwise" in panels else f"the default spanwise = {spanwise}"
        across = f"chordwise = {chordwise}" if "chordwise" in panels else f"the default chordwise = {chordwise}"
        if segments > MAX_SPANWISE:
            raise StudyError(f"{at} {need}, at most {MAX_SPANWISE} strips are allowed (pipelines.study.MAX_SPANWISE); "
                             "use strip theory (model = 'strip') or merge segments")
        if segments > most:
            raise StudyError(f"{at} {need}; with {across}, at most {most} strips are allowed "
                             f"(pipelines.study.MAX_BOXES = {MAX_BOXES} boxes on the half wing): set chordwise <= "
                             f"{MAX_BOXES // segments} and spanwise >= {segments}, use strip theory (model = 'strip') "
                             "or merge segments")
        raise StudyError(f"{at} {given}: {need}; set spanwise = {segments} .. {most}")
    boxes = chordwise * spanwise
    if boxes > MAX_BOXES:
        raise StudyError(f"{fname}: [aerodynamics.panels] chordwise x spanwise = {boxes} boxes: at most "
                         f"{MAX_BOXES} on the half wing (pipelines.study.MAX_BOXES; the AIC build grows like the "
                         "square of the boxes)")


def _short(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def build_structure(structure) -> object:
    """The structure of a validated ``[structure]`` table (:attr:`Study.structure`; the sweep builds every case
    with it).

    Parameters
    ----------
    structure : Mapping
        Either the six uniform keys (``EI`` [N m^2], ``GJ`` [N m^2], ``m`` [kg/m], ``I_alpha`` [kg m],
        ``x_alpha`` [m], ``L`` [m]) or ``segments``, a sequence of mappings with those keys (root to tip); and
        optionally ``masses``, a sequence of mappings with ``y`` [m], ``mass`` [kg], ``x`` [m] and ``I_alpha``
        [kg m^2] (``x`` and ``I_alpha`` 0 unless given). A station ``y`` may be a segment end instead of a
        number: ``"tip"`` (the span of these segments) or ``"segments.N.end"`` (the outboard end of segment N,
        from 1), placed at that end of these lengths (docs/conventions.md, "Point masses at segment ends";
        :func:`attached_masses` writes them so for the sweep).

    Returns
    -------
    CantileverBeam or SegmentedBeam
        A :class:`modal.CantileverBeam` (the explicit-Delta fast path) for the uniform form without masses, else
        a :class:`modal.SegmentedBeam` (the uniform form with masses is one segment).

    Raises
    ------
    BeamPropertyError
        One line starting with the table, e.g. ``[[structure.segments]] #2: I_alpha must exceed ...`` or
        ``[[structure.masses]] #1: y = 7.0 m is beyond the span ...``.
    """
    from modal.structure import PointMass, Segment

    masses = structure.get("masses") or ()
    if "segments" not in structure:
        values = {k: structure[k] for k in UNIFORM_KEYS}
        try:
            if not masses:
                return CantileverBeam(**values)
            segments = (Segment(**values),)
        except BeamPropertyError as exc:
            raise BeamPropertyError(f"[structure] {exc}") from None
    else:
        segments = []
        for i, s in enumerate(structure["segments"], 1):
            try:
                segments.append(Segment(**{k: s[k] for k in UNIFORM_KEYS}))
            except BeamPropertyError as exc:
                raise BeamPropertyError(f"[[structure.segments]] #{i}: {exc}") from None
        segments = tuple(segments)
    ends = _segment_ends([s.L for s in segments])
    span = ends[-1]
    points = []
    for i, p in enumerate(masses, 1):
        y = _station(p["y"], ends, f"[[structure.masses]] #{i}")
        if y > span * (1.0 + END_TOLERANCE):
            raise BeamPropertyError(f"[[structure.masses]] #{i}: y = {y!r} m is beyond the span {span!r} m; a "
                                    f"station lies from the root (0) to the tip ({span!r} m)")
        try:
            points.append(PointMass(y, p["mass"], p.get("x", 0.0), p.get("I_alpha", 0.0)))
        except BeamPropertyError as exc:
            raise BeamPropertyError(f"[[structure.masses]] #{i}: {exc}") from None
    from modal import SegmentedBeam

    try:
        return SegmentedBeam(segments, tuple(points))
    except BeamPropertyError as exc:
        raise BeamPropertyError(f"[structure] {exc}") from None


def _segment_ends(lengths) -> list:
    """The outboard end of each segment [m] of the segment ``lengths`` [m], root first: partial sums as
    :class:`modal.SegmentedBeam` sums its span (``math.fsum``), so the last is its span."""
    return [math.fsum(lengths[:j + 1]) for j in range(len(lengths))]


def _station(y, ends, at: str) -> float:
    """A mass's station [m]: the number ``y``, or the segment end a word names (``"tip"``, ``"segments.N.end"``)
    of the segments whose outboard ends are ``ends`` [m]; a :class:`~modal.BeamPropertyError` after ``at`` for a
    segment that does not exist."""
    if not isinstance(y, str):
        return float(y)
    if y == "tip":
        return ends[-1]
    n = int(y.split(".")[1])
    if n > len(ends):
        which = "one uniform segment" if len(ends) == 1 else f"{len(ends)} segments"
        words = "'segments.1.end'" if len(ends) == 1 else f"'segments.1.end' .. 'segments.{len(ends)}.end'"
        raise BeamPropertyError(f"{at}: y = {y!r}: there is no [[structure.segments]] #{n}; this wing has {which} "
                                f"(y = {words}, or 'tip')")
    return ends[n - 1]


def attached_masses(structure) -> list:
    """The ``[[structure.masses]]`` tables of a validated ``[structure]`` (plain dicts) with every station at a
    segment end written as that end: ``"tip"``, or ``"segments.N.end"`` for the end of segment N at a step.

    A mass at a segment end is attached to it (docs/conventions.md, "Point masses at segment ends"): a sweep
    that changes segment lengths builds each case from these tables (:func:`build_structure` places the words at
    the case's ends), so that the store at the tip stays at the tip, as the derivatives of
    :mod:`modal.derivatives` assume. A station within :data:`modal.structure.END_TOLERANCE` of the span of an
    end is at that end; stations inside a segment, and at the root, stay numbers.

    Parameters
    ----------
    structure : Mapping
        A validated ``[structure]`` table (:func:`build_structure`'s argument) [SI units].
    """
    from modal.structure import segment_end

    masses = [dict(p) for p in structure.get("masses") or ()]
    segments = structure["segments"] if "segments" in structure else (structure,)
    ends = _segment_ends([float(s["L"]) for s in segments])
    for p in masses:
        if isinstance(p["y"], str):
            continue
        j = segment_end([0.0] + ends, float(p["y"]))
        if j is not None:
            p["y"] = "tip" if j == len(ends) - 1 else f"segments.{j + 1}.end"
    return masses


def _collect(path: Path, seen: tuple, where: str = "") -> tuple[str, dict, list]:
    """Read ``path`` and its includes; returns (text, merged raw tables, included paths).

    The includes are read first, in order, each merged over the ones before it, and then the file's own tables
    over all of them, by :func:`_overlay` (the rules are in the module docstring). ``[study]`` is the file's own:
    the name and description of an included file describe that file, not the study that includes it."""
    if path.resolve() in seen:
        raise StudyError(f"{path.name}: include cycle through {' -> '.join(p.name for p in seen + (path,))}")
    text, doc = _read(path, where)
    merged: dict = {}
    origin: dict = {}
    included: list = []
    inc = doc.pop("include", None)
    if inc is not None:
        for name in inc if isinstance(inc, list) else [inc]:
            ipath = _resolve_include(name, path.parent, path.name)
            _, idoc, inner = _collect(ipath, seen + (path.resolve(),), f"{path.name}: include: ")
            included += inner + [ipath]
            idoc.pop("study", None)
            _overlay(merged, idoc, path.name, ipath.name, origin)
    for table, values in doc.items():
        if table not in SCHEMA:
            if not isinstance(values, dict):
                owner = [t for t, keys in SCHEMA.items() if table in keys]
                if owner:
                    raise StudyError(f"{path.name}: {table!r} must be inside its table: put it under [{owner[0]}]")
                raise StudyError(f"{path.name}: {table!r} is not a key{_suggest(table, list(SCHEMA) + list(_TOP_LEVEL))}")
            raise StudyError(f"{path.name}: [{table}] is not a table of a study{_suggest(table, SCHEMA)}")
        if not isinstance(values, dict):
            raise StudyError(f"{path.name}: {table!r} must be a table [{table}], got {values!r}")
        for key in values:
            if key not in SCHEMA[table]:
                raise StudyError(f"{path.name}: [{table}] {key!r} is not a key of [{table}]{_suggest(key, SCHEMA[table])}")
    _overlay(merged, doc, path.name, path.name, origin)
    return text, merged, included


def _overlay(merged: dict, doc: dict, fname: str, source: str, origin: dict) -> None:
    """Merge the raw tables ``doc`` of the file ``source`` over ``merged`` (what the files before it gave), in
    place.

    Single keys override; a sub-table (``[aerodynamics.panels]``) merges key by key; ``[[structure.masses]]``
    append (a file adds stores to the wing it includes); ``[[structure.segments]]`` replace the structure as a
    whole, the uniform keys or the segments before them (a different wing: logged, at WARNING when they replace
    segments, so that a study meant to change one segment does not silently lose the others); ``[sweep.parameters]``
    replaces the included sweep's parameters as a whole (a sweep is one set of parameters; its header names
    them). ``fname`` is the study file being read, for the log line; ``origin`` records which file gave the
    segments (``origin["segments"]``)."""
    for table, values in doc.items():
        if not isinstance(values, dict):  # refused by the including file's checks, or by the included file's own
            merged[table] = values
            continue
        target = merged.setdefault(table, {})
        if table == "structure" and "segments" in values:
            replaced = target.pop("segments", None)
            uniform = [k for k in UNIFORM_KEYS if target.pop(k, None) is not None]
            new = _tables(values["segments"], "segments")
            if replaced is not None:
                log.warning("%s: the %s of %s replace the %s of %s (segments replace the structure as a whole; "
                            "point masses append)", fname, new, source, _tables(replaced, "segments"),
                            origin.get("segments", "an include"))
            elif uniform:
                log.info("%s: the %s of %s replace the uniform [structure] of the included wing (segments replace "
                         "the structure as a whole)", fname, new, source)
            origin["segments"] = source
        for group in _ALTERNATIVES.get(table, ()):
            # a study that sets one of a group of alternatives overrides the others it included
            if any(k in values for k in group):
                for k in group:
                    if k not in values:
                        target.pop(k, None)
        for key, value in values.items():
            spec = SCHEMA.get(table, {}).get(key)
            before = target.get(key)
            if spec is not None and spec.kind == "subtable" and isinstance(value, dict) and isinstance(before, dict):
                target[key] = {**before, **value}
            elif (table, key) == ("structure", "masses") and isinstance(value, list) and isinstance(before, list):
                target[key] = before + value
            else:
                target[key] = value


def _tables(value, key: str) -> str:
    """``"3 [[structure.segments]] tables"`` (or "1 ... table") for a log line; a non-list as it is."""
    if not isinstance(value, list):
        return f"[structure] {key} = {_short(value)}"
    return f"{len(value)} [[structure.{key}]] table{'s' * (len(value) != 1)}"


def load_study(path) -> Study:
    """Read, merge and validate a study file. Raises :class:`StudyError` with a one-line message."""
    path = Path(path)
    text, raw, included = _collect(path, ())
    fname = path.name
    tables: dict = {}
    for table, values in raw.items():
        tables[table] = {k: _check_value(fname, table, k, SCHEMA[table][k], v) for k, v in values.items()}
    structure = tables.get("structure")
    if structure is None:
        raise StudyError(f"{fname}: missing table [structure] (keys: {', '.join(UNIFORM_KEYS)}, SI units, or "
                         "[[structure.segments]] tables)")
    if "segments" in structure:
        both = [k for k in UNIFORM_KEYS if k in structure]
        if both:
            raise StudyError(f"{fname}: [structure] has both the uniform key{'s' * (len(both) > 1)} "
                             f"{', '.join(both)} and [[structure.segments]] tables: give either the six keys "
                             f"{', '.join(UNIFORM_KEYS)} (one uniform segment) or segments, not both")
    else:
        for key in UNIFORM_KEYS:
            spec = SCHEMA["structure"][key]
            if key not in structure:
                raise StudyError(f"{fname}: [structure] missing key {key!r} ({spec.description} [{spec.unit}]; or "
                                 "give [[structure.segments]] tables)")
    flutter = tables.get("flutter", {})
    if "speed_min" in flutter and "speed_max" in flutter and not flutter["speed_min"] < flutter["speed_max"]:
        raise StudyError(f"{fname}: [flutter] speed_min = {flutter['speed_min']!r} and speed_max = "
                         f"{flutter['speed_max']!r}: need speed_min < speed_max [m/s]")
    aero = tables.get("aerodynamics", {})
    if "density" in aero and "altitude" in aero:
        raise StudyError(f"{fname}: [aerodynamics] give either 'density' [kg/m^3] or 'altitude' [m], not both")
    _check_aerodynamics(fname, aero, len(structure.get("segments") or (None,)))
    try:
        built = build_structure(structure)
    except BeamPropertyError as exc:
        raise StudyError(f"{fname}: {exc}") from None
    frozen = MappingProxyType({t: MappingProxyType(v) for t, v in tables.items()})
    study = Study(path, text, frozen, tuple(included), built)
    if "sweep" in tables:
        for name in sweep_parameters(study):
            sweep_parameter(study, name)  # a key that names no table or no key of one: one line now
    return study


def sweep_parameters(study) -> dict:
    """``[sweep.parameters]`` of ``study`` as ``{name: its table}`` with flat names: TOML reads an unquoted
    ``segments.2.GJ = {...}`` as nested tables, which become ``"segments.2.GJ"`` again (a quoted
    ``"segments.2.GJ"`` is that name already). Nested names keep TOML's order: all of one table's keys where its
    first key was written."""
    params = (study.tables.get("sweep") or {}).get("parameters") or {}
    out = {}
    for name, value in params.items():
        if name in ("segments", "masses") and isinstance(value, dict) and all(
                isinstance(v, dict) and not _is_parameter_table(v) for v in value.values()):
            for index, keys in value.items():
                for key, spec in keys.items():
                    out[f"{name}.{index}.{key}"] = spec
        elif name in SCHEMA and isinstance(value, dict) and value and all(
                isinstance(v, dict) and _is_parameter_table(v) for v in value.values()):
            for key, spec in value.items():  # an unquoted aerodynamics.mach: refused by sweep_parameter, by name
                out[f"{name}.{key}"] = spec
        else:
            out[name] = value
    return out


def _is_parameter_table(value: dict) -> bool:
    """Whether ``value`` is the table of one swept parameter (its keys are those of a grid or distribution)."""
    return bool(set(value) & {"values", "start", "stop", "num", "distribution"})


#: the keys of ``[aerodynamics]`` a sweep varies (with :data:`UNIFORM_KEYS`, the plain sweepable names)
SWEEPABLE_AERODYNAMICS = ("semi_chord", "elastic_axis", "density", "altitude", "mach")
#: the plain sweepable parameters; every key of a segment or a mass (:data:`TABLE_ARRAYS`) is swept as
#: ``segments.N.KEY`` or ``masses.N.KEY``
SWEEPABLE = UNIFORM_KEYS + SWEEPABLE_AERODYNAMICS
_COUNT = "a whole-number count of the discretisation, not a property of the wing: run one sweep per value"
_CHOICE = "a choice, not a number: run one sweep per choice"
_SEARCH = ("a search setting, not a property of the wing: a flutter point inside the range searched does not "
           "depend on it")
#: the keys of a study that a sweep does not vary, and why (the one-line error of naming one says it)
NOT_SWEEPABLE = {
    "modes": "[flutter] modes is the number of exact modes, " + _COUNT,
    "speed_min": "[flutter] speed_min is " + _SEARCH,
    "speed_max": "[flutter] speed_max is " + _SEARCH,
    "method": "[flutter] method is the solver, " + _CHOICE,
    "sensitivities": "[flutter] sensitivities is an output option, not a property of the wing",
    "model": "[aerodynamics] model is " + _CHOICE,
    "matched_point": "[aerodynamics] matched_point is an analysis of aeromodal flutter (a sweep runs every case at "
                     "its Mach number); sweep mach instead",
    "panels": "[aerodynamics.panels] is the panel grid, " + _COUNT,
    "chordwise": "[aerodynamics.panels] chordwise is " + _COUNT,
    "spanwise": "[aerodynamics.panels] spanwise is " + _COUNT,
    "spacing": "[aerodynamics.panels] spacing is " + _CHOICE,
    "symmetry": "[aerodynamics.panels] symmetry is " + _CHOICE,
    **{k: f"[sweep] {k} is a setting of the sweep itself" for k in SCHEMA["sweep"]},
    **{k: f"[output] {k} is an output option" for k in SCHEMA["output"]},
    **{k: f"[study] {k} is a text, not a number" for k in SCHEMA["study"]},
    "segments": "a segment's key is swept as segments.N.KEY (N from 1, KEY one of "
                + ", ".join(TABLE_ARRAYS[("structure", "segments")]) + ")",
    "masses": "a mass's key is swept as masses.N.KEY (N from 1, KEY one of "
              + ", ".join(TABLE_ARRAYS[("structure", "masses")]) + ")",
}


def sweep_parameter(study, name: str) -> tuple:
    """Where the swept parameter ``name`` of ``study`` goes: ``(table, index, key, spec)``.

    ``name`` is a key of the uniform ``[structure]`` (``"GJ"``, uniform studies only), of ``[aerodynamics]``
    (:data:`SWEEPABLE_AERODYNAMICS`: ``"semi_chord"``, ``"elastic_axis"``, ``"density"``, ``"altitude"``, and
    ``"mach"`` for the doublet lattice without a matched point), or ``"segments.N.KEY"`` / ``"masses.N.KEY"``:
    key KEY of the N-th ``[[structure.segments]]`` or ``[[structure.masses]]`` table, N counted from 1 in the
    merged study (an include's masses first). ``table`` is ``"structure"``, ``"aerodynamics"``, ``"segments"``
    or ``"masses"``; ``index`` is 0-based (None for a plain key). A :class:`StudyError` (one line) otherwise,
    saying why for a key of the study that is not swept (:data:`NOT_SWEEPABLE`).
    """
    fname = study.path.name
    at = f"{fname}: [sweep.parameters] {name!r}"
    structure = study.tables.get("structure", {})
    aero_keys = SWEEPABLE_AERODYNAMICS
    plain = SWEEPABLE
    if not isinstance(name, str):
        raise StudyError(f"{at}: not a parameter name")
    head, dot, rest = name.partition(".")
    if not dot:
        if name == "mach":
            aero = study.tables.get("aerodynamics", {})
            if aero.get("model", "strip") != "dlm":
                raise StudyError(f"{at}: Theodorsen strip theory is incompressible (M = 0): sweeping mach needs "
                                 "[aerodynamics] model = 'dlm'")
            if aero.get("matched_point", False):
                raise StudyError(f"{at}: [aerodynamics] matched_point = true computes the Mach number from the "
                                 "flutter speed; remove matched_point to sweep mach")
        if name in aero_keys:
            return "aerodynamics", None, name, SCHEMA["aerodynamics"][name]
        if name in UNIFORM_KEYS:
            if "segments" in structure:
                n = len(structure["segments"])
                if n == 1:  # one segment is the uniform wing: its key by the uniform name (as sensitivities name it)
                    return "segments", 0, name, TABLE_ARRAYS[("structure", "segments")][name]
                raise StudyError(f"{at}: this study has {n} [[structure.segments]] tables, not the uniform "
                                 f"[structure]: sweep a segment's key, e.g. 'segments.1.{name}' (1 .. {n})")
            return "structure", None, name, SCHEMA["structure"][name]
        if name in NOT_SWEEPABLE:
            raise StudyError(f"{at} is not swept: {NOT_SWEEPABLE[name]}")
        if name in SCHEMA:
            example = next((k for k in SWEEPABLE if k in SCHEMA[name]), "GJ")
            raise StudyError(f"{at} is a table of a study, not a parameter: name its key alone, e.g. {example!r}")
        options = list(plain) + ["segments.N.KEY", "masses.N.KEY"]
        raise StudyError(f"{at} is not a sweepable parameter{_suggest(name, options)}")
    if head not in ("segments", "masses"):
        if head in SCHEMA and rest in SWEEPABLE:
            raise StudyError(f"{at}: name the key alone, {rest!r} (a dotted name is segments.N.KEY or masses.N.KEY)")
        if head in SCHEMA and rest in NOT_SWEEPABLE:
            raise StudyError(f"{at} is not swept: {NOT_SWEEPABLE[rest]}")
        raise StudyError(f"{at} is not a sweepable parameter: a dotted name is segments.N.KEY or masses.N.KEY"
                         f"{_suggest(head, ('segments', 'masses'))}")
    schema = TABLE_ARRAYS[("structure", head)]
    entries = structure.get(head) or ()
    index, dot, key = rest.partition(".")
    if not dot or not index.isdigit() or not key:
        raise StudyError(f"{at}: expected {head}.N.KEY with N a table number from 1 and KEY one of "
                         f"{', '.join(schema)}")
    n = int(index)
    if not entries and head == "segments" and n == 1 and key in UNIFORM_KEYS:  # the uniform wing is segment 1
        return "structure", None, key, SCHEMA["structure"][key]
    if not entries:
        hint = f"; sweep the uniform key {key!r}" if head == "segments" and key in UNIFORM_KEYS else ""
        raise StudyError(f"{at}: this study has no [[structure.{head}]] tables{hint}")
    if not 1 <= n <= len(entries):
        raise StudyError(f"{at}: there is no [[structure.{head}]] #{n}; this study has {len(entries)} (1 .. "
                         f"{len(entries)})")
    if key not in schema:
        raise StudyError(f"{at}: {key!r} is not a key of [[structure.{head}]]{_suggest(key, schema)}")
    return head, n - 1, key, schema[key]
