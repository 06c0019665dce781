"""What a run stores (:class:`RunRecord`, written by :mod:`pipelines.store`) and what a reader gets back
(:func:`load` -> :class:`Results`: plain typed objects holding numpy arrays; no h5py handle leaks out)."""

from __future__ import annotations

import functools
import hashlib
import math
import platform
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import h5py
import numpy as np

from .errors import PipelineError
from .store import FORMAT, FORMAT_VERSION, new_group, put

__all__ = ["RunRecord", "Results", "ModesRecord", "FlutterRecord", "CurvesRecord", "SensitivityRecord",
           "ResultsFileError", "load", "input_digest", "package_version", "code_digest", "code_files"]

STATIONS = 101  # span stations of the stored mode shapes and resultants
K_GRID = np.geomspace(1e-2, 10.0, 61)  # reduced frequencies of the stored A(k)


class ResultsFileError(PipelineError):
    """A file that is not a readable aeromodal result (missing, corrupt, foreign, or of a newer format)."""


def package_version() -> str:
    """The installed aeromodal version (or "unknown" when run from a source tree that was never installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aeromodal")
    except PackageNotFoundError:
        return "unknown"


#: the packages whose sources make up "the code" of :func:`code_digest`
CODE_PACKAGES = ("modal", "aero", "pipelines")


def code_files() -> list[tuple[str, Path]]:
    """Every ``.py`` file of the imported :data:`CODE_PACKAGES`, as ``(name, path)`` sorted by name, where
    ``name`` is the path inside the package's parent, e.g. ``"aero/flutter/direct.py"``."""
    import importlib.util

    out = []
    for package in CODE_PACKAGES:
        root = Path(importlib.util.find_spec(package).submodule_search_locations[0])
        out += [(f"{package}/{p.relative_to(root).as_posix()}", p) for p in root.rglob("*.py")]
    return sorted(out)


@functools.cache
def code_digest() -> str:
    """SHA-256 (hex) of the code that computes a result: the name and bytes of every file of :func:`code_files`,
    in that order. Computed once per process; part of :func:`input_digest` (the ``--cache`` key) and stored as
    ``/provenance@code_sha256``, so an edited solver never reuses a result of the old code."""
    h = hashlib.sha256()
    for name, path in code_files():
        data = path.read_bytes()
        h.update(f"{name}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest()


def input_digest(study, options: str = "") -> str:
    """SHA-256 of the study text, the texts of its includes, the package version, the code
    (:func:`code_digest`) and the command-line ``options`` that change the result (e.g. ``--method``): the
    cache key."""
    h = hashlib.sha256()
    h.update(study.text.encode("utf-8"))
    for p in study.included:
        h.update(b"\0" + Path(p).read_bytes())
    h.update(b"\0" + package_version().encode())
    h.update(b"\0" + code_digest().encode())
    h.update(b"\0" + options.encode())
    return h.hexdigest()


def _git_commit(root=None) -> str:
    """``HEAD`` of the git checkout the code runs from; empty when ``root`` (the directory holding the
    packages, default this installation's) is not the top of a git work tree, e.g. a site-packages directory
    that happens to lie inside some repository."""
    root = Path(__file__).resolve().parent.parent if root is None else Path(root).resolve()
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, timeout=5)
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != root:
            return ""
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def provenance() -> dict:
    """Package versions, Python, platform and git commit (when the source tree is a git checkout)."""
    import casadi
    import matplotlib
    import scipy

    out = {"aeromodal": package_version(), "python": platform.python_version(), "numpy": np.__version__,
           "scipy": scipy.__version__, "casadi": casadi.__version__, "h5py": h5py.__version__,
           "hdf5": h5py.version.hdf5_version, "matplotlib": matplotlib.__version__,
           "platform": platform.platform(), "git_commit": _git_commit(), "code_sha256": code_digest()}
    try:
        import numba

        out["numba"] = numba.__version__
    except ImportError:  # pragma: no cover
        out["numba"] = ""
    return out


