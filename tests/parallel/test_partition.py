"""Cutting the curve into ranks, and what femdem says under mpiexec without mpi4py (no MPI needed)."""

import numpy as np
import pytest

from femdem.errors import InputError
from femdem.parallel import mpi
from femdem.parallel.partition import curve_partition, owners, sphere_work


def test_equal_work_gives_equal_ranges():
    np.testing.assert_array_equal(curve_partition(np.ones(12), 3), [0, 4, 8, 12])
    np.testing.assert_array_equal(owners([0, 4, 8, 12]), [0] * 4 + [1] * 4 + [2] * 4)


def test_the_cuts_balance_the_work():
    rng = np.random.default_rng(0)
    work = rng.uniform(1, 20, 10_000)
    cuts = curve_partition(work, 7)
    share = np.add.reduceat(work, cuts[:-1]) / work.sum()
    assert np.abs(share - 1 / 7).max() < 20 / work.sum() + 1e-12      # within one sphere's work of the mean


def test_a_sphere_works_for_itself_and_its_links():
    pairs = np.array([[0, 1], [0, 2], [1, 2], [2, 3]])
    np.testing.assert_array_equal(sphere_work(5, pairs), [3, 3, 4, 2, 1])


def test_every_rank_gets_a_sphere_even_when_one_holds_most_of_the_work():
    cuts = curve_partition(np.array([100.0, 1, 1, 1]), 4)
    np.testing.assert_array_equal(cuts, [0, 1, 2, 3, 4])


@pytest.mark.parametrize("work, ranks, message", [(np.ones(3), 4, "4 ranks for 3 spheres"),
                                                  (np.ones(3), 0, "need at least 1"),
                                                  (np.array([1.0, 0.0]), 2, "positive and finite")])
def test_bad_partitions(work, ranks, message):
    with pytest.raises(InputError, match=message):
        curve_partition(work, ranks)


def test_launched_ranks_reads_the_launchers_environment():
    assert mpi.launched_ranks({}) == 1
    assert mpi.launched_ranks({"PMI_SIZE": "3"}) == 3
    assert mpi.launched_ranks({"OMPI_COMM_WORLD_SIZE": "4"}) == 4
    assert mpi.launched_ranks({"PMI_SIZE": ""}) == 1


def test_several_ranks_without_mpi4py_is_one_line_saying_how_to_install_it(monkeypatch):
    monkeypatch.setenv("PMI_SIZE", "2")
    monkeypatch.setattr(mpi, "have_mpi4py", lambda: False)
    with pytest.raises(InputError, match=r"one of 2 ranks but mpi4py is not installed.*femdem\[mpi\]"):
        mpi.world_or_none()
    monkeypatch.setenv("PMI_SIZE", "1")
    assert mpi.world_or_none() is None


def test_a_command_of_one_process_under_several_ranks_is_one_line_from_rank_0(tmp_path, monkeypatch, capsys):
    from femdem.cli import main

    monkeypatch.setenv("PMI_SIZE", "2")
    for rank, lines in (("0", 1), ("1", 0)):
        monkeypatch.setenv("PMI_RANK", rank)
        assert main(["study", "patch", "--quick", "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == lines
        if lines:
            assert "femdem study patch runs on one process today" in err
        assert not (tmp_path / "out").exists()


def test_a_run_under_several_ranks_without_mpi4py_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    from femdem.cli import main

    case = tmp_path / "case.toml"
    case.write_text("[fem]\nbox = { lo = [0, 0, 0], hi = [0.1, 0.02, 0.02], elem_size = 0.01 }\n"
                    "[run]\nduration = 1e-6\n")
    monkeypatch.setenv("PMI_SIZE", "2")
    monkeypatch.setenv("PMI_RANK", "0")
    monkeypatch.setattr(mpi, "have_mpi4py", lambda: False)
    assert main(["run", str(case), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "pip install 'femdem[mpi]'" in err
    assert not (tmp_path / "out").exists()
