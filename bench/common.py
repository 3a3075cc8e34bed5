"""What the bench scripts share: usage errors in one line, clocks and the fastest of repeated
runs, `name=value` figures, F1 pooled over scenes (`structure_learning.metrics`), the test part
of a dataset file (read through `arms.schema.read_episodes`), and where a false link lies in the
true skeleton (links apart; rigid or slide-like).

Every script prints its tables for people first and its figures as `name=value` lines
(`figure`); a bad input is one line on stderr and exit status 2 (`Parser.error`, `Parser.fail`).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import shortest_path

from arms.schema import SchemaError, read_episodes
from structure_learning.data.episodes import ALL
from structure_learning.inference.readers import InputError
from structure_learning.metrics import precision_recall_f1

ROOT = Path(__file__).resolve().parents[1]
EXIT_INPUT = 2
#: what a script reports as bad input (one line, exit 2): a missing or unreadable dataset file,
#: a split it lacks, an unusable model file or keypoint array
INPUT_ERRORS = (FileNotFoundError, SchemaError, InputError)
#: cpu: CPU seconds of this process (steady on a machine shared with other work); wall: elapsed
CLOCKS: dict[str, Callable[[], float]] = {"cpu": time.process_time, "wall": time.perf_counter}


# -- command line ------------------------------------------------------------------------------


class Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message} (see --help)\n")

    def fail(self, message: str) -> int:
        """Report a bad input in one line on stderr; returns the exit status 2."""
        print(f"{self.prog}: {message}", file=sys.stderr)
        return EXIT_INPUT


def parser(module: str, doc: str) -> Parser:
    """The parser of the script `module` (its `__spec__.name`, e.g. `bench.files`), described
    by the first paragraph of its docstring `doc`."""
    return Parser(prog=module, description=doc.split("\n\n")[0])


def load_model(name: str | None):
    """A predictor: a model name, a packaged .pt file, or the default (None)."""
    from structure_learning.inference.predictor import load_predictor

    if name is not None and (name.endswith(".pt") or Path(name).is_file()):
        return load_predictor(checkpoint=name)
    return load_predictor(model=name)


def packaged_predictors(files: Sequence[str]) -> tuple[list[str], list]:
    """(files, a predictor for each): the packaged model files given, or the shipped default.
    Raises one of INPUT_ERRORS for a file that is not a model."""
    from structure_learning.inference.packaged import pretrained_files
    from structure_learning.inference.predictor import load_predictor

    files = list(files) or [str(pretrained_files()["relational"])]
    return files, [load_predictor(checkpoint=f) for f in files]


def train_config(overrides: Sequence[str] = ()):
    """conf/train.yaml composed with `overrides`, as `python train.py OVERRIDES` composes it
    (structure_learning.training imported first, as train.py imports it)."""
    from hydra import compose, initialize_config_dir

    import structure_learning.training  # noqa: F401

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("train", overrides=list(overrides))


def figure(name: str, value, fmt: str = "") -> None:
    """Print one figure as `name=value` (`fmt`: a format spec such as ".3f")."""
    print(f"{name}={value:{fmt}}", flush=True)


def repo_path(path) -> str:
    """`path` relative to the repository when it lies inside it, else as given."""
    p = Path(str(path)).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


# -- timing ------------------------------------------------------------------------------------


def fastest(
    fn: Callable[[], object],
    repeats: int,
    clock: Callable[[], float] = time.process_time,
    budget_s: float = math.inf,
    warmup: int = 0,
) -> tuple[float, object]:
    """(seconds of the fastest of up to `repeats` runs of `fn()`, the last run's result): the
    fastest run is the one least disturbed by other work on the machine. `warmup` runs go
    first, off the clock; the runs stop early once they have taken `budget_s` together (one
    always runs)."""
    for _ in range(warmup):
        fn()
    times: list[float] = []
    out = None
    while len(times) < max(repeats, 1) and sum(times) < budget_s:
        start = clock()
        out = fn()
        times.append(clock() - start)
    return min(times), out


def growth_exponent(ks: Sequence[float], seconds: Sequence[float]) -> float:
    """b of the least-squares line log t = a + b log K; NaN with fewer than two distinct K."""
    if len(set(ks)) < 2:
        return float("nan")
    return float(np.polyfit(np.log(ks), np.log(seconds), 1)[0])


# -- scoring -----------------------------------------------------------------------------------


def upper(a: np.ndarray) -> np.ndarray:
    """The entries i < j of a square [k, k] array: each unordered pair once."""
    a = np.asarray(a)
    return a[np.triu_indices(len(a), 1)]


def pooled_scores(
    probs: Sequence[np.ndarray], truths: Sequence[np.ndarray], threshold: float = 0.5
) -> dict:
    """`precision_recall_f1` over the pairs i < j of every scene together: `probs` are [k, k]
    probabilities (or a 0/1 adjacency) per scene, `truths` their true adjacencies."""
    pred = [upper(p) >= threshold for p in probs]
    labels = [upper(a) > 0 for a in truths]
    if not pred:
        return precision_recall_f1(np.zeros(0, bool), np.zeros(0, bool))
    return precision_recall_f1(np.concatenate(pred), np.concatenate(labels))


RIGID_CV = 1e-3  # coefficient of variation of a distance below which a pair is rigid
FIXED_ANGLE = 1e-3  # std (rad) of an angle below which it is fixed


def distance_cv(x: np.ndarray) -> np.ndarray:
    """[k, k] coefficient of variation of each pair's distance over the clip (x [T, k, D])."""
    d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)
    return np.nanstd(d, 0) / np.maximum(np.nanmean(d, 0), 1e-12)


