"""The quick fe-wave study asserted to numbers, and the CLI contract (summary.json, exit status 2)."""

import json

import numpy as np

from femdem.cli import main
from femdem.studies import fe_wave


def test_quick_wave_study(tmp_path):
    """Rollers: uniaxial strain, c = sqrt((lambda + 2 mu) / rho) = 3726.78 m/s for E = 30 GPa, nu = 0.2,
    rho = 2400; 50 x 2 x 2 hex8, 11 stations; the measured speed is 3725.97 m/s (0.022 % low)."""
    summary = fe_wave.run(tmp_path, quick=True, options={})
    np.testing.assert_allclose(summary["theory_speed"], np.sqrt((30e9 * 0.8 / (1.2 * 0.6)) / 2400), rtol=1e-12)
    np.testing.assert_allclose(summary["measured_speed"], 3725.97, rtol=1e-5)
    assert summary["relative_error"] <= 0.01
    np.testing.assert_allclose(summary["relative_error"], 2.18e-4, rtol=0.02)
    assert summary["elements"] == 200 and summary["stations"] == 11
    for name in ("history.csv", "fe_bar.pvd", "wave_front.png", "case.toml"):
        assert (tmp_path / name).is_file()


def test_free_lateral_faces_use_the_bar_speed(tmp_path):
    """Free lateral faces, width 0.04 m, rise over 20 elements of 0.02 m (0.4 m, 10 widths): c = sqrt(E/rho)
    within 1 %."""
    summary = fe_wave.run(tmp_path, quick=True, options={"lateral": "free", "rise_elements": "20",
                                                         "length": "2.0"})
    np.testing.assert_allclose(summary["theory_speed"], np.sqrt(30e9 / 2400), rtol=1e-12)
    assert summary["relative_error"] <= 0.01


def test_cli_study_and_bad_input(tmp_path, capsys):
    out = tmp_path / "wave"
    assert main(["study", "fe-wave", "--quick", "--quiet", "--out", str(out)]) == 0
    data = json.loads((out / "summary.json").read_text())
    assert set(data) >= {"measured_speed", "theory_speed", "relative_error"}
    capsys.readouterr()
    assert main(["study", "fe-wave", "--quick", "--quiet", "--out", str(tmp_path / "bad"),
                 "--set", "poisson=0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["femdem: error: poisson = 0.5: must be in [0, 0.5)"]
    assert not (tmp_path / "bad").exists()
    assert main(["study", "fe-wave", "--quick", "--quiet", "--set", "colour=red"]) == 2
    assert "--set colour: unknown option" in capsys.readouterr().err
