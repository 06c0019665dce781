"""Benchmarks: competing methods timed side by side in one process and one run, reported as ratios.

Timings are the minimum over repeats of wall-clock time (``time.perf_counter``) after a warm-up call, so
compilation and first-touch costs are excluded. They are measurements of this machine at this moment; the
ratios are what carries over.
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np

__all__ = ["bench_frequency_equation", "format_frequency_equation", "bench_flutter", "format_flutter", "bench_sweep",
           "format_sweep", "bench_modes", "format_modes"]

#: Banerjee (1999) Table 1: c.p.u. seconds on a SUN Ultra-1 (Fortran), numerical determinant vs explicit.
PAPER_TABLE_1 = {500: (0.076, 0.018), 1000: (0.149, 0.035), 2500: (0.367, 0.086), 5000: (0.761, 0.177)}
_CHUNK = 65536


def _best_time(fn, min_total=0.2, max_repeats=50):
    fn()  # warm-up (compilation, caches)
    best = math.inf
    total = 0.0
    k = 0
    while k < 3 or (total < min_total and k < max_repeats):
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best = min(best, dt)
        total += dt
        k += 1
    return best


def _chunked(f, w):
    out = np.empty_like(w)
    for i in range(0, w.size, _CHUNK):
        out[i : i + _CHUNK] = f(w[i : i + _CHUNK])
    return out


def bench_frequency_equation(beam, sizes=(500, 1000, 2500, 5000, 1_000_000), omega_max=2000.0,
                             frequencies_beam=None, n_frequencies=10):
    """Time the frequency equation in its competing forms; returns a list of result rows (dicts).

    Methods: ``numeric`` (eq. 25: B built and its determinant taken by batched LU, numpy, in chunks of
    65536), ``explicit-numpy`` (eq. 29 on whole arrays with numpy temporaries, same chunks), ``explicit``
    (eq. 29 compiled, normalised; what the library uses). Also times ``natural_frequencies(n_frequencies)``
    for ``frequencies_beam`` (default ``beam``) warm.
    """
    from modal.determinant import _explicit_normalised, delta_terms, det_b
    from modal.roots import characteristic_roots

    py_delta = getattr(delta_terms, "py_func", delta_terms)

    def explicit_numpy(w):
        r = characteristic_roots(beam, w)
        k = r.kappa
        return py_delta(r.alpha, r.beta, r.gamma, k[0], k[1], k[2], np.cosh(r.alpha), np.sinh(r.alpha),
                        np.cos(r.beta), np.sin(r.beta), np.cos(r.gamma), np.sin(r.gamma))

    rows = []
    for n in sizes:
        w = np.linspace(omega_max / n, omega_max, n)
        t_num = _best_time(lambda: _chunked(lambda c: det_b(beam, c), w))
        t_np = _best_time(lambda: _chunked(explicit_numpy, w))
        t_exp = _best_time(lambda: _explicit_normalised(beam, w))
        paper = PAPER_TABLE_1.get(n)
        rows.append(dict(n=n, numeric=t_num, explicit_numpy=t_np, explicit=t_exp, paper=paper))
    fb = frequencies_beam or beam
    t_freq = _best_time(lambda: fb.natural_frequencies(n_frequencies), min_total=0.5)
    return dict(rows=rows, natural_frequencies=(n_frequencies, t_freq), machine=machine())


def machine() -> str:
    """A one-line description of the machine the benchmark ran on."""
    try:
        import numba

        nb = f"numba {numba.__version__}, {numba.get_num_threads()} threads"
    except ImportError:  # pragma: no cover
        nb = "no numba"
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}, {nb}"


def format_frequency_equation(result) -> str:
    """The benchmark as a plain-text table."""
    lines = [
        "Frequency equation: numeric |B| (eq. 25, batched numpy LU) vs explicit Delta (eq. 29)",
        f"machine: {result['machine']}",
        "",
        f"{'frequencies':>11} {'numeric [s]':>12} {'numpy-expl [s]':>14} {'explicit [s]':>12} "
        f"{'ns/freq':>8} {'numeric/expl':>12} {'paper num/expl':>15}",
    ]
    for r in result["rows"]:
        ratio = r["numeric"] / r["explicit"]
        paper = f"{r['paper'][0] / r['paper'][1]:.1f}x" if r["paper"] else "-"
        lines.append(
            f"{r['n']:>11} {r['numeric']:>12.3e} {r['explicit_numpy']:>14.3e} {r['explicit']:>12.3e} "
            f"{1e9 * r['explicit'] / r['n']:>8.1f} {ratio:>11.1f}x {paper:>15}"
        )
    n, t = result["natural_frequencies"]
    lines += [
        "",
        "numeric: B of eq. (25) assembled and its determinant by LU, numpy, chunks of 65536;",
        "numpy-expl: eq. (29) evaluated on whole arrays (numpy temporaries, memory-bound);",
        "explicit: eq. (29) compiled with numba, normalised (cosh, k's, root powers scaled out), what the library uses.",
        "paper: Banerjee (1999) Table 1, Fortran on a SUN Ultra-1 (c.p.u. seconds).",
        f"first {n} certified natural frequencies (roots + Wittrick-Williams certificate), warm: {1e3 * t:.3f} ms",
    ]
    return "\n".join(lines)


def bench_flutter(beam, section, modes: int = 6, speeds: int = 200, speed_min: float = 20.0, speed_max: float = 300.0):
    """Time the CasADi flutter point, a p-k sweep over ``speeds`` speeds, and the whole chain.

    The chain is the analysis chain of every command (:func:`aero.analysis.analyse` without the V-g diagram):
    exact modes (certified) -> span integrals -> divergence -> stability check at ``speed_min`` -> k-method
    seed -> direct flutter point. The direct point is timed warm (solver built, seed given), as a user
    iterating on a design would run it.
    """
    from aero.analysis import analyse
    from aero.flutter import FlutterModel, k_sweep, pk_sweep
    from aero.flutter.direct import direct_flutter

    model = FlutterModel.from_basis(beam.modes(modes), section)
    seed = k_sweep(model, speed_min, speed_max, points=100, refine=False)
    direct = direct_flutter(model, seed)
    t_direct = _best_time(lambda: direct_flutter(model, seed), min_total=0.5)
    sweep_speeds = np.linspace(speed_min, speed_max, speeds)
    t0 = time.perf_counter()
    pk = pk_sweep(model, sweep_speeds)
    t_pk = time.perf_counter() - t0  # one run: seconds long

    def chain():
        return analyse(beam, section, modes=modes, method="casadi", speed_min=speed_min, speed_max=speed_max,
                       curves=False).result

    t_chain = _best_time(chain, min_total=0.5)
    t_seed = _best_time(lambda: k_sweep(model, speed_min, speed_max, points=100, refine=False), min_total=0.3)
    t_modes = _best_time(lambda: beam.modes(modes), min_total=0.3)
    return dict(modes=modes, speeds=speeds, direct=t_direct, pk=t_pk, chain=t_chain, seed=t_seed,
                modes_time=t_modes, v_direct=direct.speed, v_pk=pk.speed, w_direct=direct.frequency,
                w_pk=pk.frequency, machine=machine())


def format_flutter(r) -> str:
    """The flutter benchmark as plain text."""
    agree = abs(r["v_direct"] / r["v_pk"] - 1) if r["v_pk"] else float("nan")
    return "\n".join([
        f"Flutter, Goland wing, {r['modes']} exact modes, Theodorsen strip theory",
        f"machine: {r['machine']}",
        "",
        f"{'step':<58} {'time':>12}",
        f"{'CasADi direct flutter point (warm: Newton from the seed)':<58} {1e3 * r['direct']:>9.3f} ms",
        f"{'p-k sweep, ' + str(r['speeds']) + ' speeds, crossing refined':<58} {1e3 * r['pk']:>9.1f} ms",
        f"{'whole chain (analyse): modes, integrals, divergence, k-seed, direct':<58} {1e3 * r['chain']:>9.3f} ms",
        f"{'  of which certified exact modes':<58} {1e3 * r['modes_time']:>9.3f} ms",
        f"{'  of which k-method seed (100 reduced frequencies)':<58} {1e3 * r['seed']:>9.3f} ms",
        "",
        f"p-k sweep / direct point: {r['pk'] / r['direct']:.0f}x;  p-k sweep / whole chain: {r['pk'] / r['chain']:.0f}x",
        f"same answer: direct {r['v_direct']:.9f} m/s at {r['w_direct']:.9f} rad/s, p-k {r['v_pk']:.9f} m/s "
        f"(relative difference {agree:.1e})",
    ])


def bench_sweep(cases: int = 1000, workers: int | None = None, directory=None):
    """Cases per second of a Goland 6-mode Monte Carlo flutter sweep: in this process, local processes, Dask.

    Each executor runs the same ``cases`` cases (GJ normal, x_alpha uniform, seed 7) from a cold start of its
    workers (process start-up and the first-call compilation of the CasADi solver are included, as a user
    sees them); the result files are compared byte for byte.
    """
    import os
    import tempfile
    from pathlib import Path

    from .errors import PipelineError
    from .store import file_sha256
    from .study import DATA_DIR, load_study
    from .sweep import run_sweep

    workers = workers or os.cpu_count() or 1
    d = Path(directory or tempfile.mkdtemp(prefix="aeromodal-bench-"))
    study_path = d / "sweep.toml"
    study_path.write_text(
        f'include = "{DATA_DIR / "goland_1945.toml"}"\n[flutter]\nmodes = 6\n[sweep]\nkind = "random"\n'
        f"samples = {cases}\nseed = 7\n[sweep.parameters]\n"
        'GJ = { distribution = "normal", mean = 9.876e5, std = 4.0e4 }\n'
        'x_alpha = { distribution = "uniform", low = 0.15, high = 0.22 }\n', encoding="utf-8")
    study = load_study(study_path)
    rows = []
    for label, kw in (("this process", dict(workers=1)), (f"local, {workers} processes", dict(workers=workers)),
                      (f"Dask LocalCluster, {workers} workers", dict(workers=workers, dask_local=True))):
        out = d / f"{len(rows)}.h5"
        t0 = time.perf_counter()
        try:
            run_sweep(study, out, force=True, progress=False, chunk=16, **kw)
        except (ImportError, OSError, PipelineError) as exc:  # a missing or failing Dask is reported, not fatal
            rows.append((label, None, f"unavailable: {exc}"))
            continue
        rows.append((label, cases / (time.perf_counter() - t0), file_sha256(out)))
    return dict(cases=cases, rows=rows, machine=machine())


def format_sweep(r) -> str:
    """The sweep benchmark as plain text."""
    lines = [f"Sweep throughput: Goland wing, 6 exact modes, CasADi flutter point, {r['cases']} Monte Carlo cases",
             f"machine: {r['machine']}", "", f"{'executor':<36} {'cases/s':>10}  result file sha256"]
    base = next((x[1] for x in r["rows"] if x[1]), None)
    for label, rate, sha in r["rows"]:
        rs = f"{rate:10.1f}" if rate else f"{'-':>10}"
        lines.append(f"{label:<36} {rs}  {sha[:16] if rate else sha}")
    shas = {x[2] for x in r["rows"] if x[1]}
    lines.append("")
    lines.append("identical result files: " + ("yes" if len(shas) == 1 else f"NO ({len(shas)} different)"))
    if base:
        lines.append("ratios to this process: " + ", ".join(f"{x[0]} {x[1] / base:.2f}x" for x in r["rows"] if x[1]))
    return "\n".join(lines)


def bench_modes(beam, counts=None):
    """Time ``natural_frequencies(n)`` and ``modes(n)`` of ``beam`` for each n of ``counts``, in one process.

    Each timing is the best of three after a warm-up call (:func:`_best_time` without a time budget), so that
    the ratios to the first count compare like with like on a shared machine.

    Parameters
    ----------
    beam : modal.CantileverBeam
        The beam [SI properties].
    counts : sequence of int, optional
        Numbers of modes [-], each 1..MAX_MODES; default 10, 100 and :data:`modal.MAX_MODES`.

    Returns
    -------
    dict
        ``rows``: one dict per count with ``n`` [-], ``frequencies`` and ``modes`` [s]; ``machine``.
    """
    import modal

    counts = tuple(counts) if counts else (10, 100, modal.MAX_MODES)
    rows = []
    for n in counts:
        t_freq = _best_time(lambda: beam.natural_frequencies(n), min_total=0.0)
        t_modes = _best_time(lambda: beam.modes(n), min_total=0.0)
        rows.append(dict(n=n, frequencies=t_freq, modes=t_modes))
    return dict(rows=rows, machine=machine())


def format_modes(r) -> str:
    """The modes benchmark as plain text: times [s] and ratios to the first count."""
    rows = r["rows"]
    base = rows[0]
    lines = [f"certified frequencies and exact modes of the Goland wing, best of 3 ({r['machine']})",
             f"{'n':>6} {'frequencies [s]':>16} {'modes [s]':>11} {'frequencies / n=' + str(base['n']):>20} "
             f"{'modes / n=' + str(base['n']):>14}"]
    for row in rows:
        lines.append(f"{row['n']:>6} {row['frequencies']:>16.4f} {row['modes']:>11.4f} "
                     f"{row['frequencies'] / base['frequencies']:>19.1f}x {row['modes'] / base['modes']:>13.1f}x")
    return "\n".join(lines)
