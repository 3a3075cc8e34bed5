"""bench.diagnostics.sparse_check: the dense path and the edge list agree on small scenes, the
network's own settings come back, and the file's test parts are read through arms.schema."""

from __future__ import annotations

import pytest

from bench.diagnostics import sparse_check
from structure_learning.data.synthetic import crowded_scene, planar_chain, write_synthetic_datasets
from structure_learning.inference.predictor import load_predictor


@pytest.fixture(scope="module")
def predictor():
    return load_predictor("relational")


def test_the_edge_list_agrees_with_the_dense_path_and_the_settings_come_back(predictor):
    net = predictor.network
    saved = net.sparse_from, net.candidates
    scenes = [planar_chain(3), crowded_scene(20, 60)[0]]
    r = sparse_check.compare(predictor, scenes, candidates=16)
    assert (r["episodes"], r["pairs"], r["wrong"]) == (2, 6 + 190, 0)
    assert r["max_dp"] < 1e-3
    few = sparse_check.compare(predictor, scenes, candidates=8)  # leaves pairs out at K = 20
    assert few["pairs"] == r["pairs"] and 0 < few["max_left"] < 0.5
    assert (net.sparse_from, net.candidates) == saved


def test_every_test_part_of_a_file_is_compared(tmp_path, capsys):
    path = write_synthetic_datasets(tmp_path, n_per_family=1, t=40)["fixed"]
    assert sparse_check.main(["--data", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[1] for line in lines[2:-3]] == ["seen", "tiny", "unseen"]
    assert lines[-1] == "disagreements=0" and lines[-3].startswith("max_dp=")
    assert sparse_check.main(["--data", str(tmp_path / "missing.h5")]) == 2
    assert "missing.h5" in capsys.readouterr().err
    lstm = ["--data", str(path), "--checkpoint", "structure_learning/pretrained/lstm_jerk.pt"]
    assert sparse_check.main(lstm) == 2
    assert capsys.readouterr().err.strip().endswith("not a relational model")
