"""bench.diagnostics.view_objective: the search's objective and the routing cue on planar
scenes, the rigid-set cue, and 3-D files left out."""

from __future__ import annotations

import numpy as np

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
    share = view_objective.rigid_set_share(x, 3.0)
    assert 0 < share <= 4  # near pairs per keypoint (each keypoint has at most 4)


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
    assert view_objective.main([str(planar), "--episodes", "2", "--rigid-set", "3"]) == 0
    medians = [x for x in capsys.readouterr().out.splitlines() if x.startswith("rigid_set")]
    assert len(medians) == 3 and np.isfinite(float(medians[0].split("=")[1]))
    assert view_objective.main([str(tmp_path / "missing.h5")]) == 2
