"""bench.diagnostics.view_objective: the search's objective and the routing cue on planar
scenes, and 3-D files left out."""

from __future__ import annotations

from arms.schema import write_episodes
from bench.diagnostics import view_objective
from structure_learning import views
from structure_learning.data.synthetic import (
    planar_chain,
    synthetic_episodes,
    write_synthetic_datasets,
)


def test_a_frontal_planar_chain_is_rigid_and_stays_with_the_planar_weights():
    x = planar_chain(4, t=80)
    objective, excess = view_objective.scene_objective(x)
    assert objective < -10  # its links rigid to float precision: near the floor log(eps)
    assert excess < views.PROJECTED_FROM


def test_the_table_per_file_and_noise_and_3d_files_skipped(tmp_path, capsys):
    planar = write_synthetic_datasets(tmp_path, n_per_family=1, t=60)["fixed"]
    spatial = write_episodes(tmp_path / "spatial.h5", synthetic_episodes(1, 60, dim=3))
    args = [str(planar), str(spatial), "--episodes", "3", "--noise", "0", "0.01"]
    assert view_objective.main(args) == 0
    out = capsys.readouterr().out.splitlines()
    assert any(line.startswith("spatial.h5") and "skipped" in line for line in out)
    shares = [line for line in out if line.startswith("projected_share_")]
    assert [s.split("=")[0] for s in shares] == [
        "projected_share_fixed_n0.000",
        "projected_share_fixed_n0.010",
    ]
    assert all(0 <= float(s.split("=")[1]) <= 100 for s in shares)
    assert view_objective.main([str(tmp_path / "missing.h5")]) == 2


def test_f1_per_weight_set_and_with_the_cue(tmp_path, capsys):
    planar = write_synthetic_datasets(tmp_path, n_per_family=1, t=60)["fixed"]
    assert view_objective.main([str(planar), "--episodes", "2", "--noise", "0", "--f1"]) == 0
    figures = dict(
        line.split("=") for line in capsys.readouterr().out.splitlines() if line.startswith("f1_")
    )
    assert set(figures) == {f"f1_{k}_fixed_n0.000" for k in ("both", "second", "cue")}
    assert all(0 <= float(v) <= 1 for v in figures.values())
    # a frontal planar scene has its links rigid: the cue reads it as one with a rigid part
    assert figures["f1_cue_fixed_n0.000"] == figures["f1_both_fixed_n0.000"]