@dataclass(frozen=True)
class RunRecord:
    """Everything one run writes. Built by :func:`pipelines.run.run_study`.

    Attributes
    ----------
    study : pipelines.study.Study
        The validated study (its text is stored verbatim).
    basis : modal.basis.ModalBasis
        The exact modes.
    flutter : aero.analysis.Analysis or None
        Aerodynamic stages, when the study has ``[aerodynamics]``.
    sensitivities : aero.sensitivity.Sensitivities or None
        Flutter sensitivities, when asked for.
    version : str
        aeromodal version.
    options : str
        Command-line options that change the result (part of the input digest), e.g. ``"method=None"``.
    """

    study: object
    basis: object
    flutter: object = None
    sensitivities: object = None
    version: str = field(default_factory=package_version)
    options: str = "method=None"

    @property
    def study_name(self) -> str:
        """The study's name."""
        return self.study.name

    def writers(self):
        """``(group name, writer)`` pairs in file order."""
        out = [("input", self._input), ("structure", self._structure), ("modes", self._modes)]
        if self.flutter is not None:
            out += [("aerodynamics", self._aero), ("flutter", self._flutter)]
        if self.sensitivities is not None:
            out.append(("sensitivities", self._sens))
        out.append(("provenance", self._provenance))
        return out

    def _input(self, g):
        put(g, "study", self.study.text, "-", "the study file, verbatim")
        put(g, "includes", [Path(p).read_text(encoding="utf-8") for p in self.study.included] or [""], "-",
            "included files, verbatim, in order")
        g.attrs["sha256"] = hashlib.sha256(self.study.text.encode("utf-8")).hexdigest()
        g.attrs["input_digest"] = input_digest(self.study, self.options)
        g.attrs["options"] = self.options
        g.attrs["study_file"] = self.study.path.name
        g.attrs["included_files"] = ",".join(Path(p).name for p in self.study.included)

    def _structure(self, g):
        b = self.basis.beam
        for key, unit in (("EI", "N m^2"), ("GJ", "N m^2"), ("m", "kg/m"), ("I_alpha", "kg m"), ("x_alpha", "m"),
                          ("L", "m")):
            g.attrs[key] = getattr(b, key)
            g.attrs[f"{key}_units"] = unit

    def _modes(self, g):
        B = self.basis
        y = np.linspace(0.0, B.beam.L, STATIONS)
        H, Psi = B.evaluate(y)
        r = B.resultants(y)
        sh = B.shapes
        put(g, "omega", B.omega, "rad/s", "natural frequencies")
        put(g, "y", y, "m", "span stations, root to tip")
        put(g, "H", H, "m", "bending displacement (up) per unit modal coordinate, (mode, station)")
        put(g, "Psi", Psi, "rad", "torsional rotation (nose-up) per unit modal coordinate")
        put(g, "slope", r.slope, "rad", "bending slope dH/dy")
        put(g, "moment", r.moment, "N m", "bending moment -EI H''")
        put(g, "shear", r.shear, "N", "shear force EI H'''")
        put(g, "torque", r.torque, "N m", "torque GJ Psi'")
        put(g, "coefficients", sh.coefficients, "-", "stable-basis coefficients (modal.shapes)")
        put(g, "wavenumbers", sh.wavenumbers, "-", "alpha, beta, gamma of eq. (13)")
        put(g, "direction", sh.direction, "-", "unit (H/r_g, Psi) per root")
        put(g, "generalized_mass", B.generalized_mass, "-", "mass-normalised: identity")
        put(g, "generalized_stiffness", B.generalized_stiffness, "1/s^2", "diag(omega^2)")
        put(g, "bending_share", B.bending_share, "-", "bending fraction of the strain energy")
        put(g, "labels", B.labels(), "-", "mode names")
        s = B.spectrum
        g.attrs.update(count_below=int(s.count), certified_upper=float(s.upper), elements=int(s.elements),
                       quadrature_order=int(B.quadrature_order), normalization=B.normalization)
        put(g, "certificate_points", s.certificate[0], "rad/s", "frequencies between consecutive natural ones")
        put(g, "certificate_counts", np.asarray(s.certificate[1], dtype=np.int64), "-", "Wittrick-Williams J there")

    def _aero(self, g):
        fs = self.flutter
        sec = fs.model.aero.section
        g.attrs.update(semi_chord=sec.semi_chord, elastic_axis=sec.elastic_axis, density=sec.density,
                       altitude=math.nan if sec.altitude is None else sec.altitude)
        g.attrs.update(semi_chord_units="m", elastic_axis_units="semichords aft of mid-chord",
                       density_units="kg/m^3", altitude_units="m")
        put(g, "k", K_GRID, "-", "reduced frequencies omega b / V")
        put(g, "A", fs.model.aero.A(K_GRID), "-",
            "generalised aerodynamic matrices A(k), (k, mode, mode), complex: force = omega^2 A(k) q")
        put(g, "Q", fs.model.aero.Q(K_GRID), "-",
            "Q(k) = k^2 A(k), (k, mode, mode), complex: force = (V/b)^2 Q(k) q (the p-k form)")
        put(g, "integrals", fs.model.aero.integrals, "m/kg, 1/kg, 1/kg, 1/(kg m)",
            "int H_i H_j, H_i Psi_j, Psi_i H_j, Psi_i Psi_j dy")

    def _flutter(self, g):
        fs = self.flutter
        div = fs.divergence
        g.attrs["method"] = fs.result.method
        g.attrs["divergence_speed"] = div.speed if div.diverges else math.nan
        g.attrs["divergence_speed_units"] = "m/s"
        results = [fs.result] + ([fs.sweep] if fs.sweep is not None and fs.sweep.method != fs.result.method else [])
        for r in results:
            mg = new_group(g, r.method)
            _write_flutter(mg, r)
            mg.attrs["divergence_speed"] = g.attrs["divergence_speed"]

    def _sens(self, g):
        s = self.sensitivities
        from aero.sensitivity import UNITS

        put(g, "parameters", list(s.parameters), "-", "parameter names")
        put(g, "values", [s.values[p] for p in s.parameters], "SI (see units_of_parameters)", "nominal values")
        put(g, "units_of_parameters", [UNITS[p] for p in s.parameters], "-", "unit of each parameter")
        put(g, "flutter_speed", [s.flutter_speed[p] for p in s.parameters], "m/s per unit of parameter", "dV_f/dp")
        put(g, "flutter_frequency", [s.flutter_frequency[p] for p in s.parameters], "rad/s per unit of parameter",
            "domega_f/dp")

    def _provenance(self, g):
        for k, v in provenance().items():
            g.attrs[k] = v


