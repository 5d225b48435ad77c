"""femdem study slab --quick (coupled against pure DEM on one packing) and the demo's case file."""

import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from femdem.cli import main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def slab(tmp_path_factory):
    out = tmp_path_factory.mktemp("slab") / "study"
    assert main(["study", "slab", "--quick", "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "summary.json").read_text())


def test_slab_summary(slab):
    out, s = slab
    for key in ("speedup", "coupled_seconds", "dem_seconds", "displacement_difference",
                "impactor_velocity_difference"):
        assert np.isfinite(s[key]), key
    # one packing: the coupled model keeps the core and the overlap of the pure-DEM model's spheres
    assert s["spheres"]["coupled"] < s["spheres"]["dem"] == s["spheres_total"]
    assert s["dt"]["coupled"] == pytest.approx(s["dt"]["dem"], rel=0.05)
    # the two models agree on the small quick slab (0.2 ms): the same impactor history and back-face motion
    assert s["impactor_velocity_difference"] < 0.02
    assert s["displacement_difference"] < 0.15
    assert s["peak_back_displacement"]["dem"] > 0 and s["peak_half_displacement"]["dem"] > 0
    for f in ("displacement.png", "damage.png", "coupled/particles.pvd", "coupled/fe.pvd", "dem/particles.pvd",
              "packing.txt", "coupled/case.toml", "dem/case.toml"):
        assert (out / f).is_file(), f


def test_the_study_s_cases_name_its_packing_where_it_is(slab, tmp_path):
    """The resolved case of each model names the study's packing.txt in the study's folder (not the temporary
    folder it was written in), so it reruns as it is."""
    import tomllib

    out, _ = slab
    for kind in ("coupled", "dem"):
        case = tomllib.loads((out / kind / "case.toml").read_text())
        assert Path(case["dem"]["packing"]["file"]) == (out / "packing.txt").resolve(), kind
    assert main(["run", str(out / "dem" / "case.toml"), "--out", str(tmp_path / "again"), "--quiet",
                 "--set", "run.duration=2e-6"]) == 0


def test_slab_coupled_fe_output(slab):
    out, _ = slab
    from test_run_files import last_frame

    fe = meshio.read(last_frame(out / "coupled" / "fe.pvd"))
    alpha = fe.point_data["alpha"]
    assert alpha.min() < 0.5 and alpha.max() == 1.0
    assert np.abs(fe.point_data["displacement"]).max() > 0


def test_example_is_the_demo_case(tmp_path):
    """examples/slab_impact.toml and `femdem demo` run the same case."""
    from femdem.case.load import load_case
    from femdem.studies.demo import demo_case_text

    demo = tmp_path / "demo.toml"
    demo.write_text(demo_case_text())
    a = load_case(ROOT / "examples" / "slab_impact.toml").case.model_dump()
    b = load_case(demo).case.model_dump()
    assert a == b


@pytest.mark.parametrize("option, message", [
    ("speed=-1", "--set speed=-1.0: must be > 0"),
    ("multiplier=lagrange", "--set multiplier=lagrange: must be one of exact"),
    ("sped=5", "--set sped: unknown option (did you mean 'speed'?)"),
])
def test_slab_bad_options(tmp_path, capsys, option, message):
    out = tmp_path / "study"
    assert main(["study", "slab", "--quick", "--out", str(out), "--set", option]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()
