"""The bundled doublet-lattice study (data/studies/goland_dlm.toml): what its comments and docs/dlm.md say it is,
and its flutter point against the anchor it is held to."""

from __future__ import annotations

import json

import pytest

from pipelines.study import DATA_DIR, load_study

STUDY = DATA_DIR / "studies" / "goland_dlm.toml"


def test_the_bundled_dlm_study_is_goland_in_the_doublet_lattice_on_the_default_panels():
    from aero.dlm import DEFAULT_CHORDWISE, DEFAULT_SPANWISE

    st = load_study(STUDY)
    goland = load_study(DATA_DIR / "goland_1945.toml")
    assert st.structure == goland.structure
    aero = st.tables["aerodynamics"]
    assert aero["model"] == "dlm" and aero["mach"] == 0.0
    assert aero["density"] == 1.02  # SHARPy's Goland flutter case (docs/dlm.md, "Against the anchor")
    panels = aero["panels"]
    assert (panels["chordwise"], panels["spanwise"]) == (DEFAULT_CHORDWISE, DEFAULT_SPANWISE)


@pytest.mark.slow
def test_the_bundled_dlm_study_flutters_where_the_anchor_does(capsys):
    """SHARPy's linear UVLM on the Goland wing at rho = 1.02 kg/m^3: 164-166 m/s at about 70.3 rad/s (the anchor of
    docs/dlm.md). The two lattices and structures differ, so the tolerance is the 5 % docs/dlm.md gives."""
    from pipelines.cli import main

    assert main(["flutter", str(STUDY), "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["aerodynamic_model"] == "dlm" and out["mach"] == 0.0
    assert out["flutter_speed"] == pytest.approx(165.0, rel=0.05)
    assert out["flutter_frequency"] == pytest.approx(70.3, rel=0.05)
