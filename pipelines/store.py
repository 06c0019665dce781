"""The HDF5 result file: one self-describing file per study run, written atomically and byte-reproducibly.

Layout (every dataset has a ``units`` attribute; the full table with shapes and dtypes is docs/hdf5.md)::

    /                 attrs: format = "aeromodal-results", format_version, aeromodal_version, study_name
    /input            study [text, verbatim], includes [text, one per included file], attrs: sha256, file names
    /structure        attrs: model (CantileverBeam | SegmentedBeam), span [m]; segments (S,) table EI, GJ, m,
                      I_alpha, x_alpha, L; masses (P,) table y, mass, x, I_alpha; boundaries (S + 1,)
                      (version 1: attrs EI, GJ, m, I_alpha, x_alpha, L of the one uniform beam)
    /modes            omega, y, H, Psi, slope, moment, shear, torque, generalized_mass, generalized_stiffness,
                      bending_share, labels; attrs: count_below, certified_upper, elements, quadrature_order,
                      normalization (version 1 also: coefficients, wavenumbers, direction)
    /modes/quadrature the piecewise Gauss rule (y, weights, segment, piece_start) and the modes at its nodes
                      and at the point masses (H, Psi and their first two y-derivatives)
    /aerodynamics     k, A, Q (complex), integrals (S, 4, n, n), sections (S,) table semi_chord, elastic_axis;
                      attrs: semi_chord, elastic_axis (the reference: the root segment's), reference_semi_chord,
                      density, altitude (version 1: integrals (4, n, n), no sections)
    /flutter          attrs: method (the requested one), divergence_speed
    /flutter/<method> speed, frequency, reduced_frequency, branch, vector (complex), participation; attrs:
                      flutters, message, speed_max, residual; curves/ (speed, damping, frequency,
                      reduced_frequency, mac, low_mac) where the method has a sweep
    /sensitivities    parameters, values, units, flutter_speed, flutter_frequency
    /provenance       attrs: package versions, python, platform, git commit (when available)

Determinism: no timestamps (HDF5 object time tracking is off for every group and dataset), fixed creation
order, plain types only (float64, int64, bool, fixed-length UTF-8 strings, complex as the h5py compound
``{r, i}``); no pickles or object arrays; every group a writer holds is closed at a fixed point of the write
(:class:`Opened`), never whenever Python's cyclic garbage collector frees it. The file is written to a temporary
name beside the target and renamed when complete (:func:`pipelines._io.atomic_path`).

HDF5 builds the file in memory (:func:`hdf5_image`, the core driver without a backing store); only the complete
image is written to disk, by plain Python I/O. So a full disk is one ``OSError`` of that write (which
:func:`~pipelines._io.atomic_path` reports in one line), never an HDF5 object whose writes failed: such objects
print tracebacks when they are released and can crash the interpreter at exit.
"""

from __future__ import annotations

import hashlib
from contextlib import ExitStack, contextmanager
from pathlib import Path

import h5py
import numpy as np

from ._io import atomic_path

__all__ = ["FORMAT", "FORMAT_VERSION", "write_results", "file_sha256", "new_group", "hdf5_image", "Opened"]

FORMAT = "aeromodal-results"
#: version 2 (issue 10): the structure as segments and point masses, the piecewise quadrature, per-segment
#: aerodynamic sections; version 1 files (one uniform beam) are still read
FORMAT_VERSION = 2


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@contextmanager
def hdf5_image(path):
    """Yield a new, empty HDF5 file (``h5py.File``) held in memory; when the block ends, write it to ``path``.

    Parameters
    ----------
    path : path-like
        The file to write [path], normally an :func:`~pipelines._io.atomic_path` temporary.

    The bytes are those the same calls would write to a file on disk (libver v108, no creation order tracking).
    HDF5 itself never touches the disk, so a failed write (disk full, ...) is an ``OSError`` of a plain Python
    write; an exception in the block writes nothing.
    """
    f = h5py.File(Path(path).name, "w", driver="core", backing_store=False, libver=("v108", "v108"),
                  track_order=False)
    try:
        yield f
        f.flush()
        image = f.id.get_file_image()
    finally:
        f.close()
    with open(path, "wb") as fh:
        fh.write(image)


