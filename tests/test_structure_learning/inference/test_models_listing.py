"""`structure-learning models`: what each figure was measured on, names that agree with the
recipe (the Makefile), and which models are recommended and which are thesis references."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers.cli import run

from structure_learning import infer_structure
from structure_learning.data.synthetic import chain_adjacency
from structure_learning.inference.packaged import pretrained_files
from structure_learning.inference.predictor import load_predictor

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def listing():
    import io
    from contextlib import redirect_stdout

    from structure_learning.inference.cli import main

    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["models"]) == 0
    return out.getvalue().splitlines()


def _block(lines: list[str], name: str) -> list[str]:
    """The lines of model `name`: its own and the indented ones below it."""
    start = next(n for n, line in enumerate(lines) if line.split()[0] == name)
    end = next((n for n in range(start + 1, len(lines)) if lines[n][:1] != " "), len(lines))
    return lines[start:end]


def test_every_figure_says_what_it_was_measured_on(listing):
    figures = [line for line in listing if "F1" in line]
    assert len(figures) >= len(pretrained_files())
    for line in figures:
        assert re.search(r"on the test part of \S+\.h5, split \w+", line), line
        assert re.search(r"\d+ pairs at p >= 0\.5", line), line


def test_which_models_are_recommended_and_which_are_references(listing):
    assert listing[0].startswith("rigidity ")
    heads = {line.split()[0]: line for line in listing if line[:1] != " "}
    assert "recommended: the physics baseline" in heads["rigidity"]
    assert "recommended" not in heads["rigidity_tree"]
    if "relational" in pretrained_files():
        assert "recommended: the default" in heads["relational"]
    if "lstm_jerk" in pretrained_files():
        assert "thesis reference, not a recommendation" in heads["lstm_jerk"]
        assert "never all three" in heads["lstm_jerk"]


def _default_model_recipe() -> str:
    text = (ROOT / "Makefile").read_text()
    start = text.index("\ndefault-model:")
    end = text.index("\n\n", start)
    return text[start:end]


@pytest.mark.skipif("relational" not in pretrained_files(), reason="relational.pt not shipped")
def test_the_default_models_data_are_named_as_the_makefile_writes_them(listing):
    recipe = _default_model_recipe()
    made = set(re.findall(r"data\.file=(\S+)", recipe))
    assert made == {"default_mix.h5", "default_mix_projected.h5", "default_mix_spatial.h5"}
    block = "\n".join(_block(listing, "relational"))
    printed = set(re.findall(r"data\.file=(\S+)", block))
    tested = set(re.findall(r"on the test part of (\S+),", block))
    assert printed == tested == made
    # the record's own names appear only as what the run read the files as
    for recorded in re.findall(r"read as (\S+)\)", block):
        assert block.count(recorded) == 1


def pendulum(t=200, seed=0, lengths=(0.30, 0.25, 0.20), fps=50.0):
    """A planar 3-link pendulum hanging from a fixed pivot, in metres: [T, 4, 2], linked in
    index order; each joint swings by a sine of its own."""
    rng = np.random.default_rng(seed)
    time = np.arange(t)[:, None] / fps
    swing = 0.8 * np.sin(2 * np.pi * rng.uniform(0.4, 1.2, 3) * time + rng.uniform(0, 6.3, 3))
    angles = np.cumsum(swing, axis=1) - np.pi / 2
    steps = np.asarray(lengths)[None, :, None] * np.stack([np.cos(angles), np.sin(angles)], -1)
    return np.concatenate([np.zeros((t, 1, 2)), np.cumsum(steps, axis=1)], axis=1)


@pytest.mark.skipif(
    not {"relational", "lstm_jerk"} <= set(pretrained_files()), reason="models not shipped"
)
def test_what_the_listing_says_of_lstm_jerk_on_clean_pendulums(listing):
    assert (
        "clean 3-link pendulums it finds about half the links and never all three"
        in (_block(listing, "lstm_jerk")[0])
    )
    scenes = [pendulum(seed=s) for s in range(20)]
    truth = chain_adjacency(3).astype(bool)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the pivot stands still: a warning
        jerk = infer_structure(scenes, predictor=load_predictor("lstm_jerk"))
        default = infer_structure(scenes)
    found = sum(int((r.adjacency.astype(bool) & truth).sum()) // 2 for r in jerk)
    assert 0.3 * 60 <= found <= 0.7 * 60  # about half of the 60 links
    assert not any((r.adjacency == truth).all() for r in jerk)  # never all three
    assert all((r.adjacency == truth).all() for r in default)


@pytest.mark.skipif(
    not {"relational", "lstm_jerk"} <= set(pretrained_files()), reason="models not shipped"
)
def test_a_file_that_does_not_record_its_feature_range_reads_it_as_trained():
    """Files written before `features.range` existed were trained with min-max scaling to
    [0, 1], whatever today's default is: the shipped lstm_jerk.pt is one."""
    import torch

    from structure_learning.inference.packaged import load_packaged

    raw = torch.load(pretrained_files()["lstm_jerk"], map_location="cpu", weights_only=True)
    assert "range" not in raw["feature_config"]
    assert load_packaged(pretrained_files()["lstm_jerk"]).feature_config["range"] == [0.0, 1.0]
    assert load_packaged(pretrained_files()["relational"]).feature_config["range"] == [-1.0, 1.0]


def test_an_unusable_shipped_file_is_listed_as_such(tmp_path, monkeypatch, capsys):
    from structure_learning.inference import packaged

    (tmp_path / "broken.pt").write_bytes(b"not a torch file")
    monkeypatch.setattr(packaged, "PRETRAINED_DIR", tmp_path)
    rc, out, _ = run(["models"], capsys)
    assert rc == 0 and "broken           unusable  " in out and "does not load safely" in out
