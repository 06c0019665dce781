"""The bundled studies and reference data sets (``aeromodal studies``): list them, copy one out as a start.

They are the TOML files of the package ``pipelines.data`` (:data:`pipelines.study.DATA_DIR`; ``data/`` of the
source tree): the studies in ``studies/`` (complete runs, e.g. ``goland``, which ``make run`` runs) and the data
sets beside them (wings with their provenance, e.g. ``goland_1945``), which any study can ``include`` by file
name from anywhere. A copied-out study therefore runs as it is, in any directory.
"""

from __future__ import annotations

import difflib
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ._io import atomic_path, check_target
from .errors import OutputError, StudyError
from .study import DATA_DIR

__all__ = ["Entry", "entries", "find", "copy_out", "listing"]


@dataclass(frozen=True)
class Entry:
    """One bundled file.

    Attributes
    ----------
    name : str
        The name ``aeromodal studies NAME`` takes: the file's stem (``goland``, ``goland_1945``).
    kind : str
        ``"study"`` (in ``studies/``) or ``"data set"`` (a wing that studies include).
    path : Path
        The bundled file [path].
    description : str
        Its ``[study] description``.
    """

    name: str
    kind: str
    path: Path
    description: str


def _description(path: Path) -> str:
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    return str(doc.get("study", {}).get("description", ""))


def entries(root: Path | None = None) -> tuple[Entry, ...]:
    """Every bundled study, then every data set, each sorted by name.

    Parameters
    ----------
    root : Path, optional
        The data directory [path]; default :data:`pipelines.study.DATA_DIR`.
    """
    root = DATA_DIR if root is None else Path(root)
    out = [Entry(p.stem, "study", p, _description(p)) for p in sorted((root / "studies").glob("*.toml"))]
    out += [Entry(p.stem, "data set", p, _description(p)) for p in sorted(root.glob("*.toml"))]
    return tuple(out)


def find(name: str, root: Path | None = None) -> Entry:
    """The bundled entry called ``name``.

    Parameters
    ----------
    name : str
        A name of :func:`entries` (a file name with ``.toml`` is accepted too).
    root : Path, optional
        The data directory [path]; default :data:`pipelines.study.DATA_DIR`.

    Raises :class:`~pipelines.errors.StudyError` naming the closest bundled name when there is none.
    """
    known = entries(root)
    key = name[:-5] if name.endswith(".toml") else name
    for e in known:
        if e.name == key:
            return e
    names = [e.name for e in known]
    close = difflib.get_close_matches(key, names, n=1, cutoff=0.5)
    hint = f"did you mean {close[0]!r}?" if close else f"bundled: {', '.join(names)}"
    raise StudyError(f"{name!r} is not a bundled study or data set; {hint} ('aeromodal studies' lists them)")


def copy_out(name: str, target, force: bool = False, root: Path | None = None) -> Path:
    """Copy the bundled file ``name`` to ``target``, atomically (temporary file, then rename).

    Parameters
    ----------
    name : str
        A name of :func:`entries`.
    target : path-like
        The file to write [path].
    force : bool
        Whether an existing ``target`` may be replaced (never the bundled file itself).
    root : Path, optional
        The data directory [path]; default :data:`pipelines.study.DATA_DIR`.

    Returns
    -------
    Path
        ``target``.
    """
    entry = find(name, root)
    target = Path(target)
    if target.exists() and os.path.samefile(target, entry.path):
        raise OutputError(f"cannot write {str(target)!r}: it is the bundled {entry.kind} {entry.name!r} itself; "
                          f"choose another file")
    check_target(target, force)
    data = entry.path.read_bytes()
    with atomic_path(target, force=force) as tmp:
        tmp.write_bytes(data)
    return target


def listing(root: Path | None = None) -> str:
    """The table ``aeromodal studies`` prints: name, kind and description of every bundled file.

    Parameters
    ----------
    root : Path, optional
        The data directory [path]; default :data:`pipelines.study.DATA_DIR`.
    """
    known = entries(root)
    width = max((len(e.name) for e in known), default=4)
    lines = ["bundled studies and data sets (copy one out: aeromodal studies NAME -o FILE; "
             "a study includes a data set by its file name, e.g. include = \"goland_1945.toml\"):"]
    lines += [f"  {e.name:<{width}}  {e.kind:<8}  {e.description}" for e in known]
    return "\n".join(lines)
