"""The quick pull-out study asserted to its closed form, and the CLI contract."""

import json

import numpy as np

from femdem.cli import main
from femdem.studies import pullout


def test_quick_pullout_reaches_the_bond_capacity(tmp_path):
    """A 6 mm bar bonded over 24 mm: once every bond slips the pull is tau_max pi d L = 5.577 kN (tau_max =
    2 sqrt(38) MPa); measured peak 0.998 of it, reached near s_1 = 0.6 mm, no bond lost."""
    s = pullout.run(tmp_path, quick=True, options={})
    np.testing.assert_allclose(s["capacity"], 2e6 * np.sqrt(38.0) * np.pi * 0.006 * 0.024, rtol=1e-12)
    np.testing.assert_allclose(s["peak_ratio"], 1.0, atol=0.01)
    assert 0.5e-3 < s["slip_at_peak"] < 1.0e-3 and s["broken_bonds"] == 0
    curve = np.loadtxt(tmp_path / "pullout.csv", delimiter=",", skiprows=1)
    early = curve[(curve[:, 0] > 0.1e-3) & (curve[:, 0] < 0.4e-3)]
    slope = np.polyfit(early[:, 0], early[:, 1], 1)[0]
    np.testing.assert_allclose(slope, s["capacity"] / s["bond_slip"], rtol=0.05)   # k_t summed: F_b / s_1
    for name in ("pullout.png", "case.toml"):
        assert (tmp_path / name).is_file()


def test_pullout_cli_and_bad_option(tmp_path, capsys):
    out = tmp_path / "po"
    assert main(["study", "pullout", "--quick", "--quiet", "--out", str(out), "--set", "bond_strength=5e6",
                 "--set", "slip=0.8e-3"]) == 0
    s = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(s["capacity"], 5e6 * np.pi * 0.006 * 0.024, rtol=1e-12)
    np.testing.assert_allclose(s["peak_ratio"], 1.0, atol=0.01)
    capsys.readouterr()
    assert main(["study", "pullout", "--quick", "--quiet", "--out", str(tmp_path / "bad"),
                 "--set", "diameter=0.01"]) == 2
    assert "must be < width / 2" in capsys.readouterr().err