#: the stored record of a damping zero crossing (:class:`aero.flutter.Crossing`), field by field
CROSSING_DTYPE = np.dtype([("speed", "<f8"), ("frequency", "<f8"), ("reduced_frequency", "<f8"), ("branch", "<i8"),
                           ("destabilising", "?"), ("refined", "?")])


def _write_flutter(g, r):
    nan = math.nan
    put(g, "speed", nan if r.speed is None else r.speed, "m/s", "flutter speed (NaN: no flutter up to speed_max)")
    put(g, "frequency", nan if r.frequency is None else r.frequency, "rad/s", "flutter frequency")
    put(g, "reduced_frequency", nan if r.reduced_frequency is None else r.reduced_frequency, "-", "omega b / V")
    put(g, "branch", -1 if r.branch is None else r.branch, "-", "fluttering branch (-1: none)")
    n = r.modes
    put(g, "vector", np.full(n, nan + 0j) if r.vector is None else r.vector, "-", "flutter eigenvector, complex")
    put(g, "participation", np.full(n, nan) if r.participation is None else r.participation, "-",
        "|q_i|^2 / sum |q|^2")
    g.attrs.update(flutters=bool(r.flutters), message=r.message, speed_max=float(r.speed_max),
                   speed_min=float(r.speed_min), status=r.status, critical=r.critical or "",
                   residual=float(r.residual), modes=int(n))
    g.attrs.update(speed_min_units="m/s", speed_max_units="m/s")
    put(g, "unstable_branches", np.asarray(r.unstable_branches, dtype=np.int64), "-",
        "branches already unstable at speed_min (status 'unstable below speed_min')")
    put(g, "crossings", np.array([tuple(getattr(c, f) for f in CROSSING_DTYPE.names) for c in r.crossings],
                                 dtype=CROSSING_DTYPE),
        "m/s, rad/s, -, -, -, -", "damping zero crossings, one record each: speed [m/s], frequency [rad/s], "
        "reduced_frequency [-], branch, destabilising (onset), refined (solves the flutter equation; false: a "
        "seed's interpolation)")
    if r.curves is not None:
        c = new_group(g, "curves")
        put(c, "speed", r.curves.speed, "m/s")
        put(c, "damping", r.curves.damping, "-", "g, positive unstable")
        put(c, "frequency", r.curves.frequency, "rad/s")
        put(c, "reduced_frequency", r.curves.reduced_frequency, "-")
        put(c, "mac", r.curves.mac, "-", "MAC with the previous point")
        put(c, "low_mac", np.asarray(r.curves.low_mac, dtype=np.int64).reshape(-1, 2), "-", "(point, branch)")


