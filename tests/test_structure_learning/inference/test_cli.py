"""`structure-learning predict` and `models`: the JSON, the summary, the picture, bad input."""

import hashlib
import json
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import assert_one_line_error, run

from structure_learning.data.synthetic import planar_chain as chain


@pytest.fixture
def chain_file(tmp_path):
    path = tmp_path / "arm.npz"
    np.savez(path, keypoints=chain(3) * 100 + 20, names=np.array(["a", "b", "c", "d"]))
    return path


def test_predict_writes_json_summary_and_picture(chain_file, tmp_path, capsys):
    out, pic = tmp_path / "r.json", tmp_path / "r.png"
    rc, stdout, err = run(["predict", chain_file, "--out", out, "--plot", pic], capsys)
    assert rc == 0 and err == ""
    doc = json.loads(out.read_text())
    for key in (
        "names",
        "adjacency",
        "probabilities",
        "edges",
        "model",
        "threshold",
        "checkpoint_sha256",
        "format",
        "format_version",
        "warnings",
        "input",
    ):
        assert key in doc
    assert doc["model"] == "relational" and doc["threshold"] == 0.5
    assert doc["names"] == ["a", "b", "c", "d"]
    adj, p = np.array(doc["adjacency"]), np.array(doc["probabilities"])
    np.testing.assert_array_equal(adj, adj.T)
    np.testing.assert_array_equal(adj, (p >= 0.5) & ~np.eye(4, dtype=bool))
    assert ((0 <= p) & (p <= 1)).all()
    assert {(e["source"], e["target"]) for e in doc["edges"]} == {
        ("a", "b"),
        ("b", "c"),
        ("c", "d"),
    }
    assert all(e["probability"] == pytest.approx(p[e["i"], e["j"]]) for e in doc["edges"])
    assert doc["input"]["n_frames"] == 120 and doc["input"]["format"] == "npz"
    assert "3 links" in stdout and "a - b" in stdout and "most uncertain pairs" in stdout
    assert pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_threshold_and_tree_model(chain_file, tmp_path, capsys):
    rc, _, _ = run(
        ["predict", chain_file, "--threshold", "0.0001", "--out", tmp_path / "r.json"], capsys
    )
    assert rc == 0
    assert len(json.loads((tmp_path / "r.json").read_text())["edges"]) > 3
    rc, stdout, _ = run(["predict", chain_file, "--model", "rigidity_tree"], capsys)
    assert rc == 0 and "model rigidity_tree: 4 keypoints, 3 links" in stdout


def test_warnings_go_to_stderr(tmp_path, capsys):
    x = chain(3)
    x[3:6, 1] = np.nan
    np.save(tmp_path / "a.npy", x)
    rc, _, err = run(["predict", tmp_path / "a.npy"], capsys)
    assert rc == 0 and err.startswith("warning: interpolated 3 missing keypoint positions")


def test_several_individuals_as_one_scene_or_one(tmp_path, capsys):
    a, b = chain(2, t=60, seed=1), chain(2, t=60, seed=2, base=(6, 0))
    rows = ["frame,keypoint,x,y,individual"]
    for who, x in (("ann", a), ("bob", b)):
        rows += [f"{t},k{k},{x[t, k, 0]},{x[t, k, 1]},{who}" for t in range(60) for k in range(3)]
    (tmp_path / "two.csv").write_text("\n".join(rows) + "\n")
    rigid = ["--model", "rigidity"]
    rc, _, _ = run(["predict", tmp_path / "two.csv", "--out", tmp_path / "r.json", *rigid], capsys)
    doc = json.loads((tmp_path / "r.json").read_text())
    assert rc == 0 and doc["object_id"] == [0, 0, 0, 1, 1, 1] and len(doc["names"]) == 6
    rc, stdout, _ = run(["predict", tmp_path / "two.csv", "--individual", "bob", *rigid], capsys)
    assert rc == 0 and "3 keypoints, 2 links" in stdout and "k0 - k1" in stdout


def test_models_lists_rigidity_first(capsys):
    rc, stdout, _ = run(["models"], capsys)
    assert rc == 0 and stdout.splitlines()[0].startswith("rigidity ")


# -- bad input: one line on stderr, exit code 2 ----------------------------------------------


def _save(tmp_path, x, name="a.npy"):
    np.save(tmp_path / name, np.asarray(x))
    return tmp_path / name


