"""The scenes of independent movers (structure_learning.data.synthetic) and
bench/structureless.py end to end on tiny input."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from structure_learning.data import synthetic

ROOT = Path(__file__).resolve().parents[2]
KINDS = list(synthetic.STRUCTURELESS_SCENES)


def _cv(x: np.ndarray) -> np.ndarray:
    """[K, K] coefficient of variation of every pair's distance over time."""
    d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)
    return d.std(0) / np.maximum(d.mean(0), 1e-12)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_scene_shapes_adjacency_and_seeds(kind, dim):
    make = synthetic.STRUCTURELESS_SCENES[kind]
    x, a = make(k=6, t=80, dim=dim, seed=3)
    assert x.shape == (80, 6, dim) and np.isfinite(x).all()
    assert a.shape == (6, 6) and a.dtype == np.uint8
    assert (a == a.T).all() and not np.diag(a).any()
    again, _ = make(k=6, t=80, dim=dim, seed=3)
    other, _ = make(k=6, t=80, dim=dim, seed=4)
    np.testing.assert_array_equal(x, again)
    assert not np.allclose(x, other)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_links_are_rigid_and_everything_else_moves_apart(kind, dim):
    """Within a rigid body every pair keeps its distance; no two keypoints of different
    movers do (their motions are independent)."""
    x, a = synthetic.STRUCTURELESS_SCENES[kind](k=6, t=200, dim=dim, seed=1)
    cv = _cv(x)
    iu = np.triu_indices(6, 1)
    links, others = a[iu] > 0, cv[iu]
    assert (others[links] < 1e-9).all()
    assert (others[~links] > 0.005).all()


def test_rigid_scenes_have_their_links_and_the_rest_none():
    for dim in (2, 3):
        _, a = synthetic.rigid_bars_scene(k=6, dim=dim, seed=0)
        assert a.sum() // 2 == 3 and (a.sum(1) == 1).all()  # three disjoint bars
        _, a = synthetic.rigid_bars_scene(k=5, dim=dim, seed=0)
        assert a.sum() // 2 == 2 and (a.sum(1) == 0).sum() == 1  # two bars and a single
        for seed in range(5):
            _, a = synthetic.rigid_bodies_scene(k=6, dim=dim, seed=seed)
            sizes = sorted(np.bincount(_components(a)))  # every body a clique of 1-3
            assert sum(sizes) == 6 and max(sizes) <= 3
            assert a.sum() // 2 == sum(n * (n - 1) // 2 for n in sizes)
    for kind in ("iid_noise", "random_walks", "smooth_paths", "still_points", "single_keypoints"):
        assert not synthetic.STRUCTURELESS_SCENES[kind](k=6, t=50, seed=0)[1].any()


def _components(a: np.ndarray) -> np.ndarray:
    label = -np.ones(len(a), int)
    for start in range(len(a)):
        if label[start] < 0:
            stack, label[start] = [start], label.max() + 1
            while stack:
                i = stack.pop()
                for j in np.flatnonzero(a[i]):
                    if label[j] < 0:
                        label[j] = label[i]
                        stack.append(j)
    return label


def test_independent_movers_move_independently():
    """Random walks' steps and i.i.d. positions barely correlate between keypoints."""
    for kind in ("random_walks", "iid_noise"):
        x, _ = synthetic.STRUCTURELESS_SCENES[kind](k=6, t=400, dim=2, seed=2)
        v = np.diff(x[..., 0], axis=0) if kind != "iid_noise" else x[..., 0]
        c = np.corrcoef(v.T)[np.triu_indices(6, 1)]
        assert np.abs(c).max() < 0.2, kind


def test_still_points_jitter_by_one_percent_of_the_box():
    x, _ = synthetic.still_points_scene(k=6, t=2000, dim=2, seed=0)
    np.testing.assert_allclose(x.std(0), 0.02, rtol=0.1)


def test_structureless_scenes_stacks_seeded_scenes():
    x, a = synthetic.structureless_scenes("rigid_bars", n=3, k=4, t=30, dim=3, seed=5)
    assert x.shape == (3, 30, 4, 3) and a.shape == (3, 4, 4)
    one, _ = synthetic.rigid_bars_scene(k=4, t=30, dim=3, seed=[5, 1])
    np.testing.assert_array_equal(x[1], one)
    with pytest.raises(ValueError, match="unknown scene kind"):
        synthetic.structureless_scenes("nothing")
    with pytest.raises(ValueError, match="dim"):
        synthetic.iid_noise_scene(dim=4)


def test_bench_runs_end_to_end_on_tiny_input(tmp_path):
    out = tmp_path / "s.json"
    cmd = [sys.executable, "-m", "bench.structureless", "--scenes", "2"]
    cmd += ["--frames", "40", "--kinds", "iid_noise", "rigid_bars", "--dim", "2"]
    cmd += ["--model", "rigidity", "--json", str(out)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = dict(line.split("=", 1) for line in done.stdout.splitlines())
    assert set(lines) == {
        "rigidity.iid_noise_2d.false_links",
        "rigidity.iid_noise_2d.max_p_nonlink",
        "rigidity.rigid_bars_2d.false_links",
        "rigidity.rigid_bars_2d.max_p_nonlink",
        "rigidity.rigid_bars_2d.f1",
        "rigidity.false_links_nolinks",
    }
    doc = json.loads(out.read_text())
    probs = np.array(doc["models"]["rigidity"]["iid_noise_2d"]["probabilities"])
    assert probs.shape == (2, 6, 6)
    assert float(lines["rigidity.iid_noise_2d.max_p_nonlink"]) == pytest.approx(
        probs.max(), abs=1e-4
    )


def test_bad_input_is_one_line_and_exit_2(capsys):
    spec = importlib.util.spec_from_file_location("bench_sl", ROOT / "bench" / "structureless.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--kinds", "nothing"]) == 2
    assert mod.main(["--model", "no_such_model", "--scenes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "unknown kind 'nothing'" in err[0] and "no_such_model" in err[1]
