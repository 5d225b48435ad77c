"""Every run writes history.png, one panel per history column (energies together)."""

import numpy as np

from femdem.io.history import plot_history


def test_history_plot(tmp_path):
    t = np.linspace(0, 1e-3, 50)
    csv = tmp_path / "history.csv"
    rows = ["step,t,dem_kinetic_energy,dem_elastic_energy,top_force_z"]
    rows += [f"{k},{tk:.17g},{np.sin(tk * 1e4):.17g},{np.cos(tk * 1e4):.17g},{tk * 2:.17g}" for k, tk in enumerate(t)]
    csv.write_text("\n".join(rows) + "\n")
    png = plot_history(csv, tmp_path / "history.png")
    assert png is not None and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    (tmp_path / "short.csv").write_text("step,t,x\n0,0,1\n")
    assert plot_history(tmp_path / "short.csv", tmp_path / "short.png") is None