# --------------------------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class ModesRecord:
    """The stored modal basis (arrays as in the file; see docs/hdf5.md for shapes and units).

    Attributes
    ----------
    omega, y, H, Psi, slope, moment, shear, torque : ndarray
        [rad/s], [m], [m], [rad], [rad], [N m], [N], [N m].
    coefficients, wavenumbers, direction : ndarray
        Stable-basis data [-].
    generalized_mass, generalized_stiffness : ndarray
        [-], [1/s^2].
    bending_share : ndarray
        [-].
    labels : tuple of str
        Mode names.
    count_below : int
        Certified count.
    certified_upper : float
        [rad/s].
    """

    omega: np.ndarray
    y: np.ndarray
    H: np.ndarray
    Psi: np.ndarray
    slope: np.ndarray
    moment: np.ndarray
    shear: np.ndarray
    torque: np.ndarray
    coefficients: np.ndarray
    wavenumbers: np.ndarray
    direction: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    bending_share: np.ndarray
    labels: tuple
    count_below: int
    certified_upper: float
    certificate_points: np.ndarray
    certificate_counts: np.ndarray


@dataclass(frozen=True)
class CurvesRecord:
    """Stored sweep curves (speed, damping, frequency, reduced_frequency, mac: (points, branches); low_mac)."""

    speed: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    reduced_frequency: np.ndarray
    mac: np.ndarray
    low_mac: np.ndarray


@dataclass(frozen=True)
class FlutterRecord:
    """A stored flutter result (None where there is no flutter up to ``speed_max``).

    Attributes
    ----------
    method : str
        Solver.
    flutters : bool
        Whether a flutter point was found.
    speed, frequency, reduced_frequency : float or None
        [m/s], [rad/s], [-].
    branch : int or None
        Fluttering branch.
    vector, participation : ndarray
        Flutter eigenvector (complex) and participation [-].
    crossings : ndarray
        (c, 5): speed [m/s], frequency [rad/s], k [-], branch, destabilising (1/0).
    speed_max : float
        [m/s].
    message : str
        One line.
    curves : CurvesRecord or None
        The sweep.
    """

    method: str
    flutters: bool
    speed: float | None
    frequency: float | None
    reduced_frequency: float | None
    branch: int | None
    vector: np.ndarray
    participation: np.ndarray
    crossings: np.ndarray
    speed_max: float
    residual: float
    message: str
    curves: CurvesRecord | None
    speed_min: float = math.nan
    status: str = ""
    critical: str | None = None

    @property
    def speed_range(self) -> tuple:
        """``(speed_min, speed_max)`` [m/s]: the airspeeds searched (speed_min NaN in files written before it
        was stored)."""
        return (self.speed_min, self.speed_max)


