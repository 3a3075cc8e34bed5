"""Reproducibility and robustness of files: seeds, workers, shards, regeneration, killed runs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.arms import file_hash, make

from arms.dataset import UserError, merge, regenerate
from arms.schema import read_episodes

ROOT = Path(__file__).resolve().parents[2]
MULTI = ["dataset=multi_dynamic", "episodes_per_structure=1", "chunk_size=3"]


def test_same_seed_same_arrays_other_seed_other_arrays(tmp_path):
    a = make(tmp_path / "a.h5", *MULTI, "seed=4")
    b = make(tmp_path / "b.h5", *MULTI, "seed=4", "chunk_size=5")
    c = make(tmp_path / "c.h5", *MULTI, "seed=5")
    assert file_hash(a) == file_hash(b)
    assert file_hash(a) != file_hash(c)


def test_worker_count_does_not_change_the_file(tmp_path):
    a = make(tmp_path / "w1.h5", *MULTI, "workers=1")
    b = make(tmp_path / "w2.h5", *MULTI, "workers=2")
    assert file_hash(a) == file_hash(b)


def test_shards_merge_into_the_single_run(tmp_path):
    single = make(tmp_path / "single.h5", "dataset=dynamic", "chunk_size=4")
    shards = [
        make(tmp_path / f"s{i}.h5", "dataset=dynamic", "chunk_size=4", f"shard={i}/3")
        for i in range(3)
    ]
    assert "shard" in read_episodes(shards[0]).attrs
    merged = merge([str(s) for s in reversed(shards)], str(tmp_path / "merged.h5"))
    assert file_hash(merged) == file_hash(single)
    a, b = read_episodes(merged), read_episodes(single)
    assert a.attrs["config"] == b.attrs["config"] and "shard" not in a.attrs
    with pytest.raises(UserError, match="missing"):
        merge([str(shards[0]), str(shards[2])], str(tmp_path / "bad.h5"))


def test_an_episode_regenerates_alone_from_its_seed(datasets):
    path = datasets["multi_dynamic"]
    ep = read_episodes(path)
    for i in (0, len(ep) - 1):
        r = regenerate(path, i)
        k = int(ep["n_keypoints"][i])
        assert r.seed == ep["seed"][i]
        np.testing.assert_array_equal(r.keypoints.astype(np.float32), ep["keypoints"][i][:, :k])
        np.testing.assert_array_equal(r.adjacency, ep["adjacency"][i][:k, :k])


def test_killed_run_leaves_no_file_and_rerun_resumes(tmp_path):
    out = tmp_path / "k.h5"
    args = [
        sys.executable,
        "-m",
        "arms",
        "dataset=fixed",
        "episodes_per_structure=2",
        "T=200",
        "chunk_size=2",
        "workers=1",
        "progress=false",
        f"out={out}",
    ]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    parts = tmp_path / ".k.h5.parts"
    first = parts / "c00000000.npz"
    deadline = time.time() + 60
    while time.time() < deadline and not first.exists():
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not out.exists()  # no half-written file where the data should be
    assert first.exists(), "the run was killed before it finished a chunk"
    # mark the finished chunk: a resumed run must take it as it is, not make it again
    with np.load(first) as z:
        arrays = dict(z)
    arrays["ik_error"] = np.full_like(arrays["ik_error"], 123.0)
    with open(first, "wb") as f:
        np.savez(f, **arrays)
    r = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert not parts.exists()
    got = read_episodes(out)
    assert len(got) == 16 and np.all(got["ik_error"][:2] == 123.0)
    assert np.all(got["ik_error"][2:] < 1.0)
    clean = read_episodes(make(tmp_path / "clean.h5", "dataset=fixed", "T=200", "chunk_size=2"))
    np.testing.assert_array_equal(got["keypoints"], clean["keypoints"])
    for part in ("train", "val", "test"):
        np.testing.assert_array_equal(got.split("unseen", part), clean.split("unseen", part))


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    import h5py

    from arms import schema

    real = h5py.File.create_dataset

    def boom(self, name, *a, **k):
        if name == "links":
            raise OSError("disk full")
        return real(self, name, *a, **k)

    monkeypatch.setattr(schema.h5py.File, "create_dataset", boom, raising=False)
    monkeypatch.setattr(h5py.Group, "create_dataset", boom)
    with pytest.raises(OSError, match="disk full"):
        make(tmp_path / "f.h5", "dataset=fixed", "episodes_per_structure=1")
    assert not (tmp_path / "f.h5").exists()
    assert not list(tmp_path.glob(".f.h5.*.tmp"))


def test_a_family_from_one_config_entry(tmp_path):
    entry = "+dataset.extra_families.myarm={n_links: 6, parallelograms: [2], branches: [[4, 1]]}"
    path = make(tmp_path / "x.h5", entry, "dataset.families=[myarm,chain3]", "T=24")
    ep = read_episodes(path)
    mine = ep["structure"] == "myarm"
    assert mine.sum() == 2 and set(ep["n_links"][mine]) == {6}
    assert set(ep["n_keypoints"][mine]) <= {6 + 1 + 2 + 1 + k for k in (0, 2, 3)}
    r = regenerate(path, int(np.flatnonzero(mine)[0]))
    assert r.structure == "myarm"