class Opened(ExitStack):
    """The h5py groups and datasets a writer opens, closed when its block ends (last opened first), whatever
    happens: ``with Opened() as opened: g = opened(new_group(f, "input"))``.

    An h5py object is otherwise closed when Python frees it. One that a reference cycle reaches (a frame kept
    alive by an exception's traceback, e.g. of an import, keeps every frame under it and their locals and closure
    cells) is freed only when the cyclic garbage collector runs, which depends on the process's allocation
    history; HDF5 allocates file space as objects close, so the file's bytes would depend on the collector.
    Closing each object here, at a fixed point of the write, makes them depend on the inputs alone.
    """

    def __call__(self, obj):
        """Register the h5py group or dataset ``obj`` to be closed with the others; returns ``obj``."""
        ident = obj.id
        self.callback(_close_id, ident)
        return obj


def _close_id(ident) -> None:
    if ident.valid:  # the file may have been closed already (File.close closes every object of the file)
        ident.close()


def new_group(parent, name: str):
    """A group without time tracking (so the file's bytes do not depend on when it was written)."""
    gcpl = h5py.h5p.create(h5py.h5p.GROUP_CREATE)
    gcpl.set_obj_track_times(False)
    return h5py.Group(h5py.h5g.create(parent.id, name.encode(), gcpl=gcpl))


def _text(value: str) -> np.ndarray:
    data = value.encode("utf-8")
    return np.array(data, dtype=h5py.string_dtype("utf-8", len(data) or 1))


def put(group, name: str, data, units: str, description: str | None = None):
    """Write one dataset with its ``units`` (and optional ``description``) attribute, no time stamps."""
    if isinstance(data, str):
        arr = _text(data)
    elif isinstance(data, (list, tuple)) and data and all(isinstance(v, str) for v in data):
        enc = [v.encode("utf-8") for v in data]
        arr = np.array(enc, dtype=h5py.string_dtype("utf-8", max(len(e) for e in enc) or 1))
    else:
        arr = np.asarray(data)
        if arr.dtype == object:
            raise TypeError(f"refusing to store an object array as {name!r}")
    ds = group.create_dataset(name, data=arr, track_times=False)
    ds.attrs["units"] = units
    if description:
        ds.attrs["description"] = description
    return ds


def _attrs(obj, **values):
    for k, v in values.items():
        obj.attrs[k] = "" if v is None else v


def write_results(path, record, force: bool = False, _fail_after: str | None = None, atomic: bool = True) -> str:
    """Write ``record`` (a :class:`pipelines.results.RunRecord`) to ``path`` atomically; returns its SHA-256.

    With ``atomic=False`` the file is written straight to ``path``: for a caller that writes into a temporary of
    its own (``aeromodal run`` keeps the result a temporary until its figures are complete), so that no second,
    nested temporary is made. ``_fail_after`` (tests only) raises after the named group is written, to check
    that a failed write leaves no partial file under the final name.
    """
    if not atomic:
        _write_image(path, record, _fail_after)
        return file_sha256(path)
    with atomic_path(path, force=force) as tmp:
        _write_image(tmp, record, _fail_after)
        digest = file_sha256(tmp)
    return digest


def _write_image(path, record, fail_after):
    with hdf5_image(path) as f:
        _attrs(f, format=FORMAT, format_version=FORMAT_VERSION, aeromodal_version=record.version,
               study_name=record.study_name)
        for name, writer in record.writers():
            with Opened() as opened:
                writer(opened(new_group(f, name)))
            if fail_after == name:
                raise RuntimeError(f"injected failure after writing /{name}")


def is_results_file(path) -> bool:
    """True if ``path`` is an HDF5 file in this format (any version)."""
    try:
        with h5py.File(Path(path), "r") as f:
            return f.attrs.get("format") == FORMAT
    except (OSError, ValueError):
        return False
