"""bench.diagnostics.errors and the false-link kinds of bench.common: which false links move
as a link does (rigid, slide-like), and the F1 of calling all of them linked."""

from __future__ import annotations

import numpy as np
import pytest

from bench import common
from bench.diagnostics import errors
from structure_learning.training.runs import write_predictions

T = 120


def _turns(angle: np.ndarray) -> np.ndarray:
    """[T, 2, 2] rotation matrices."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _scene():
    """Keypoints [T, 6, 2] and truth [6, 6]: a turning body A holds u=0 and v=1 (a link) and a
    finger f=2 rigid on A, not linked to u; a body B slides along a line through v fixed to A
    and holds w=3 (link v-w, sliding); a body C hinges at w and holds c=4 (link w-c); h=5 hangs
    on v by a hinge (link v-h)."""
    t = np.linspace(0.0, 1.0, T)
    theta = 0.8 * np.sin(2 * np.pi * t)  # A's orientation
    rot = _turns(theta)

    def on_a(p):  # a point fixed in A's frame (A turns about the origin)
        return rot @ np.asarray(p, float)

    u, v, f = on_a([0.0, 0.0]), on_a([1.0, 0.0]), on_a([0.5, 0.6])
    s = 1.0 + 0.3 * np.sin(2 * np.pi * 6 * t)  # the slide's length
    axis = np.array([0.6, 0.8])  # the slide's direction in A's frame, not along u-v
    w = v + (rot @ axis) * s[:, None]
    phi = theta + 1.2 * np.sin(2 * np.pi * t + 0.5)  # C's hinge at w, and h's at v
    c = w + 0.7 * np.stack([np.cos(phi), np.sin(phi)], -1)
    h = v + 0.5 * np.stack([np.cos(-phi), np.sin(-phi)], -1)
    x = np.stack([u, v, f, w, c, h], 1)
    truth = np.zeros((6, 6), bool)
    for a, b in [(0, 1), (1, 3), (3, 4), (1, 5), (1, 2)]:
        truth[a, b] = truth[b, a] = True
    return x, truth


def test_a_pair_whose_distance_changes_by_one_slide_alone_is_slide_like():
    x, truth = _scene()
    kinds = common.pair_kinds(truth, x)
    assert kinds[0, 2] == "rigid"  # u and the finger: rigid on A, not joined by the skeleton
    assert kinds[0, 3] == kinds[3, 0] == "slide-like"  # u-w: only the slide changes it
    assert kinds[2, 3] == "slide-like"  # the finger and w: the same, through v
    assert kinds[1, 4] == ""  # v-c: across the hinge at w, the angle moves
    assert kinds[0, 5] == ""  # u-h: through v, but h hangs by a hinge
    assert kinds[3, 5] == ""  # w-h: a slide and a hinge
    assert kinds[1, 3] == ""  # the sliding link itself is a link, not a non-link kind
    # a hinge at v that turns the slide's axis as well makes u-w an ordinary pair
    psi = 0.4 * np.sin(2 * np.pi * 2 * np.linspace(0.0, 1.0, T))
    turn = _turns(psi)
    x2 = x.copy()
    x2[:, 3] = x[:, 1] + np.einsum("tij,tj->ti", turn, x[:, 3] - x[:, 1])
    assert common.pair_kinds(truth, x2)[0, 3] == ""


def test_the_run_summary_counts_false_links_by_kind_and_the_distance_f1(tmp_path, capsys):
    x, truth = _scene()
    linked = truth.copy()
    for a, b in [(0, 2), (0, 3), (1, 4)]:  # one rigid, one slide-like, one other false link
        linked[a, b] = linked[b, a] = True
    linked[3, 4] = linked[4, 3] = False  # one missed link
    run = tmp_path / "run"
    run.mkdir()
    arrays = {
        "probs": linked[None].astype(np.float32),
        "adjacency": truth[None].astype(np.uint8),
        "n_keypoints": np.array([6]),
        "keypoints": x[None].astype(np.float32),
    }
    write_predictions(run / "predictions.h5", arrays, {"threshold": 0.5})
    e = errors.errors(run)
    assert (e["tp"], e["fp"], e["fn"]) == (4, 3, 1)
    assert (e["rigid_fp"], e["slide_like_fp"]) == (1, 1)
    assert e["fp_hops"] == {2: 3}
    assert (e["links"], e["rigid_non_links"], e["slide_like_non_links"]) == (5, 1, 2)
    assert e["distance_f1"] == pytest.approx(2 * 5 / (2 * 5 + 3))
    assert errors.main([str(run)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0] == f"run={run}"
    for line in ["false=3", "false_rigid=1", "false_slide_like=1", "missed=1"]:
        assert line in lines
    assert "false_links_apart_2=3" in lines and "distance_f1=76.92" in lines
    assert all("=" in line for line in lines)
    # --spread: the distance's coefficient of variation of links, other false and rejected pairs
    cv = common.distance_cv(x)
    spread = e["distance_cv"]
    assert sorted(spread["other false links"]) == [pytest.approx(cv[1, 4])]  # v-c, across a hinge
    assert len(spread["links"]) == 5 and min(spread["links"]) < 1e-6  # rigid links keep theirs
    assert len(spread["other rejected"]) == 15 - 5 - 3 - 1  # pairs, links, kinds, v-c
    assert errors.main([str(run), "--spread"]) == 0
    assert "cv_other_false_n=1" in capsys.readouterr().out.splitlines()
    assert errors.main([str(tmp_path / "nothing")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_the_kinds_do_not_depend_on_the_frame_of_3d_keypoints():
    x, truth = _scene()
    lifted = np.concatenate([x, np.zeros_like(x[..., :1])], -1)  # the plane z = 0 in 3-D
    c, s = np.cos(1.0), np.sin(1.0)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # tilt it about x
    kinds = common.pair_kinds(truth, lifted @ turn.T)
    assert (kinds == common.pair_kinds(truth, x)).all()
    assert kinds[0, 3] == "slide-like" and kinds[0, 2] == "rigid"


def test_family_counts_only_that_familys_episodes(tmp_path, capsys):
    x, truth = _scene()
    wrong = truth.copy()
    wrong[0, 2] = wrong[2, 0] = True  # one false link, in the second episode only
    run = tmp_path / "run"
    run.mkdir()
    arrays = {
        "probs": np.stack([truth, wrong]).astype(np.float32),
        "adjacency": np.stack([truth, truth]).astype(np.uint8),
        "n_keypoints": np.array([6, 6]),
        "keypoints": np.stack([x, x]).astype(np.float32),
        "structure": np.array(["chain3", "parallel3"]),
    }
    write_predictions(run / "predictions.h5", arrays, {"threshold": 0.5})
    assert errors.errors(run)["fp"] == 1
    assert errors.errors(run, family="chain3")["fp"] == 0
    one = errors.errors(run, family="parallel3")
    assert (one["tp"], one["fp"], one["links"]) == (5, 1, 5)
    assert errors.main([str(run), "--family", "truss4"]) == 2
    assert "no test episode of family truss4" in capsys.readouterr().err