@dataclass(frozen=True)
class SensitivityRecord:
    """Stored sensitivities: ``parameters`` (names), ``values``, ``units``, ``flutter_speed``, ``flutter_frequency``."""

    parameters: tuple
    values: np.ndarray
    units: tuple
    flutter_speed: np.ndarray
    flutter_frequency: np.ndarray


@dataclass(frozen=True)
class Results:
    """A result file's contents as plain typed objects.

    Attributes
    ----------
    path : Path
        The file.
    study_name : str
        From the study.
    study_text : str
        The study file, verbatim.
    input_sha256 : str
        SHA-256 of the study text.
    structure : Mapping
        EI, GJ, m, I_alpha, x_alpha, L [SI].
    modes : ModesRecord
        The modal basis.
    aerodynamics : Mapping or None
        Section values and ``k``, ``A``, ``integrals``.
    flutter : FlutterRecord or None
        The requested method's result.
    flutter_methods : Mapping
        Every stored method's result (e.g. the direct point and its p-k sweep).
    divergence_speed : float or None
        [m/s].
    sensitivities : SensitivityRecord or None
        Flutter sensitivities.
    provenance : Mapping
        Versions, platform, git commit.
    """

    path: Path
    study_name: str
    format_version: int
    aeromodal_version: str
    study_text: str
    input_sha256: str
    input_digest: str
    structure: MappingProxyType
    modes: ModesRecord
    aerodynamics: MappingProxyType | None
    flutter: FlutterRecord | None
    flutter_methods: MappingProxyType
    divergence_speed: float | None
    sensitivities: SensitivityRecord | None
    provenance: MappingProxyType

    def beam(self):
        """The stored structure as a :class:`modal.CantileverBeam`."""
        from modal import CantileverBeam

        return CantileverBeam(**dict(self.structure))


def _ro(a):
    a = np.array(a)
    a.setflags(write=False)
    return a


def _str(v):
    return v.decode("utf-8") if isinstance(v, bytes) else str(v)


def _strings(ds):
    return tuple(_str(v) for v in np.atleast_1d(ds[()]))


def _opt(v):
    return None if (isinstance(v, float) and math.isnan(v)) else v


_KINDS = {"f": "float64", "c": "complex128", "i": "int64", "S": "UTF-8 string"}


