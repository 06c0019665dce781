"""The on-disk AIC cache (aero.dlm.aic) never changes a number.

Every damaged file (another matrix's file, scaled or perturbed data, NaN, random bytes, a torn file) is rejected
with one WARNING naming it, the matrix is built again, equal bit for bit to the one built with the cache off, and
the file is replaced by a good one. A cache directory that cannot be written gives one WARNING per process. The
reference of every comparison is the matrix (or the flutter speed) computed with ``AEROMODAL_CACHE_DIR=off``:
the cache is an optimisation, so it must give exactly what no cache gives.
"""

import hashlib
import json
import logging
import subprocess
import sys

import numpy as np
import pytest

from aero import dlm
from aero.dlm import PanelGrid, aic

MACH = 0.3
KS = (0.0, 0.25, 1.5)  # k_r [1/m]: the steady matrix and two unsteady ones
# 2 x 4 panels on a unit-chord rectangle of aspect ratio 4: 8 boxes, a few milliseconds a matrix
GRID = PanelGrid(np.linspace(0.0, 2.0, 5), np.zeros(4), np.ones(4), chordwise=2)
DATA = 16 * GRID.n**2  # bytes of one matrix's data: n^2 complex128 numbers, the tail of every cache file


@pytest.fixture(scope="module")
def reference():
    """The matrices of KS built with the on-disk cache off."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(dlm.CACHE_ENV, "off")
        dlm.clear_cache()
        qs = [np.array(dlm.half_wing_aic(GRID, MACH, k)) for k in KS]
        dlm.clear_cache()
    return qs


@pytest.fixture
def cache(tmp_path, monkeypatch, caplog):
    """A fresh on-disk cache filled with the matrices of KS: ``{k: its file}``. No warning is remembered from
    another test, and the records of aero.dlm.aic are captured from DEBUG up."""
    monkeypatch.setenv(dlm.CACHE_ENV, str(tmp_path / "cache"))
    monkeypatch.setattr(aic, "_unwritable", set(), raising=False)
    caplog.set_level(logging.DEBUG, logger=aic.log.name)
    directory = tmp_path / "cache" / "aic"
    files = {}
    dlm.clear_cache()
    for k in KS:
        before = set(directory.iterdir()) if directory.is_dir() else set()
        dlm.half_wing_aic(GRID, MACH, k)
        (files[k],) = set(directory.iterdir()) - before
    dlm.clear_cache()
    caplog.clear()
    yield files
    dlm.clear_cache()


def _records(caplog):
    return [r for r in caplog.records if r.name == aic.log.name]


def _damage_data(path, change):
    """Replace the matrix data (the file's last DATA bytes) by ``change`` of them, in place: the size is kept."""
    raw = path.read_bytes()
    q = np.frombuffer(raw[-DATA:], dtype="<c16").copy()
    path.write_bytes(raw[:-DATA] + np.ascontiguousarray(change(q), dtype="<c16").tobytes())


def _swap(files):
    a, b = files[KS[1]].read_bytes(), files[KS[2]].read_bytes()
    files[KS[1]].write_bytes(b)
    files[KS[2]].write_bytes(a)
    return [KS[1], KS[2]]


def _scale(files):
    _damage_data(files[KS[1]], lambda q: 1.5 * q)
    return [KS[1]]


def _perturb(files):
    def change(q):
        i = int(np.argmax(np.abs(q)))
        q[i] *= 1.0 + 1e-3
        return q

    _damage_data(files[KS[2]], change)
    return [KS[2]]


def _nan(files):
    _damage_data(files[KS[1]], lambda q: np.full_like(q, np.nan))
    return [KS[1]]


def _random_bytes(files):
    path = files[KS[0]]
    path.write_bytes(np.random.default_rng(0).bytes(path.stat().st_size))
    return [KS[0]]


def _truncate(files):
    path = files[KS[2]]
    path.write_bytes(path.read_bytes()[:-DATA // 2])
    return [KS[2]]


def _extend(files):
    path = files[KS[1]]
    path.write_bytes(path.read_bytes() + b"\0" * 16)
    return [KS[1]]


DAMAGE = {"swapped": _swap, "scaled by 1.5": _scale, "one entry changed by 1e-3": _perturb, "NaN": _nan,
          "random bytes": _random_bytes, "truncated": _truncate, "extended": _extend}


@pytest.mark.parametrize("damage", list(DAMAGE), ids=list(DAMAGE))
def test_a_damaged_file_is_rejected_with_one_warning_rebuilt_exactly_and_replaced(damage, cache, reference, caplog):
    damaged = DAMAGE[damage](cache)
    got = [dlm.half_wing_aic(GRID, MACH, k) for k in KS]
    for q, ref in zip(got, reference):
        assert q.dtype == ref.dtype and np.array_equal(q, ref)  # bit for bit the matrix of the cache off
    warnings = _records(caplog)
    assert [r.levelno for r in warnings] == [logging.WARNING] * len(damaged)  # one line per bad file, nothing else
    assert {str(cache[k]) for k in damaged} == {str(r.args[0]) for r in warnings}
    assert all(str(r.args[0]) in r.getMessage() and "not used" in r.getMessage() for r in warnings)
    info = dlm.cache_info()
    assert (info["rejected"], info["built"], info["loaded"]) == (len(damaged), len(damaged), len(KS) - len(damaged))
    # the bad files were replaced by good ones: another process reads all of them, silently
    dlm.clear_cache()
    caplog.clear()
    again = [dlm.half_wing_aic(GRID, MACH, k) for k in KS]
    assert all(np.array_equal(q, ref) for q, ref in zip(again, reference))
    assert not _records(caplog)
    info = dlm.cache_info()
    assert (info["rejected"], info["built"], info["loaded"]) == (0, 0, len(KS))


def test_a_file_holds_its_key_and_the_sha256_of_its_data(cache, reference):
    # the layout of aero.dlm.aic's module docstring: one JSON header line, then the 16 n^2 bytes of data
    for k, ref in zip(KS, reference):
        header, data = cache[k].read_bytes().split(b"\n", 1)
        header = json.loads(header)
        assert header["format"] == aic.DISK_FORMAT and header["grid"] == GRID.digest
        assert header["mach"] == repr(MACH) and header["k_r"] == repr(k)
        assert header["shape"] == [GRID.n, GRID.n] and header["dtype"] == "<c16"
        assert header["sha256"] == hashlib.sha256(data).hexdigest()
        assert np.array_equal(np.frombuffer(data, "<c16").reshape(GRID.n, GRID.n), ref)


def test_files_of_the_older_format_are_never_read(cache, reference, caplog):
    """The format-1 cache (one .npy per matrix, named by the SHA-256 of its key under the tag
    "aeromodal half-wing AIC 1") is not damage: its files are absent to this cache, built again silently."""
    for path in cache.values():
        path.unlink()
    kernel = aic._kernel_version()
    for k, ref in zip(KS, reference):
        text = "\n".join(["aeromodal half-wing AIC 1", kernel, GRID.digest, repr(MACH), repr(k)])
        np.save(cache[k].parent / (hashlib.sha256(text.encode()).hexdigest() + ".npy"), 1.5 * ref)
    got = [dlm.half_wing_aic(GRID, MACH, k) for k in KS]
    assert all(np.array_equal(q, ref) for q, ref in zip(got, reference))
    assert dlm.cache_info()["built"] == len(KS) and dlm.cache_info()["rejected"] == 0
    assert not [r for r in _records(caplog) if r.levelno >= logging.WARNING]


def test_an_unwritable_cache_warns_once_per_process_and_changes_no_number(tmp_path, monkeypatch, caplog):
    # a path below a regular file: mkdir fails even for root (a chmod would not stop root)
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setattr(aic, "_unwritable", set(), raising=False)
    caplog.set_level(logging.DEBUG, logger=aic.log.name)
    ks = np.linspace(0.0, 2.0, 12)
    monkeypatch.setenv(dlm.CACHE_ENV, "off")
    dlm.clear_cache()
    off = [np.array(dlm.half_wing_aic(GRID, MACH, k)) for k in ks]
    monkeypatch.setenv(dlm.CACHE_ENV, str(blocker / "cache"))
    got = []
    for _ in range(2):  # a second analysis in the same process (a sweep's cases) says nothing more
        dlm.clear_cache()
        got += [dlm.half_wing_aic(GRID, MACH, k) for k in ks]
    assert all(np.array_equal(q, ref) for q, ref in zip(got, off + off))
    assert dlm.cache_info()["built"] == len(ks)
    records = _records(caplog)
    assert len(records) == 1 and records[0].levelno == logging.WARNING
    message = records[0].getMessage()
    assert str(blocker / "cache" / "aic") in message and "NotADirectoryError" in message  # where and why
    assert f"set {dlm.CACHE_ENV} to a writable directory, or to off" in message  # the remedy
    dlm.clear_cache()


# ----------------------------------------------------------------------------------------- end to end
# the Goland wing with a tip store (data/goland_tip_store.toml) at M = 0.3, 4 modes, on 4 x 8 panels (a second of
# AICs) after the include line
STUDY = """[aerodynamics]
model = "dlm"
mach = 0.3
[aerodynamics.panels]
chordwise = 4
spanwise = 8
[flutter]
modes = 4
"""


def test_flutter_on_a_damaged_cache_gives_the_speed_of_no_cache(tmp_path, monkeypatch, capsys):
    from pipelines.cli import main
    from pipelines.study import DATA_DIR

    study = tmp_path / "wing.toml"
    study.write_text(f'include = "{DATA_DIR / "goland_tip_store.toml"}"\n' + STUDY)
    monkeypatch.setenv(dlm.CACHE_ENV, "off")
    dlm.clear_cache()
    assert main(["flutter", str(study), "--json"]) == 0
    off = json.loads(capsys.readouterr().out)["flutter_speed"]
    monkeypatch.setenv(dlm.CACHE_ENV, str(tmp_path / "cache"))
    dlm.clear_cache()
    assert main(["flutter", str(study), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["flutter_speed"] == off
    dlm.clear_cache()
    files = sorted((tmp_path / "cache" / "aic").iterdir())
    assert len(files) > 4 and not [f for f in files if f.suffix == ".tmp"]
    a, b = files[1].read_bytes(), files[2].read_bytes()  # two matrices swapped ...
    files[1].write_bytes(b)
    files[2].write_bytes(a)
    n = 4 * 8
    for path, change in ((files[3], 1.5), (files[4], np.nan)):  # ... one scaled, one NaN, in place
        raw = path.read_bytes()
        path.write_bytes(raw[:-16 * n * n] + (change * np.frombuffer(raw[-16 * n * n:], "<c16")).tobytes())
    r = subprocess.run([sys.executable, "-m", "pipelines", "flutter", str(study), "--json"], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["flutter_speed"] == off
    warnings = [line for line in r.stderr.splitlines() if "WARNING" in line and "AIC disk cache file" in line]
    assert len(warnings) == 4 and all(any(str(f) in w for w in warnings) for f in files[1:5])
