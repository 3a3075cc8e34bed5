"""`structure-learning predict` on many files: a folder, a glob, several processes."""

import json

import numpy as np
import pytest
from helpers.cli import assert_one_line_error, run

from structure_learning.data.synthetic import planar_chain as chain


@pytest.fixture
def folder(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    for s in range(3):
        np.savez(d / f"arm{s}.npz", keypoints=chain(3, seed=s))
    (d / "notes.txt").write_text("not a keypoint file: a folder's other files are skipped")
    return d


@pytest.mark.parametrize("how", ["folder", "glob", "files"])
def test_one_json_per_file(folder, tmp_path, capsys, how):
    inputs = {
        "folder": [folder],
        "glob": [str(folder / "arm*.npz")],
        "files": sorted(folder.glob("*.npz")),
    }[how]
    out = tmp_path / "out"
    rc, stdout, err = run(["predict", *inputs, "--out-dir", out, "--model", "rigidity"], capsys)
    assert rc == 0 and err == ""
    assert sorted(p.name for p in out.iterdir()) == ["arm0.json", "arm1.json", "arm2.json"]
    doc = json.loads((out / "arm1.json").read_text())
    assert doc["input"]["path"].endswith("arm1.npz") and len(doc["edges"]) == 3
    assert "3 of 3 files written" in stdout.splitlines()[-1]


def test_a_bad_file_is_one_line_and_the_others_are_done(folder, tmp_path, capsys):
    np.savez(folder / "short.npz", keypoints=chain(3)[:5])
    out = tmp_path / "out"
    rc, stdout, err = run(["predict", folder, "--out-dir", out, "--model", "rigidity"], capsys)
    assert_one_line_error(rc, err, "short.npz: need at least 20 frames")
    assert len(list(out.glob("*.json"))) == 3 and "3 of 4 files" in stdout


def test_bad_batch_arguments(folder, tmp_path, capsys):
    rc, _, err = run(["predict", folder], capsys)
    assert_one_line_error(rc, err, "need --out-dir DIR")
    rc, _, err = run(["predict", str(tmp_path / "none" / "*.npz"), "--out-dir", tmp_path], capsys)
    assert_one_line_error(rc, err, "no file matches")
    rc, _, err = run(["predict", folder, "--out-dir", tmp_path, "--out", "x.json"], capsys)
    assert_one_line_error(rc, err, "--out and --plot take one input file")
    rc, _, err = run(["predict", folder, "--out-dir", tmp_path, "--jobs", "0"], capsys)
    assert_one_line_error(rc, err, "0 is not at least 1")
    empty = tmp_path / "empty"
    empty.mkdir()
    rc, _, err = run(["predict", empty, "--out-dir", tmp_path], capsys)
    assert_one_line_error(rc, err, "holds no keypoint file")
    other = tmp_path / "other"
    other.mkdir()
    np.savez(other / "arm0.npz", keypoints=chain(3))
    rc, _, err = run(["predict", folder, other, "--out-dir", tmp_path / "o"], capsys)
    assert_one_line_error(rc, err, "would both write")
    rc, _, err = run(["predict", folder, "--out-dir", tmp_path / "o", "--model", "nope"], capsys)
    assert_one_line_error(rc, err, "unknown model 'nope'")


def test_several_processes_give_the_same_files(folder, tmp_path, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    rc, _, _ = run(["predict", folder, "--out-dir", one], capsys)
    assert rc == 0
    rc, _, err = run(["predict", folder, "--out-dir", two, "--jobs", "2"], capsys)
    assert rc == 0 and err == ""
    for f in one.iterdir():
        assert (two / f.name).read_text() == f.read_text()