class _Reader:
    """Reads datasets of one open file, checking each one's dtype and shape against the layout of docs/hdf5.md.

    A shape is a tuple of ints and dimension names; a name is bound to the first size seen for it (``n`` from
    ``/modes/omega``), so every later dataset must agree with it.
    """

    def __init__(self, path):
        self.path = path
        self.dims: dict = {}

    def fail(self, what: str):
        raise ResultsFileError(f"{str(self.path)!r} is incomplete or damaged: {what}")

    def array(self, g, name, shape, kind="f"):
        if name not in g:
            self.fail(f"dataset {g.name.rstrip('/')}/{name} is missing")
        ds = g[name]
        if not isinstance(ds, h5py.Dataset):
            self.fail(f"{ds.name} is a group, expected a dataset")
        a = ds[()]
        a = np.asarray(a)
        ok = a.dtype.kind == kind or (kind == "f" and a.dtype.kind in "iu") or (kind == "i" and a.dtype.kind == "u")
        if kind == "S":
            ok = a.dtype.kind in "SUO" and all(isinstance(v, (bytes, str)) for v in a.ravel())
        if not ok:
            self.fail(f"dataset {ds.name} has dtype {a.dtype}, expected {_KINDS[kind]}")
        want = []
        for d in shape:
            want.append(d if isinstance(d, int) else self.dims.get(d, d))
        if len(a.shape) != len(want) or any(isinstance(w, int) and w != got for w, got in zip(want, a.shape)):
            names = ", ".join(f"{d} = {self.dims[d]}" for d in shape if isinstance(d, str) and d in self.dims)
            self.fail(f"dataset {ds.name} has shape {tuple(a.shape)}, expected {_shape(want)}"
                      + (f" ({names})" if names else ""))
        for d, got in zip(shape, a.shape):
            if isinstance(d, str):
                self.dims.setdefault(d, int(got))
        return a

    def ro(self, g, name, shape, kind="f"):
        return _ro(self.array(g, name, shape, kind))

    def scalar(self, g, name, kind="f"):
        a = self.array(g, name, (), kind)
        return float(a) if kind == "f" else int(a)

    def attr(self, g, name, kind="f"):
        if name not in g.attrs:
            self.fail(f"attribute {name!r} of {g.name} is missing")
        v = g.attrs[name]
        a = np.asarray(v)
        if kind == "S":
            if not isinstance(v, (str, bytes)):
                self.fail(f"attribute {name!r} of {g.name} is {a.dtype}, expected a string")
            return _str(v)
        if a.shape != () or a.dtype.kind not in ("fiub" if kind == "f" else "iub" if kind == "i" else "b"):
            self.fail(f"attribute {name!r} of {g.name} has dtype {a.dtype} and shape {a.shape}, expected a "
                      f"{ {'f': 'float64', 'i': 'int64', 'b': 'bool'}[kind]} scalar")
        return float(a) if kind == "f" else int(a) if kind == "i" else bool(a)

    def group(self, f, name):
        if name not in f:
            self.fail(f"group {f.name.rstrip('/')}/{name} is missing")
        g = f[name]
        if not isinstance(g, h5py.Group):
            self.fail(f"{g.name} is a dataset, expected a group")
        return g


def _shape(dims) -> str:
    inner = ", ".join(str(d) for d in dims)
    return f"({inner},)" if len(dims) == 1 else f"({inner})"


def _read_flutter(g, rd: _Reader | None = None) -> FlutterRecord:
    """One ``/flutter/<method>`` group; ``rd`` checks shapes against ``n`` (modes) when given."""
    rd = rd if rd is not None else _Reader(g.file.filename)
    curves = None
    if "curves" in g:
        c = rd.group(g, "curves")
        p = f"p_{g.name}"  # points of this method's sweep
        curves = CurvesRecord(*(rd.ro(c, k, (p, "n")) for k in ("speed", "damping", "frequency", "reduced_frequency",
                                                                "mac")),
                              rd.ro(c, "low_mac", (f"l_{g.name}", 2), "i"))
    branch = rd.scalar(g, "branch", "i")
    n = rd.dims.get("n")
    if n is not None and not -1 <= branch < n:
        rd.fail(f"dataset {g.name}/branch = {branch} is not a branch of the {n} modes (0..{n - 1}, or -1 for none)")
    if "crossings" in g and g["crossings"].dtype.names is not None:
        if g["crossings"].dtype.names != CROSSING_DTYPE.names:
            rd.fail(f"dataset {g.name}/crossings has the fields {g['crossings'].dtype.names}, expected "
                    f"{CROSSING_DTYPE.names}")
        crossings = rd.array(g, "crossings", (f"c_{g.name}",), g["crossings"].dtype.kind)
    else:  # written before crossings were named records: (c, 5) floats
        crossings = rd.array(g, "crossings", (f"c_{g.name}", 5))
    flutters = rd.attr(g, "flutters", "b")
    from aero.solvers import CRITICAL, STATUSES

    if "status" in g.attrs:  # files written before the status was stored: stable up to speed_max, or flutter
        status = rd.attr(g, "status", "S")
        if status not in STATUSES:
            rd.fail(f"attribute 'status' of {g.name} is {status!r}, expected one of {', '.join(STATUSES)}")
        critical = rd.attr(g, "critical", "S") or None
        if critical is not None and critical not in CRITICAL:
            rd.fail(f"attribute 'critical' of {g.name} is {critical!r}, expected one of {', '.join(CRITICAL)}")
        speed_min = rd.attr(g, "speed_min")
    else:
        status, critical, speed_min = STATUSES[0] if flutters else STATUSES[1], None, math.nan
    if (status == STATUSES[0]) != flutters:
        rd.fail(f"attributes of {g.name} disagree: status {status!r} but flutters = {flutters}")
    return FlutterRecord(
        method=g.name.rsplit("/", 1)[-1], flutters=flutters,
        speed=_opt(rd.scalar(g, "speed")), frequency=_opt(rd.scalar(g, "frequency")),
        reduced_frequency=_opt(rd.scalar(g, "reduced_frequency")), branch=None if branch < 0 else branch,
        vector=rd.ro(g, "vector", ("n",), "c"), participation=rd.ro(g, "participation", ("n",)),
        crossings=_ro(crossings), speed_max=rd.attr(g, "speed_max"), residual=rd.attr(g, "residual"),
        message=rd.attr(g, "message", "S"), curves=curves, speed_min=speed_min, status=status, critical=critical,
    )


