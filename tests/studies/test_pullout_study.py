"""The quick pull-out study asserted to its closed form, and the CLI contract."""

import json

import numpy as np

from femdem.cli import main
from femdem.studies import pullout


def test_quick_pullout_follows_the_bond_law(tmp_path):
    """A 6 mm bar bonded over 24 mm in 662 spheres free to deform: tau(s) pi d L, the Model Code 2010 pull-out
    curve -- peak tau_max pi d L = 6.97 kN (tau_max = 2.5 sqrt(38) MPa) at s_1 = 1 mm, 0.4 of it past s_3 =
    3.6 mm, the rise with slope tau_max pi d L / s_1. Measured: peak 0.990, residual 0.995 (of 0.4 x), no bond
    lost."""
    s = pullout.run(tmp_path, quick=True, options={})
    np.testing.assert_allclose(s["capacity"], 2.5e6 * np.sqrt(38.0) * np.pi * 0.006 * 0.024, rtol=1e-12)
    np.testing.assert_allclose(s["peak_ratio"], 1.0, atol=0.02)
    np.testing.assert_allclose(s["residual_ratio"], 1.0, atol=0.02)
    np.testing.assert_allclose(s["residual_slip"], 0.6 * 0.006)
    assert 0.9e-3 < s["slip_at_peak"] < 2.1e-3 and s["broken_bonds"] == 0
    curve = np.loadtxt(tmp_path / "pullout.csv", delimiter=",", skiprows=1)
    early = curve[(curve[:, 0] > 0.2e-3) & (curve[:, 0] < 0.8e-3)]
    slope = np.polyfit(early[:, 0], early[:, 1], 1)[0]
    np.testing.assert_allclose(slope, s["capacity"] / s["bond_slip"], rtol=0.05)   # k_t summed: F_b / s_1
    middle = curve[np.argmin(np.abs(curve[:, 0] - 0.5 * (2e-3 + 3.6e-3))), 1]      # halfway down: 0.7 x
    np.testing.assert_allclose(middle / s["capacity"], 0.7, atol=0.02)
    for name in ("pullout.png", "case.toml"):
        assert (tmp_path / name).is_file()


def test_pullout_cli_and_bad_option(tmp_path, capsys):
    out = tmp_path / "po"
    assert main(["study", "pullout", "--quick", "--quiet", "--out", str(out), "--set", "bond_strength=5e6",
                 "--set", "pull=1.5e-3", "--set", "velocity=0.5"]) == 0
    s = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(s["capacity"], 5e6 * np.pi * 0.006 * 0.024, rtol=1e-12)
    np.testing.assert_allclose(s["peak_ratio"], 1.0, atol=0.005)     # 1.0007 at 0.5 m/s (1.021 at 2 m/s: inertia)
    capsys.readouterr()
    assert main(["study", "pullout", "--quick", "--quiet", "--out", str(tmp_path / "bad"),
                 "--set", "diameter=0.01"]) == 2
    assert "must be < width / 2" in capsys.readouterr().err
