"""The structureless scenes as a dataset file: links only inside independent rigid bodies."""

import numpy as np

from arms.schema import read_episodes, write_episodes
from structure_learning.data.synthetic import STRUCTURELESS_SCENES, main, structureless_episodes


def test_structureless_episodes_are_a_dataset_file(tmp_path):
    eps = structureless_episodes(n_per_kind=3, t=40, dim=3, seed=2)
    assert len(eps) == 3 * len(STRUCTURELESS_SCENES)
    path = write_episodes(tmp_path / "movers.h5", eps)
    back = read_episodes(path)
    assert back.attrs["dim"] == 3 and back["keypoints"].shape[1:3] == (40, 12)
    for e in range(len(back)):
        n = int(back["n_keypoints"][e])
        a = back["adjacency"][e, :n, :n]
        assert 3 <= n <= 12 and np.array_equal(a, a.T)
        kind = back["structure"][e]
        if kind not in ("rigid_bars", "rigid_bodies"):
            assert not a.any()
        links = back["links"][e][back["links"][e, :, 0] >= 0]
        assert len(links) == int(a.sum()) // 2 == int(back["n_links"][e])
        if len(links):  # rigid: every link's length stays the same
            ll = back["link_length"][e][:, : len(links)]
            assert np.allclose(ll, ll[:1], rtol=1e-4)
    parts = [set(back.split("unseen", p).tolist()) for p in ("train", "val", "test")]
    assert not (parts[0] & parts[1]) and not (parts[0] & parts[2])
    assert set().union(*parts) == set(range(len(back)))
    again = structureless_episodes(n_per_kind=3, t=40, dim=3, seed=2)
    np.testing.assert_array_equal(again["keypoints"], eps["keypoints"])


def test_the_command_writes_the_file_and_refuses_bad_input(tmp_path, capsys):
    assert main([str(tmp_path / "m.h5"), "--per-kind", "1", "--frames", "32"]) == 0
    assert len(read_episodes(tmp_path / "m.h5")) == len(STRUCTURELESS_SCENES)
    assert main([str(tmp_path / "m.h5"), "--frames", "4"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_the_command_writes_the_kinds_named_only(tmp_path, capsys):
    out = tmp_path / "rigid.h5"
    assert main([str(out), "--per-kind", "2", "--frames", "32", "--kinds", "rigid_bars"]) == 0
    back = read_episodes(out)
    assert len(back) == 2 and set(back["structure"]) == {"rigid_bars"}
    capsys.readouterr()
    assert main([str(out), "--kinds", "rigid_bars", "bars"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bars" in err and "rigid_bodies" in err