def load(path) -> Results:
    """Read a result file written by ``aeromodal run``. Raises :class:`ResultsFileError` for anything else.

    Every dataset is checked against the layout of docs/hdf5.md (dtype, and shape consistent with the number
    of modes ``n``, stations ``s`` and reduced frequencies ``m``); a mismatch names the dataset, its shape and
    the expected one.
    """
    path = Path(path)
    if path.is_dir():
        raise ResultsFileError(f"{str(path)!r} is a directory, not a result file; give an .h5 file from aeromodal run")
    if not path.is_file():
        if path.exists():
            raise ResultsFileError(f"{str(path)!r} is not a regular file, not a result file")
        raise ResultsFileError(f"{str(path)!r}: no such result file")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise ResultsFileError(f"{str(path)!r} is not a readable HDF5 file (corrupt, truncated or not HDF5)") from None
    # h5py reports damaged metadata as KeyError, OSError or RuntimeError, bad values as ValueError/TypeError
    damaged = (KeyError, ValueError, TypeError, OSError, RuntimeError)
    with f:
        try:
            fmt = f.attrs.get("format")
            raw_version = f.attrs.get("format_version")
        except damaged as exc:
            raise ResultsFileError(f"{str(path)!r} is damaged (unreadable root attributes: {exc})") from None
        if not isinstance(fmt, (str, bytes)) or _str(fmt) != FORMAT:
            shown = _str(fmt) if isinstance(fmt, (str, bytes)) else "missing" if fmt is None else "not a string"
            raise ResultsFileError(f"{str(path)!r} is an HDF5 file but not an aeromodal result "
                                   f"(attribute format = {shown!r}, expected {FORMAT!r})")
        try:
            version = int(raw_version)
            if isinstance(raw_version, (bytes, str)) or version != raw_version:
                raise ValueError
        except (TypeError, ValueError):
            shown = _str(raw_version) if isinstance(raw_version, (str, bytes)) else np.asarray(raw_version).tolist()
            raise ResultsFileError(f"{str(path)!r} has no valid format_version (got {shown!r}); "
                                   f"expected a whole number <= {FORMAT_VERSION}") from None
        if version > FORMAT_VERSION:
            raise ResultsFileError(f"{str(path)!r} has format_version {version}; this aeromodal reads up to "
                                   f"{FORMAT_VERSION}: upgrade aeromodal")
        try:
            return _load(f, path, version)
        except ResultsFileError:
            raise
        except damaged as exc:
            raise ResultsFileError(f"{str(path)!r} is incomplete or damaged: {' '.join(str(exc).split())}") from None