BAD_ARRAYS = {
    "not [T, K, 2 or 3]": (lambda: np.zeros((50, 4, 4)), "shape [T, K, 2] or [T, K, 3]"),
    "K < 2": (lambda: chain(3)[:, :1], "at least 2 keypoints"),
    # the minimum is the model's (20 frames for the default relational, which reads positions
    # only; a model of per-keypoint features needs its Welch segment, 58 frames by default)
    "T below the minimum": (lambda: chain(3)[:10], "frames; got 10"),
    "NaN keypoint": (
        lambda: np.where(np.arange(4)[None, :, None] == 2, np.nan, chain(3)),
        "keypoint '2' is missing (NaN) in every frame",
    ),
    "infinite": (
        lambda: np.where(np.arange(120)[:, None, None] == 7, np.inf, chain(3)),
        "infinite values",
    ),
}


@pytest.mark.parametrize("case", BAD_ARRAYS)
def test_bad_arrays(case, tmp_path, capsys):
    make, words = BAD_ARRAYS[case]
    rc, out, err = run(["predict", _save(tmp_path, make())], capsys)
    assert_one_line_error(rc, err, words)
    assert out == ""


def test_bad_files(tmp_path, capsys):
    rc, _, err = run(["predict", tmp_path / "missing.npz"], capsys)
    assert_one_line_error(rc, err, "file not found")
    np.savez(tmp_path / "a.npz", keypoints=chain(3, t=400))
    data = (tmp_path / "a.npz").read_bytes()
    (tmp_path / "t.npz").write_bytes(data[:-300])
    rc, _, err = run(["predict", tmp_path / "t.npz"], capsys)
    assert_one_line_error(rc, err, "unreadable or truncated")
    (tmp_path / "a.xyz").write_bytes(data)
    rc, _, err = run(["predict", tmp_path / "a.xyz"], capsys)
    assert_one_line_error(rc, err, "cannot tell the format")
    rc, _, err = run(["predict", tmp_path / "a.npz", "--format", "xls"], capsys)
    assert_one_line_error(rc, err, "invalid choice: 'xls'")
    rc, _, err = run(["predict", tmp_path / "a.npz", "--threshold", "2"], capsys)
    assert_one_line_error(rc, err, "not a probability")
    rc, _, err = run(["predict", tmp_path / "a.npz", "--model", "nonsense"], capsys)
    assert_one_line_error(rc, err, "unknown model 'nonsense' (available: rigidity")


def test_bad_deeplabcut_file(tmp_path, capsys):
    pytest.importorskip("movement")
    (tmp_path / "bad.csv").write_text("scorer,x\nnot,a dlc file\n")
    rc, _, err = run(["predict", tmp_path / "bad.csv"], capsys)
    assert_one_line_error(rc, err, "as DeepLabCut output")


class _Payload:
    """Unpickling this would run code: a weights-only load must refuse it."""

    def __reduce__(self):
        return (print, ("this must never run",))


def test_checkpoints_that_are_not_ours(chain_file, tmp_path, capsys):
    import torch

    (tmp_path / "junk.pt").write_bytes(b"not a torch file at all")
    torch.save({"weights": torch.zeros(3)}, tmp_path / "plain.pt")
    torch.save({"pytorch-lightning_version": "2.6", "state_dict": {}}, tmp_path / "pl.pt")
    torch.save({"format": "structure-learning-model", "format_version": 99}, tmp_path / "v99.pt")
    with open(tmp_path / "evil.pt", "wb") as f:
        pickle.dump({"x": _Payload()}, f)
    torch.save(
        {
            "format": "structure-learning-model",
            "format_version": 1,
            "model": "transformer",
            "model_kwargs": {},
            "feature_config": {},
            "state_dict": {"w": torch.zeros(2)},
        },
        tmp_path / "wrong_weights.pt",
    )
    cases = {
        "junk.pt": "does not load safely",
        "plain.pt": "is not a structure-learning model file",
        "pl.pt": "Lightning checkpoint: convert it with `structure-learning export`",
        "v99.pt": "format version 99",
        "evil.pt": "does not load safely",
        "wrong_weights.pt": "do not fit model 'transformer'",
        "absent.pt": "checkpoint not found",
    }
    for name, words in cases.items():
        rc, out, err = run(["predict", chain_file, "--checkpoint", tmp_path / name], capsys)
        assert_one_line_error(rc, err, words)
        assert "this must never run" not in out


def _script() -> str:
    exe = shutil.which("structure-learning")
    return exe or str(Path(sys.executable).with_name("structure-learning"))