def pair_kinds(truth: np.ndarray, x: np.ndarray) -> np.ndarray:
    """[k, k] str array of one scene (`truth` [k, k] bool, keypoints `x` [T, k, D]): "rigid"
    where the pair's distance is rigid (CV below RIGID_CV), "slide-like" for the non-links whose
    distance changes only through one sliding link, "" elsewhere.

    Slide-like: two keypoints u, w with a keypoint v between them, u-v rigid and v-w sliding
    (or the other way round) and the angle u-v-w fixed (its std below FIXED_ANGLE): w moves
    along a line fixed to u's body, as along a sliding link, only that the line passes through v
    and not through u."""
    rigid = distance_cv(x) < RIGID_CV
    out = np.where(rigid, "rigid", "").astype(object)
    slide = truth & ~rigid
    for u, w in zip(*np.nonzero(np.triu(~truth & ~rigid, 1))):
        for v in np.nonzero(truth[u] & truth[w])[0]:
            if slide[u, v] == slide[v, w]:  # both rigid (then u-w is rigid) or both sliding
                continue
            a, b = x[:, u] - x[:, v], x[:, w] - x[:, v]  # [T, D]: 2-D or 3-D keypoints
            cos = (a * b).sum(-1) / np.maximum(
                np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1), 1e-12
            )
            if np.nanstd(np.arccos(np.clip(cos, -1.0, 1.0))) < FIXED_ANGLE:
                out[u, w] = out[w, u] = "slide-like"
                break
    return out


def classify(
    truth: np.ndarray, linked: np.ndarray, x: np.ndarray, kind: np.ndarray | None = None
) -> tuple[int, int, int, Counter]:
    """(tp, fp, fn, false links by (links apart, kind)) of one scene: `truth`, `linked` [k, k]
    bool, keypoints `x` [T, k, D]; "links apart" is the number of links between the two
    keypoints in the true skeleton, -1 between keypoints of different objects; kind is
    `pair_kinds`' ("rigid", "slide-like" or ""; pass `kind` where it is computed already)."""
    k = len(truth)
    hops = shortest_path(truth.astype(float), unweighted=True)
    kind = pair_kinds(truth, x) if kind is None else kind
    i, j = np.triu_indices(k, 1)
    a, p = truth[i, j], linked[i, j]
    wrong = ~a & p
    kinds = Counter(
        (int(h) if np.isfinite(h) else -1, str(c))
        for h, c in zip(hops[i, j][wrong], kind[i, j][wrong])
    )
    return int((a & p).sum()), int(wrong.sum()), int((a & ~p).sum()), kinds


# -- dataset files -----------------------------------------------------------------------------


@dataclass
class Scene:
    """One test episode of a dataset file, padding dropped."""

    episode: int  # its index in the file
    keypoints: np.ndarray  # [T, k, D] float64
    adjacency: np.ndarray  # [k, k]
    links: np.ndarray  # [E, 2] keypoint index pairs


def all_test_parts(path, n: int | None = None) -> dict[str, list[Scene]]:
    """The first `n` (default: all) test episodes of every split of the file `path` that has
    any; raises one of INPUT_ERRORS for a file that is missing or not a dataset."""
    ep = read_episodes(path)
    out = {}
    for split in ep.splits:
        idx = ep.splits[split].get("test", np.zeros(0, int))[:n]
        if len(idx):
            out[split] = [_scene(ep, int(e)) for e in idx]
    return out


def read_test_part(path, split: str = "unseen", n: int | None = None) -> list[Scene]:
    """The first `n` (default: all) test episodes of `split` of the file `path` (split `all`:
    every episode, for a file generated to be held out); raises one of INPUT_ERRORS for a
    missing file, a file that is not a dataset or a split it lacks."""
    ep = read_episodes(path)
    test = range(len(ep)) if split == ALL else ep.split(split, "test")
    return [_scene(ep, int(e)) for e in test[:n]]


def _scene(ep, e: int) -> Scene:
    k = int(ep["n_keypoints"][e])
    links = ep["links"][e]
    return Scene(
        episode=e,
        keypoints=np.asarray(ep["keypoints"][e][:, :k], dtype=np.float64),
        adjacency=np.asarray(ep["adjacency"][e][:k, :k]),
        links=links[(links >= 0).all(1)],
    )


def noisy(scene: Scene, sigma: float, seed: int = 0) -> np.ndarray:
    """The scene's keypoints with Gaussian noise of `sigma` times its mean link length added to
    every coordinate, drawn from a generator seeded by (seed, episode); unchanged at 0."""
    if not sigma:
        return scene.keypoints
    from structure_learning.data import transforms

    scale = transforms.mean_link_length(scene.keypoints, scene.links)
    rng = np.random.default_rng([seed, scene.episode])
    return transforms.add_noise(scene.keypoints, sigma, scale, rng)