def _load(f, path, version) -> Results:
    rd = _Reader(path)
    inp = rd.group(f, "input")
    sg = rd.group(f, "structure")
    struct = MappingProxyType({k: rd.attr(sg, k) for k in ("EI", "GJ", "m", "I_alpha", "x_alpha", "L")})
    g = rd.group(f, "modes")
    omega = rd.ro(g, "omega", ("n",))
    if omega.size == 0:
        rd.fail("dataset /modes/omega is empty; a result holds at least one mode")
    y = rd.ro(g, "y", ("s",))
    shaped = {"H": ("n", "s"), "Psi": ("n", "s"), "slope": ("n", "s"), "moment": ("n", "s"), "shear": ("n", "s"),
              "torque": ("n", "s"), "coefficients": ("n", 6), "wavenumbers": ("n", 3), "direction": ("n", 3, 2),
              "generalized_mass": ("n", "n"), "generalized_stiffness": ("n", "n"), "bending_share": ("n",)}
    arrays = {k: rd.ro(g, k, shape) for k, shape in shaped.items()}
    rd.array(g, "labels", ("n",), "S")
    modes = ModesRecord(
        omega, y, **arrays,
        labels=_strings(g["labels"]), count_below=rd.attr(g, "count_below", "i"),
        certified_upper=rd.attr(g, "certified_upper"), certificate_points=rd.ro(g, "certificate_points", ("n",)),
        certificate_counts=rd.ro(g, "certificate_counts", ("n",), "i"),
    )
    aero = None
    if "aerodynamics" in f:
        a = rd.group(f, "aerodynamics")
        aero = MappingProxyType({
            "semi_chord": rd.attr(a, "semi_chord"), "elastic_axis": rd.attr(a, "elastic_axis"),
            "density": rd.attr(a, "density"), "altitude": _opt(rd.attr(a, "altitude")),
            "k": rd.ro(a, "k", ("m",)), "A": rd.ro(a, "A", ("m", "n", "n"), "c"), "Q": rd.ro(a, "Q", ("m", "n", "n"), "c"),
            "integrals": rd.ro(a, "integrals", (4, "n", "n")),
        })
    flutter, methods, vdiv = None, {}, None
    if "flutter" in f:
        fg = rd.group(f, "flutter")
        methods = {name: _read_flutter(rd.group(fg, name), rd) for name in fg}
        requested = rd.attr(fg, "method", "S")
        if requested not in methods:
            rd.fail(f"/flutter names method {requested!r}, but it has no group /flutter/{requested}")
        flutter = methods[requested]
        vdiv = _opt(rd.attr(fg, "divergence_speed"))
    sens = None
    if "sensitivities" in f:
        s = rd.group(f, "sensitivities")
        rd.array(s, "parameters", ("q",), "S")
        rd.array(s, "units_of_parameters", ("q",), "S")
        sens = SensitivityRecord(_strings(s["parameters"]), rd.ro(s, "values", ("q",)),
                                 _strings(s["units_of_parameters"]), rd.ro(s, "flutter_speed", ("q",)),
                                 rd.ro(s, "flutter_frequency", ("q",)))
    prov = MappingProxyType({k: _str(v) for k, v in rd.group(f, "provenance").attrs.items()})
    rd.array(inp, "study", (), "S")
    return Results(path, rd.attr(f, "study_name", "S"), version, rd.attr(f, "aeromodal_version", "S"),
                   _str(inp["study"][()]), rd.attr(inp, "sha256", "S"), rd.attr(inp, "input_digest", "S"), struct,
                   modes, aero, flutter, MappingProxyType(methods), vdiv, sens, prov)
