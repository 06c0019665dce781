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
from .store import FORMAT, FORMAT_VERSION, Opened, new_group, put

__all__ = ["RunRecord", "Results", "ModesRecord", "FlutterRecord", "CurvesRecord", "SensitivityRecord", "DLMRecord",
           "AERODYNAMIC_MODELS", "aerodynamic_model_of", "flutter_pressures",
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


#: the packages whose installed versions /provenance stores, in its order
PROVENANCE_PACKAGES = ("numpy", "scipy", "casadi", "h5py", "matplotlib", "numba")


def _installed_version(distribution: str) -> str:
    """The installed version of ``distribution`` from its metadata ("" when it is not installed), without
    importing it."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(distribution)
    except PackageNotFoundError:
        return ""


def provenance() -> dict:
    """Package versions, Python, platform and git commit (when the source tree is a git checkout).

    The versions are read from the installed packages' metadata (:func:`importlib.metadata.version`), never by
    importing them: importing matplotlib while a file is being written leaves reference cycles (exceptions
    caught during its import keep their frames, and with them the writer's h5py objects) that only the cyclic
    garbage collector frees, at a moment that depends on the process."""
    return {"aeromodal": package_version(), "python": platform.python_version(),
            **{name: _installed_version(name) for name in PROVENANCE_PACKAGES},
            "hdf5": h5py.version.hdf5_version, "platform": platform.platform(), "git_commit": _git_commit(),
            "code_sha256": code_digest()}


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
        from modal.structure import MASS_PROPERTIES, PROPERTIES

        b = self.basis.beam
        g.attrs["model"] = type(b).__name__
        g.attrs["span"] = float(self.basis.span)
        g.attrs["span_units"] = "m"
        _table(g, "segments", [[getattr(s, k) for k in PROPERTIES] for s in b.segments], PROPERTIES,
               SEGMENT_UNITS, "the uniform segments, root to tip (modal.Segment)")
        _table(g, "masses", [[getattr(p, k) for k in MASS_PROPERTIES] for p in b.masses], MASS_PROPERTIES,
               MASS_UNITS, "the point masses (modal.PointMass): station, mass, c.g. aft of the elastic axis, pitch "
               "inertia about the elastic axis")
        put(g, "boundaries", np.asarray(self.basis.quadrature.boundaries, dtype=float), "m",
            "segment ends, root (0) to tip (span)")

    def _modes(self, g):
        B = self.basis
        y = stations_of(B.span, B.quadrature.boundaries, [p.y for p in B.beam.masses])
        H, Psi = B.evaluate(y)
        r = B.resultants(y)
        put(g, "omega", B.omega, "rad/s", "natural frequencies")
        put(g, "y", y, "m", "span stations, root to tip: 101 uniform ones, every segment boundary and mass station")
        put(g, "H", H, "m", "bending displacement (up) per unit modal coordinate, (mode, station)")
        put(g, "Psi", Psi, "rad", "torsional rotation (nose-up) per unit modal coordinate")
        put(g, "slope", r.slope, "rad", "bending slope dH/dy")
        put(g, "moment", r.moment, "N m", "bending moment -EI H''")
        put(g, "shear", r.shear, "N", "shear force EI H'''")
        put(g, "torque", r.torque, "N m", "torque GJ Psi'")
        put(g, "generalized_mass", B.generalized_mass, "-", "mass-normalised: identity")
        put(g, "generalized_stiffness", B.generalized_stiffness, "1/s^2", "diag(omega^2)")
        put(g, "bending_share", B.bending_share, "-", "bending fraction of the strain energy")
        put(g, "labels", B.labels(), "-", "mode names")
        s = B.spectrum
        g.attrs.update(count_below=int(s.count), certified_upper=float(s.upper),
                       elements=int(getattr(s, "elements", len(B.beam.segments))),
                       quadrature_order=int(B.quadrature_order), normalization=B.normalization)
        put(g, "certificate_points", s.certificate[0], "rad/s", "frequencies between consecutive natural ones")
        put(g, "certificate_counts", np.asarray(s.certificate[1], dtype=np.int64), "-", "Wittrick-Williams J there")
        with Opened() as opened:
            _write_quadrature(opened(new_group(g, "quadrature")), B)

    def _aero(self, g):
        fs = self.flutter
        aero = fs.model.aero
        nseg = len(self.basis.beam.segments)
        sections, ref = aero_sections(aero, nseg)
        sec = sections[0]
        g.attrs.update(semi_chord=sec.semi_chord, elastic_axis=sec.elastic_axis, density=sec.density,
                       altitude=math.nan if sec.altitude is None else sec.altitude, reference_semi_chord=ref)
        g.attrs.update(semi_chord_units="m", elastic_axis_units="semichords aft of mid-chord",
                       density_units="kg/m^3", altitude_units="m", reference_semi_chord_units="m")
        _table(g, "sections", [[s.semi_chord, s.elastic_axis] for s in sections], ("semi_chord", "elastic_axis"),
               ("m", "semichords aft of mid-chord"), "aerodynamic section of each segment, root to tip")
        model = aerodynamic_model_of(aero)
        g.attrs.update(aerodynamic_model=model, mach=float(getattr(aero, "mach", 0.0)), mach_units="-",
                       matched_point=bool(self.study.get("aerodynamics", "matched_point", False)))
        if model == "dlm":
            self._dlm(g, aero)
            return
        put(g, "k", K_GRID, "-", "reduced frequencies omega b_ref / V (b_ref: reference_semi_chord)")
        put(g, "A", aero.A(K_GRID), "-",
            "generalised aerodynamic matrices A(k), (k, mode, mode), complex: force = omega^2 A(k) q")
        put(g, "Q", aero.Q(K_GRID), "-",
            "Q(k) = k^2 A(k), (k, mode, mode), complex: force = (V/b_ref)^2 Q(k) q (the p-k form)")
        put(g, "integrals", segment_integrals(aero.integrals, nseg), "m/kg, 1/kg, 1/kg, 1/(kg m)",
            "int H_i H_j, H_i Psi_j, Psi_i H_j, Psi_i Psi_j dy over each segment, (segment, 4, mode, mode)")

    def _dlm(self, g, aero):
        """The doublet-lattice model (docs/hdf5.md): Q_hh at its table, the panel grid, the AIC settings and the
        box pressures of the flutter mode."""
        ks = np.asarray(aero.ks, dtype=float)
        Q = np.asarray(aero.table, dtype=complex)
        with np.errstate(divide="ignore", invalid="ignore"):
            A = np.where((ks > 0.0)[:, None, None], Q / (ks * ks)[:, None, None], complex(math.nan, math.nan))
        put(g, "k", ks, "-", "the doublet-lattice table's reduced frequencies omega b_ref / V (b_ref: "
            "reference_semi_chord), from 0")
        put(g, "A", A, "-", "A(k) = Q_hh(k) / k^2, (k, mode, mode), complex: force = omega^2 A(k) q (NaN at k = 0, "
            "where only Q is defined)")
        put(g, "Q", Q, "-", "doublet-lattice Q_hh(k) = (rho b_ref^2 / 2) G(k), (k, mode, mode), complex: force = "
            "(V/b_ref)^2 Q(k) q (the p-k form); between the k the model interpolates by a cubic spline")
        with Opened() as opened:
            self._dlm_group(opened(new_group(g, "dlm")), aero, ks)

    def _dlm_group(self, d, aero, ks):
        """``/aerodynamics/dlm``: the panel grid, the AIC settings (``ks``: the table's reduced frequencies [-])
        and the box pressures of the flutter mode."""
        grid = aero.grid
        b = grid.boxes
        d.attrs.update(chordwise=int(grid.chordwise), spanwise=int(grid.spanwise), boxes=int(grid.n),
                       spacing=grid.spacing, symmetry=grid.symmetry, mach=float(aero.mach), mach_units="-",
                       half_span=float(grid.span), half_span_units="m", grid_sha256=grid.digest)
        settings = getattr(aero, "settings", {})
        d.attrs.update({k: str(settings[k]) for k in ("kernel", "interpolation") if k in settings})
        put(d, "k_r", ks / float(aero.reference_semi_chord), "1/m",
            "panelaero's reduced frequencies omega / V = k / b_ref of the AIC matrices, one per k")
        put(d, "y_edges", grid.y_edges, "m", "spanwise strip edges, root (0, the plane of symmetry) to tip")
        put(d, "x_le", grid.x_le, "m", "leading edge of each strip, aft of the elastic axis")
        put(d, "chord", grid.chord, "m", "chord of each strip")
        corners = np.stack([np.column_stack([b["x0"], b["y0"]]), np.column_stack([b["x0"], b["y1"]]),
                            np.column_stack([b["x0"] + b["dx"], b["y1"]]),
                            np.column_stack([b["x0"] + b["dx"], b["y0"]])], axis=1)
        put(d, "corners", corners, "m", "box corners (x aft of the elastic axis, y outboard), (box, 4, 2): leading "
            "edge inboard, leading edge outboard, trailing edge outboard, trailing edge inboard; boxes strip by "
            "strip from the root, leading edge first")
        put(d, "force_points", np.column_stack([b["x_force"], b["y"]]), "m",
            "(x, y) of each box's 1/4-chord point, where its force acts, (box, 2)")
        put(d, "downwash_points", np.column_stack([b["x_wash"], b["y"]]), "m",
            "(x, y) of each box's 3/4-chord collocation point, (box, 2)")
        put(d, "area", b["area"], "m^2", "box areas")
        r = self.flutter.result
        if r.flutters and r.vector is not None:
            cp = flutter_pressures(self.basis, aero, r.reduced_frequency, r.vector)
            ds = put(d, "flutter_cp", cp, "-", "box pressure coefficients of the flutter mode at the flutter k (the "
                     "stored eigenvector /flutter/<method>/vector as the motion, e^{i omega t}; positive up)")
            ds.attrs.update(reduced_frequency=float(r.reduced_frequency), method=r.method)

    def _flutter(self, g):
        fs = self.flutter
        div = fs.divergence
        g.attrs["method"] = fs.result.method
        g.attrs["divergence_speed"] = div.speed if div.diverges else math.nan
        g.attrs["divergence_speed_units"] = "m/s"
        results = [fs.result] + ([fs.sweep] if fs.sweep is not None and fs.sweep.method != fs.result.method else [])
        for r in results:
            with Opened() as opened:
                mg = opened(new_group(g, r.method))
                _write_flutter(mg, r)
                mg.attrs["divergence_speed"] = g.attrs["divergence_speed"]

    def _sens(self, g):
        s = self.sensitivities
        put(g, "parameters", list(s.parameters), "-", "parameter names")
        put(g, "values", [s.values[p] for p in s.parameters], "SI (see units_of_parameters)", "nominal values")
        put(g, "units_of_parameters", [s.units[p] for p in s.parameters], "-", "unit of each parameter")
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
        with Opened() as opened:
            _write_curves(opened(new_group(g, "curves")), r.curves)


def _write_curves(c, curves):
    """``curves/``: the sweep's curves of a flutter method, point by point."""
    put(c, "speed", curves.speed, "m/s")
    put(c, "damping", curves.damping, "-", "g, positive unstable")
    put(c, "frequency", curves.frequency, "rad/s")
    put(c, "reduced_frequency", curves.reduced_frequency, "-")
    put(c, "mac", curves.mac, "-", "MAC with the previous point")
    put(c, "low_mac", np.asarray(curves.low_mac, dtype=np.int64).reshape(-1, 2), "-", "(point, branch)")


#: units of the columns of /structure/segments and /structure/masses (modal.structure.PROPERTIES, MASS_PROPERTIES)
SEGMENT_UNITS = ("N m^2", "N m^2", "kg/m", "kg m", "m", "m")
MASS_UNITS = ("m", "kg", "m", "kg m^2")
#: the mode values stored at the quadrature nodes, (dataset, y-derivative)
NODE_VALUES = (("H", 0), ("Psi", 0), ("dH", 1), ("dPsi", 1), ("d2H", 2), ("d2Psi", 2))
_NODE_UNITS = {"H": "m", "Psi": "rad", "dH": "rad", "dPsi": "rad/m", "d2H": "1/m", "d2Psi": "rad/m^2"}


def stations_of(span, boundaries=(), mass_stations=(), count: int = STATIONS) -> np.ndarray:
    """``count`` uniform stations on ``[0, span]`` [m] with every segment boundary and mass station [m] added,
    sorted; a uniform station within ``1e-12 span`` of one of those is replaced by it (no near-duplicates)."""
    span = float(span)
    exact = np.unique(np.concatenate([np.asarray(boundaries, dtype=float).ravel(),
                                      np.asarray(mass_stations, dtype=float).ravel()]))
    exact = exact[(exact >= 0.0) & (exact <= span)]
    uniform = np.linspace(0.0, span, int(count))
    if exact.size:
        uniform = uniform[np.min(np.abs(uniform[:, None] - exact[None, :]), axis=1) > 1e-12 * span]
    return np.unique(np.concatenate([uniform, exact]))


def _table(g, name, rows, fields, units, description):
    """A table as one dataset of float64 records (a compound type, one field per column), ``(rows,)``; each
    column's unit in the attribute ``<field>_units`` and all of them, in order, in ``units``."""
    dt = np.dtype([(f, "<f8") for f in fields])
    arr = np.array([tuple(float(v) for v in r) for r in rows], dtype=dt)
    ds = put(g, name, arr, ", ".join(units), description)
    for f, u in zip(fields, units):
        ds.attrs[f"{f}_units"] = u
    return ds


def _write_quadrature(g, basis):
    """The piecewise Gauss rule of ``basis`` (:class:`modal.structure.Quadrature`) and the modes at its nodes and
    at the point masses: enough to recompute M, K and the strip integrals without the modal code."""
    q = basis.quadrature
    put(g, "y", q.y, "m", "nodes, root to tip")
    put(g, "weights", q.weights, "m", "Gauss-Legendre weights for dy (they sum to the span)")
    put(g, "segment", np.asarray(q.segment, dtype=np.int64), "-", "segment (0-based, root first) of each node")
    put(g, "piece_start", np.asarray([sl.start for sl in q.pieces] + [q.y.size], dtype=np.int64), "-",
        "first node of each piece (a segment, split at mass stations), then the number of nodes")
    values = {}
    for d in (0, 1, 2):
        values[d] = basis.evaluate(q.y, d)
    for name, d in NODE_VALUES:
        put(g, name, values[d][0 if name.endswith("H") else 1], _NODE_UNITS[name],
            f"{name} of each mode at the nodes, (mode, node), per unit modal coordinate")
    yp = np.array([p.y for p in basis.beam.masses], dtype=float)
    Hp, Pp = basis.evaluate(yp) if yp.size else (np.zeros((basis.n, 0)), np.zeros((basis.n, 0)))
    put(g, "H_masses", Hp, "m", "H of each mode at each point mass, (mode, mass)")
    put(g, "Psi_masses", Pp, "rad", "Psi of each mode at each point mass, (mode, mass)")


def aero_sections(aero, n_segments: int):
    """``(sections, reference semichord [m])`` of a generalised aerodynamic model: one section per segment (the
    model's ``sections``, or its one ``section`` for every segment) and the semichord k is defined on (the
    model's ``reference_semi_chord``, else the root segment's)."""
    sections = getattr(aero, "sections", None)
    sections = tuple((aero.section,) * n_segments if sections is None else sections)
    if len(sections) != n_segments:
        raise ValueError(f"{len(sections)} aerodynamic sections for {n_segments} segments")
    ref = getattr(aero, "reference_semi_chord", None)
    return sections, float(sections[0].semi_chord if ref is None else ref)


def aerodynamic_model_of(aero) -> str:
    """``"dlm"`` for a doublet-lattice model (:class:`aero.dlm.GeneralisedDLM`, which has a panel ``grid``),
    else ``"strip"``."""
    return "dlm" if getattr(aero, "grid", None) is not None else "strip"


def flutter_pressures(basis, aero, k, vector) -> np.ndarray:
    """Box pressure coefficients ``cp = Q_half(k_r, M) w`` [-] (complex, one per box) of the motion ``vector`` in
    the modes of ``basis`` at the reduced frequency ``k = omega b_ref / V`` [-] on the grid of the doublet-lattice
    model ``aero``, with the normalwash ``w = Psi - i k_r (H - x_w Psi)`` at the 3/4-chord points and
    ``k_r = k / b_ref`` [1/m] (the conventions of :mod:`aero.dlm.generalised`). One AIC matrix (cached by
    :mod:`aero.dlm.aic`)."""
    from aero.dlm import half_wing_aic

    grid = aero.grid
    b = grid.boxes
    H, Psi = (np.asarray(a) for a in basis.evaluate(b["y"]))  # (n, boxes)
    q = np.asarray(vector, dtype=complex)
    k_r = float(k) / float(aero.reference_semi_chord)
    w = (Psi - 1j * k_r * (H - b["x_wash"][None, :] * Psi)).T @ q
    return half_wing_aic(grid, float(aero.mach), k_r) @ w


def segment_integrals(integrals, n_segments: int) -> np.ndarray:
    """The strip integrals as ``(S, 4, n, n)``: per-segment integrals as they are, or the ``(4, n, n)`` span
    integrals of a model without segments (then the wing must have one segment)."""
    a = np.asarray(integrals, dtype=float)
    if a.ndim == 3:
        if n_segments != 1:
            raise ValueError(f"span integrals (4, n, n) cannot be split over {n_segments} segments")
        a = a[None]
    if a.ndim != 4 or a.shape[:2] != (n_segments, 4):
        raise ValueError(f"strip integrals of shape {a.shape}, expected ({n_segments}, 4, n, n)")
    return a


# --------------------------------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class QuadratureRecord:
    """The stored piecewise Gauss rule and the modes at its nodes (format version 2; docs/hdf5.md).

    Attributes
    ----------
    y, weights : ndarray, (N,)
        Nodes [m] and weights for dy [m].
    segment : ndarray of int, (N,)
        Segment (0-based) of each node.
    piece_start : ndarray of int, (pieces + 1,)
        First node of each piece, then N.
    H, Psi, dH, dPsi, d2H, d2Psi : ndarray, (n, N)
        The modes and their first two y-derivatives at the nodes [m, rad, rad, rad/m, 1/m, rad/m^2].
    H_masses, Psi_masses : ndarray, (n, P)
        The modes at the point masses [m, rad].
    """

    y: np.ndarray
    weights: np.ndarray
    segment: np.ndarray
    piece_start: np.ndarray
    H: np.ndarray
    Psi: np.ndarray
    dH: np.ndarray
    dPsi: np.ndarray
    d2H: np.ndarray
    d2Psi: np.ndarray
    H_masses: np.ndarray
    Psi_masses: np.ndarray

    def rule(self, segments, masses, boundaries):
        """The stored rule as a :class:`modal.structure.Quadrature` with the section properties of ``segments``
        at its nodes and the point masses ``masses``; ``boundaries`` [m] the segment ends."""
        from modal.structure import Quadrature

        idx = np.asarray(self.segment)
        props = {k: _ro([getattr(segments[i], k) for i in idx]) for k in ("EI", "GJ", "m", "I_alpha", "x_alpha")}
        starts = [int(v) for v in self.piece_start]
        pieces = tuple(slice(a, b) for a, b in zip(starts[:-1], starts[1:]))
        return Quadrature(self.y, self.weights, idx, pieces=pieces, boundaries=_ro(boundaries),
                          masses=tuple(masses), **props)

    def evaluate(self, y, derivative: int = 0):
        """The stored ``(H, Psi)`` (or their ``derivative``-th y-derivatives) at ``y`` [m], which must be the
        nodes or (for ``derivative = 0``) the mass stations: the ``evaluate`` that
        :meth:`modal.structure.Quadrature.generalized_matrices` asks for, from the file alone."""
        y = np.asarray(y, dtype=float)
        if y.shape == self.y.shape and np.array_equal(y, self.y):
            return {0: (self.H, self.Psi), 1: (self.dH, self.dPsi), 2: (self.d2H, self.d2Psi)}[int(derivative)]
        if int(derivative) == 0 and y.size == self.H_masses.shape[1]:
            return self.H_masses, self.Psi_masses
        raise ValueError("the stored mode values are at the quadrature nodes and the mass stations only")


@dataclass(frozen=True)
class ModesRecord:
    """The stored modal basis (arrays as in the file; see docs/hdf5.md for shapes and units).

    Attributes
    ----------
    omega, y, H, Psi, slope, moment, shear, torque : ndarray
        [rad/s], [m], [m], [rad], [rad], [N m], [N], [N m].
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
    certificate_points, certificate_counts : ndarray
        [rad/s], [-].
    normalization : str
        ``"mass"`` or ``"tip"``.
    quadrature : QuadratureRecord or None
        The piecewise rule and the modes at its nodes (None in format version 1).
    coefficients, wavenumbers, direction : ndarray or None
        Stable-basis data of the uniform beam [-] (format version 1 only; None in version 2).
    """

    omega: np.ndarray
    y: np.ndarray
    H: np.ndarray
    Psi: np.ndarray
    slope: np.ndarray
    moment: np.ndarray
    shear: np.ndarray
    torque: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    bending_share: np.ndarray
    labels: tuple
    count_below: int
    certified_upper: float
    certificate_points: np.ndarray
    certificate_counts: np.ndarray
    normalization: str = "mass"
    quadrature: QuadratureRecord | None = None
    coefficients: np.ndarray | None = None
    wavenumbers: np.ndarray | None = None
    direction: np.ndarray | None = None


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
        The attributes of ``/structure``: EI, GJ, m, I_alpha, x_alpha, L [SI] in format version 1; ``model`` and
        ``span`` [m] in version 2 (use ``segments`` and ``masses``).
    modes : ModesRecord
        The modal basis.
    aerodynamics : Mapping or None
        Section values and ``k``, ``A``, ``Q``, ``integrals`` (None for the doublet-lattice model),
        ``aerodynamic_model`` (``"strip"`` or ``"dlm"``), ``mach`` [-] and ``dlm`` (a :class:`DLMRecord`, None
        for strip theory).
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
    model : str
        The class of the structure that was analysed: ``"CantileverBeam"`` or ``"SegmentedBeam"``.
    segments : tuple of modal.Segment
        The segments, root to tip (one for a version 1 file).
    masses : tuple of modal.PointMass
        The point masses (none in a version 1 file).
    boundaries : ndarray, (S + 1,)
        Segment ends [m], 0 to the span.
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
    model: str = "CantileverBeam"
    segments: tuple = ()
    masses: tuple = ()
    boundaries: np.ndarray | None = None

    @property
    def span(self) -> float:
        """Span [m]."""
        return float(self.boundaries[-1])

    def beam(self):
        """The stored structure, rebuilt: a :class:`modal.CantileverBeam` (format version 1, or a version 2 file
        written from one) or a :class:`modal.SegmentedBeam` of the stored segments and point masses."""
        import modal
        from modal.structure import PROPERTIES

        if self.model == "CantileverBeam":
            return modal.CantileverBeam(**{k: getattr(self.segments[0], k) for k in PROPERTIES})
        return modal.SegmentedBeam(self.segments, self.masses)

    def quadrature(self):
        """The stored piecewise Gauss rule as a :class:`modal.structure.Quadrature` (None for a version 1 file).

        With ``self.modes.quadrature.evaluate`` it recomputes the generalised matrices from the file alone:
        ``self.quadrature().generalized_matrices(self.modes.quadrature.evaluate)``.
        """
        q = self.modes.quadrature
        return None if q is None else q.rule(self.segments, self.masses, self.boundaries)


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


_KINDS = {"f": "float64", "c": "complex128", "i": "int64", "S": "UTF-8 string", "V": "records"}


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
        ok = ok and (kind == "V" or a.dtype.names is None)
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

    def records(self, g, name, dim, fields):
        """A table of float64 records with exactly ``fields``, shape ``(dim,)``; returns a plain float (rows,
        fields) array."""
        if name not in g:
            self.fail(f"dataset {g.name.rstrip('/')}/{name} is missing")
        ds = g[name]
        if not isinstance(ds, h5py.Dataset):
            self.fail(f"{ds.name} is a group, expected a dataset")
        names = ds.dtype.names
        if names != tuple(fields) or any(ds.dtype.fields[k][0].kind != "f" for k in names):
            self.fail(f"dataset {ds.name} has dtype {ds.dtype}, expected float64 records with the fields "
                      f"{', '.join(fields)}")
        a = self.array(g, name, (dim,), "V")
        out = np.array([[float(r[k]) for k in fields] for r in a]).reshape(-1, len(fields))
        if not np.all(np.isfinite(out)):
            self.fail(f"dataset {ds.name} holds a value that is not a finite number")
        return out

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


#: the aerodynamic models a file may name in /aerodynamics@aerodynamic_model (absent: "strip")
AERODYNAMIC_MODELS = ("strip", "dlm")


@dataclass(frozen=True)
class DLMRecord:
    """The stored doublet-lattice model, ``/aerodynamics/dlm`` (docs/hdf5.md).

    Attributes
    ----------
    chordwise, spanwise, boxes : int
        Boxes across the chord, strips along the half span, boxes on the half wing [-].
    spacing, symmetry : str
        ``"uniform"`` or ``"cosine"``; ``"symmetric"`` or ``"antisymmetric"``.
    mach : float
        Mach number [-].
    k_r : ndarray, (m,)
        panelaero's reduced frequencies ``omega / V`` [1/m] of the table.
    y_edges : ndarray, (spanwise + 1,)
        Strip edges [m].
    x_le, chord : ndarray, (spanwise,)
        Leading edge aft of the elastic axis and chord of each strip [m].
    corners : ndarray, (boxes, 4, 2)
        Box corners (x, y) [m].
    force_points, downwash_points : ndarray, (boxes, 2)
        1/4- and 3/4-chord points (x, y) [m].
    area : ndarray, (boxes,)
        Box areas [m^2].
    flutter_cp : ndarray or None, (boxes,), complex
        Box pressure coefficients of the flutter mode [-] (None without a flutter point).
    flutter_k : float or None
        The reduced frequency of ``flutter_cp`` [-].
    """

    chordwise: int
    spanwise: int
    boxes: int
    spacing: str
    symmetry: str
    mach: float
    k_r: np.ndarray
    y_edges: np.ndarray
    x_le: np.ndarray
    chord: np.ndarray
    corners: np.ndarray
    force_points: np.ndarray
    downwash_points: np.ndarray
    area: np.ndarray
    flutter_cp: np.ndarray | None = None
    flutter_k: float | None = None


def _read_dlm(rd, d) -> DLMRecord:
    from aero.dlm import SPACINGS, SYMMETRIES

    ints = {k: rd.attr(d, k, "i") for k in ("chordwise", "spanwise", "boxes")}
    if ints["boxes"] != ints["chordwise"] * ints["spanwise"] or min(ints.values()) < 1:
        rd.fail(f"attributes of {d.name} disagree: {ints['boxes']} boxes for {ints['chordwise']} x "
                f"{ints['spanwise']} panels")
    rd.dims.update(boxes=ints["boxes"], strips=ints["spanwise"])
    spacing, symmetry = rd.attr(d, "spacing", "S"), rd.attr(d, "symmetry", "S")
    if spacing not in SPACINGS or symmetry not in SYMMETRIES:
        rd.fail(f"{d.name}: spacing {spacing!r} / symmetry {symmetry!r}, expected one of {', '.join(SPACINGS)} / "
                f"{', '.join(SYMMETRIES)}")
    cp, k = None, None
    if "flutter_cp" in d:
        cp = rd.ro(d, "flutter_cp", ("boxes",), "c")
        k = rd.attr(d["flutter_cp"], "reduced_frequency")
    return DLMRecord(**ints, spacing=spacing, symmetry=symmetry, mach=rd.attr(d, "mach"),
                     k_r=rd.ro(d, "k_r", ("m",)), y_edges=rd.ro(d, "y_edges", (ints["spanwise"] + 1,)),
                     x_le=rd.ro(d, "x_le", ("strips",)), chord=rd.ro(d, "chord", ("strips",)),
                     corners=rd.ro(d, "corners", ("boxes", 4, 2)), force_points=rd.ro(d, "force_points", ("boxes", 2)),
                     downwash_points=rd.ro(d, "downwash_points", ("boxes", 2)), area=rd.ro(d, "area", ("boxes",)),
                     flutter_cp=cp, flutter_k=k)


#: the structure classes a version 2 file may name in /structure@model
MODELS = ("CantileverBeam", "SegmentedBeam")


def _read_structure(rd, sg, version):
    """``(attributes, model, segments, masses, boundaries)`` of ``/structure`` (both format versions)."""
    from modal import ModalError
    from modal.structure import MASS_PROPERTIES, PROPERTIES, PointMass, Segment

    def build(cls, values, where):
        try:
            return cls(**values)
        except ModalError as exc:
            rd.fail(f"{where}: {exc}")

    if version == 1:
        attrs = {k: rd.attr(sg, k) for k in PROPERTIES}
        seg = build(Segment, attrs, "/structure")
        return MappingProxyType(attrs), "CantileverBeam", (seg,), (), _ro([0.0, seg.L])
    model = rd.attr(sg, "model", "S")
    if model not in MODELS:
        rd.fail(f"attribute 'model' of /structure is {model!r}, expected one of {', '.join(MODELS)}")
    span = rd.attr(sg, "span")
    rows = rd.records(sg, "segments", "S", PROPERTIES)
    if rows.shape[0] == 0:
        rd.fail("dataset /structure/segments is empty; a wing has at least one segment")
    segments = tuple(build(Segment, dict(zip(PROPERTIES, r)), f"/structure/segments row {i}")
                     for i, r in enumerate(rows))
    masses = tuple(build(PointMass, dict(zip(MASS_PROPERTIES, r)), f"/structure/masses row {i}")
                   for i, r in enumerate(rd.records(sg, "masses", "P", MASS_PROPERTIES)))
    if model == "CantileverBeam" and (len(segments) != 1 or masses):
        rd.fail(f"/structure names the model CantileverBeam but holds {len(segments)} segments and "
                f"{len(masses)} point masses (a CantileverBeam is one segment without masses)")
    boundaries = rd.ro(sg, "boundaries", (len(segments) + 1,))
    ends = np.concatenate([[0.0], np.cumsum([s.L for s in segments])])
    if not (np.allclose(boundaries, ends, rtol=1e-12, atol=0.0) and math.isclose(span, ends[-1], rel_tol=1e-12)):
        rd.fail(f"/structure: the segment lengths add up to {float(ends[-1])!r} m, but the span is {span!r} m and "
                "the boundaries disagree")
    for i, p in enumerate(masses):
        if p.y > span * (1.0 + 1e-12):
            rd.fail(f"/structure/masses row {i}: station y = {p.y!r} m is beyond the span {span!r} m")
    return MappingProxyType({"model": model, "span": span}), model, segments, masses, boundaries


def _read_quadrature(rd, g):
    q = rd.group(g, "quadrature")
    y = rd.ro(q, "y", ("N",))
    out = dict(y=y, weights=rd.ro(q, "weights", ("N",)), segment=rd.ro(q, "segment", ("N",), "i"),
               piece_start=rd.ro(q, "piece_start", ("pieces+1",), "i"))
    for name, _ in NODE_VALUES:
        out[name] = rd.ro(q, name, ("n", "N"))
    out["H_masses"] = rd.ro(q, "H_masses", ("n", "P"))
    out["Psi_masses"] = rd.ro(q, "Psi_masses", ("n", "P"))
    seg, starts = out["segment"], out["piece_start"]
    S = rd.dims["S"]
    if seg.size and (seg.min() < 0 or seg.max() >= S):
        rd.fail(f"dataset {q.name}/segment holds a segment index outside 0..{S - 1}")
    if starts.size < 2 or starts[0] != 0 or starts[-1] != y.size or np.any(np.diff(starts) <= 0):
        rd.fail(f"dataset {q.name}/piece_start must rise strictly from 0 to the {y.size} nodes")
    return QuadratureRecord(**out)


def _load(f, path, version) -> Results:
    rd = _Reader(path)
    inp = rd.group(f, "input")
    struct, model, segments, masses, boundaries = _read_structure(rd, rd.group(f, "structure"), version)
    rd.dims.setdefault("S", len(segments))
    rd.dims.setdefault("P", len(masses))
    g = rd.group(f, "modes")
    omega = rd.ro(g, "omega", ("n",))
    if omega.size == 0:
        rd.fail("dataset /modes/omega is empty; a result holds at least one mode")
    y = rd.ro(g, "y", ("s",))
    shaped = {"H": ("n", "s"), "Psi": ("n", "s"), "slope": ("n", "s"), "moment": ("n", "s"), "shear": ("n", "s"),
              "torque": ("n", "s"), "generalized_mass": ("n", "n"), "generalized_stiffness": ("n", "n"),
              "bending_share": ("n",)}
    if version == 1:
        shaped.update(coefficients=("n", 6), wavenumbers=("n", 3), direction=("n", 3, 2))
    arrays = {k: rd.ro(g, k, shape) for k, shape in shaped.items()}
    rd.array(g, "labels", ("n",), "S")
    modes = ModesRecord(
        omega, y, **arrays,
        labels=_strings(g["labels"]), count_below=rd.attr(g, "count_below", "i"),
        certified_upper=rd.attr(g, "certified_upper"), certificate_points=rd.ro(g, "certificate_points", ("n",)),
        certificate_counts=rd.ro(g, "certificate_counts", ("n",), "i"),
        normalization=rd.attr(g, "normalization", "S"),
        quadrature=_read_quadrature(rd, g) if version >= 2 else None,
    )
    aero = None
    if "aerodynamics" in f:
        a = rd.group(f, "aerodynamics")
        b, ea = rd.attr(a, "semi_chord"), rd.attr(a, "elastic_axis")
        aero_model = rd.attr(a, "aerodynamic_model", "S") if "aerodynamic_model" in a.attrs else "strip"
        if aero_model not in AERODYNAMIC_MODELS:
            rd.fail(f"attribute 'aerodynamic_model' of /aerodynamics is {aero_model!r}, expected one of "
                    f"{', '.join(AERODYNAMIC_MODELS)}")
        mach = rd.attr(a, "mach") if "mach" in a.attrs else 0.0
        dlm = None
        if version >= 2 and aero_model == "dlm":
            sections = rd.records(a, "sections", "S", ("semi_chord", "elastic_axis"))
            integrals = None
            ref = rd.attr(a, "reference_semi_chord")
            dlm = _read_dlm(rd, rd.group(a, "dlm"))
        elif version >= 2:
            sections = rd.records(a, "sections", "S", ("semi_chord", "elastic_axis"))
            integrals = rd.ro(a, "integrals", ("S", 4, "n", "n"))
            ref = rd.attr(a, "reference_semi_chord")
        else:  # one uniform section; the span integrals are those of the one segment
            sections = np.array([[b, ea]])
            integrals = _ro(rd.array(a, "integrals", (4, "n", "n"))[None])
            ref = b
        aero = MappingProxyType({
            "semi_chord": b, "elastic_axis": ea, "reference_semi_chord": ref,
            "semi_chords": _ro(sections[:, 0]), "elastic_axes": _ro(sections[:, 1]),
            "density": rd.attr(a, "density"), "altitude": _opt(rd.attr(a, "altitude")),
            "k": rd.ro(a, "k", ("m",)), "A": rd.ro(a, "A", ("m", "n", "n"), "c"), "Q": rd.ro(a, "Q", ("m", "n", "n"), "c"),
            "integrals": integrals, "aerodynamic_model": aero_model, "mach": mach, "dlm": dlm,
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
                   modes, aero, flutter, MappingProxyType(methods), vdiv, sens, prov, model, segments, masses,
                   boundaries)
