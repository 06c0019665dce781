"""The aeromodal command line: exit codes, JSON, table, plot (pipelines.cli)."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pipelines.cli import main
from pipelines.study import DATA_DIR

PAPER = str(DATA_DIR / "goland_banerjee1999.toml")


def test_modes_json(capsys):
    assert main(["modes", PAPER, "-n", "4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"omega", "count_below", "generalized_mass", "generalized_stiffness"}
    # Banerjee (1999) section 3: 49.6 and 97.0 rad/s (3 digits printed)
    np.testing.assert_allclose(out["omega"][:2], [49.6, 97.0], rtol=1e-3)
    assert out["count_below"] == 4
    np.testing.assert_allclose(out["generalized_mass"], np.eye(4), atol=1e-12)
    np.testing.assert_allclose(np.diag(out["generalized_stiffness"]), np.square(out["omega"]), rtol=1e-10)


def test_modes_table_and_plot(capsys, tmp_path):
    png = tmp_path / "modes.png"
    assert main(["modes", PAPER, "-n", "3", "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "1st bending" in text and "1st torsion" in text
    assert "rad/s" in text and "Hz" in text and "certified" in text
    assert png.stat().st_size > 10_000
    assert not list(tmp_path.glob(".*part"))  # no temporary left behind


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["modes", "missing.toml"], "not found"),
        (["modes", PAPER, "-n", "0"], "-n must be >= 1"),
    ],
)
def test_errors_exit_2_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_bad_study_exit_2(tmp_path, capsys):
    p = tmp_path / "w.toml"
    p.write_text("[structure]\nEI = 1.0\nGJ = 1.0\nm = 1.0\nI_alpha = 1.0\nx_alpha = 2.0\nL = 1.0\n")
    assert main(["modes", str(p)]) == 2
    err = capsys.readouterr().err
    assert "w.toml: [structure] I_alpha must exceed m*x_alpha^2" in err


def test_console_script_runs_as_a_process():
    r = subprocess.run([sys.executable, "-m", "pipelines", "modes", PAPER, "-n", "2", "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["count_below"] == 2
    r = subprocess.run([sys.executable, "-m", "pipelines", "modes", "nowhere.toml"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr


GOLAND = str(DATA_DIR / "studies" / "goland.toml")


def test_flutter_json_with_sensitivities(capsys):
    assert main(["flutter", GOLAND, "--json", "--sensitivities"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"status", "critical", "speed_range", "flutter_speed", "flutter_frequency", "reduced_frequency",
                        "method", "modes", "divergence_speed", "sensitivities"}
    assert out["status"] == "flutter" and out["critical"] == "flutter"
    assert out["method"] == "casadi" and out["modes"] == 6
    assert out["flutter_speed"] == pytest.approx(137.0, rel=1e-3)  # REFERENCES.md: about 137.0 m/s at 70.0 rad/s
    assert out["flutter_frequency"] == pytest.approx(70.0, rel=1e-3)
    assert out["divergence_speed"] == pytest.approx(252.0, rel=2e-3)  # REFERENCES.md closed form, about 252 m/s
    assert set(out["sensitivities"]) == {"EI", "GJ", "m", "I_alpha", "x_alpha", "L", "semi_chord", "elastic_axis",
                                         "density"}
    assert out["sensitivities"]["GJ"]["flutter_speed"] > 0


@pytest.mark.parametrize("method", ["pk", "k", "casadi"])
def test_flutter_methods_agree_in_the_cli(capsys, method):
    assert main(["flutter", GOLAND, "--json", "--method", method]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == method
    assert out["flutter_speed"] == pytest.approx(136.99189145, rel=1e-8)  # this code, casadi, 6 modes


def test_flutter_plot_and_altitude(tmp_path, capsys):
    study = tmp_path / "high.toml"
    study.write_text('include = "goland_1945.toml"\n[aerodynamics]\naltitude = 6000.0\n'
                     '[flutter]\nmodes = 4\n', encoding="utf-8")
    # the study's altitude overrides the included wing's density
    png = tmp_path / "vg.png"
    assert main(["flutter", str(study), "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # thinner air (ISA 6 km: 0.66011 kg/m^3) raises the flutter speed
    assert out["flutter_speed"] > 150.0
    assert png.stat().st_size > 10_000


def test_flutter_needs_aerodynamics(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text((DATA_DIR / "goland_banerjee1999.toml").read_text())
    assert main(["flutter", str(p)]) == 2
    assert "needs [aerodynamics]" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.01, 0.02, 0.03, 0.04, 0.05])
def test_ctrl_c_in_the_sensitivity_stage_stops_the_run(tmp_path, delay):
    # issue 9: a Ctrl-C 0.01-0.1 s into the sensitivity stage was swallowed by CasADi and the run finished
    # with exit 0, writing its result (measured before the fix: about 4 in 10 such signals were lost, at random
    # points; tests/test_aero_sensitivity.py checks the same in-process with 14 signals). The -v log line
    # announces the stage; SIGINT follows after `delay` s.
    target = tmp_path / "goland.h5"
    p = subprocess.Popen([sys.executable, "-m", "pipelines", "run", "-v", GOLAND, "-o", str(target)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        for line in p.stderr:
            if "INFO: sensitivities:" in line:
                break
        else:
            pytest.fail(f"the sensitivity stage was never announced (exit {p.wait()})")
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode != 0, err
    assert not target.exists()
    assert not list(tmp_path.glob("*.part")) + list(tmp_path.glob(".*.part"))