def test_console_script_end_to_end(chain_file, tmp_path):
    ok = subprocess.run(
        [_script(), "predict", str(chain_file), "--out", str(tmp_path / "r.json")],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert json.loads((tmp_path / "r.json").read_text())["model"] == "relational"
    bad = subprocess.run(
        [_script(), "predict", str(tmp_path / "nope.csv")], capture_output=True, text=True
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def test_checksum_of_the_checkpoint_is_reported(tmp_path, capsys, tiny_packaged):
    x = chain(3, t=80)
    np.save(tmp_path / "a.npy", x)
    rc, _, err = run(
        [
            "predict",
            tmp_path / "a.npy",
            "--checkpoint",
            tiny_packaged,
            "--out",
            tmp_path / "r.json",
        ],
        capsys,
    )
    assert rc == 0, err
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["checkpoint_sha256"] == hashlib.sha256(tiny_packaged.read_bytes()).hexdigest()
    assert doc["model"] == tiny_packaged.stem


def test_cli_formats_match_the_readers():
    from structure_learning.inference import cli
    from structure_learning.inference import readers as io

    assert cli.FORMATS == io.FORMATS


# -- every error in one format; folders for the outputs; scenes without motion ----------------

PREFIX = "structure-learning: error: "


@pytest.mark.parametrize(
    "argv, words",
    [
        (["predict", "{f}", "--threshold", "2"], "argument --threshold: 2 is not a probability"),
        (["predict", "{f}", "--threshold", "x"], "argument --threshold: 'x' is not a number"),
        (["predict", "{f}", "--jobs", "0"], "argument --jobs: 0 is not at least 1"),
        (["predict"], "the following arguments are required: INPUT"),
        (["nonsense"], "invalid choice: 'nonsense'"),
        (["predict", "{f}", "--model", "nonsense"], "unknown model 'nonsense'"),
        (["predict", "{d}/missing.npz"], "file not found"),
        (["predict", "{d}/x.npz"], "is not an NPZ/NPY archive"),
        (["predict", "{d}/tracks.h5"], "is not a SLEAP analysis file"),
        (["predict", "{f}", "--out", "{d}/blocker/r.json"], "blocker is a file, not a folder"),
        (["predict", "{f}", "--plot", "{d}/blocker/r.png"], "blocker is a file, not a folder"),
        (["predict", "{f}", "--plot", "{d}/r.xyz", "--model", "rigidity"], "cannot write the pic"),
        (["predict", "{f}", "{f}", "--out-dir", "{d}/blocker"], "blocker is a file"),
        (["export", "{f}", "--out", "{d}/m.pt"], "neither a training run folder"),
    ],
)
def test_every_error_is_one_line_in_one_format(argv, words, chain_file, tmp_path, capsys):
    import h5py

    (tmp_path / "x.npz").write_text("frame,keypoint,x,y\n0,a,1,2\n")  # text, not an archive
    with h5py.File(tmp_path / "tracks.h5", "w") as f:
        f["tracks"] = np.zeros((3, 4))
    (tmp_path / "blocker").write_text("")
    args = [a.format(f=chain_file, d=tmp_path) for a in argv]
    rc, _, err = run(args, capsys)
    assert_one_line_error(rc, err, words)
    assert err.startswith(PREFIX), err
    assert "allow_pickle" not in err and "axes don't match" not in err


def test_out_and_plot_make_their_folders(chain_file, tmp_path, capsys):
    out, pic = tmp_path / "new" / "deep" / "r.json", tmp_path / "newdir" / "out.png"
    rc, stdout, err = run(["predict", chain_file, "--out", out, "--plot", pic], capsys)
    assert rc == 0, err
    assert json.loads(out.read_text())["model"] == "relational"
    assert pic.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out}" in stdout and f"wrote {pic}" in stdout


def test_a_scene_without_motion_says_so_everywhere(tmp_path, capsys):
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (1, 6, 2)) + rng.normal(0, 0.01, (200, 6, 2))
    np.save(tmp_path / "still.npy", x)
    rc, stdout, err = run(
        [
            "predict",
            tmp_path / "still.npy",
            "--out",
            tmp_path / "r.json",
            "--plot",
            tmp_path / "p.png",
        ],
        capsys,
    )
    assert rc == 0
    assert err.startswith("warning: too little motion to tell anything") and err.count("\n") == 1
    assert "6 keypoints, 0 links" in stdout
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["edges"] == [] and np.max(doc["probabilities"]) < 0.9
    assert doc["still_keypoints"] == [str(i) for i in range(6)]
    assert doc["warnings"][0].startswith("too little motion to tell anything")


def test_models_says_what_each_figure_was_measured_on(capsys):
    rc, stdout, _ = run(["models"], capsys)
    assert rc == 0
    for line in stdout.splitlines():
        if "F1" in line:
            assert "on the test part of" in line, line
