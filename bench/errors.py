"""Where a run's false and missed links lie: false links by their distance in the skeleton.

    python bench/errors.py RUN_DIR [RUN_DIR ...] [--threshold T]

Reads each run's predictions.h5 (the test part it was scored on) and prints, pooled over its
test episodes: true, false and missed links at the threshold (default: the run's own), the
false links counted by the number of links between their two keypoints in the true skeleton
(2: two keypoints joined through a third), and how many false links are pairs whose distance
moves as a link's does:

- rigid: the coefficient of variation of their distance below 1e-3 (on fixed arms every link
  is such a pair; so are an end effector's fingers, which the skeleton does not join);
- slide-like: two keypoints u, w whose distance changes only through one sliding link, a
  keypoint v between them with u-v rigid, v-w sliding (or the other way round) and the angle
  u-v-w fixed (its std below 1e-3 rad). w moves along a line fixed to u's body, as along a
  sliding link, only that the line passes through v and not through u.

It also prints the test part's share of such non-links and the F1 a model would score that
called every link and every such pair linked and nothing else: what reading one pair's distance
alone reaches on these scenes (the `rigidity` row on fixed arms).

    python bench/errors.py RUN_DIR --family parallel3

counts the test episodes of one structure family only.

    python bench/errors.py RUN_DIR --spread

adds how much the distance changes (its coefficient of variation over the clip, median and
10 %-90 %) for the links, for the other false links (neither rigid nor slide-like) and for the
other non-links the run rejects: whether the false links move as little as links do.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import shortest_path

from structure_learning.reporting.figures import read_predictions

RIGID_CV = 1e-3  # coefficient of variation of a distance below which a pair is rigid
FIXED_ANGLE = 1e-3  # std (rad) of an angle below which it is fixed


def pair_kinds(truth: np.ndarray, x: np.ndarray) -> np.ndarray:
    """[k, k] str array of one scene (`truth` [k, k] bool, keypoints `x` [T, k, D]): "rigid"
    where the pair's distance is rigid, "slide-like" for the non-links whose distance changes
    only through one sliding link (module docstring), "" elsewhere."""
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
    bool, keypoints `x` [T, k, D]; "links apart" is -1 between keypoints of different objects,
    kind is `pair_kinds`' ("rigid", "slide-like" or ""; pass `kind` where it is computed)."""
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


def errors(run: Path, threshold: float | None = None, family: str | None = None) -> dict:
    """The counts of the module docstring, over the test episodes of `run` (those of structure
    family `family` only, when it is given)."""
    names = ["probs", "adjacency", "n_keypoints", "keypoints"] + (["structure"] if family else [])
    pred = read_predictions(run / "predictions.h5", names)
    t = float(pred["threshold"]) if threshold is None else threshold
    probs, truth, n_kp, keypoints = (pred[n] for n in names[:4])
    if family is not None:
        if family not in pred["structure"]:
            have = ", ".join(sorted(set(pred["structure"])))
            raise ValueError(f"no test episode of family {family} (the run has {have})")
        keep = pred["structure"] == family
        probs, truth, n_kp, keypoints = probs[keep], truth[keep], n_kp[keep], keypoints[keep]
    tp = fp = fn = links = 0
    spread: dict[str, list] = {"links": [], "other false links": [], "other rejected": []}
    apart: Counter = Counter()
    kind_fp: Counter = Counter()
    like: Counter = Counter()  # non-links of the test part by kind
    for p, a, k, x in zip(probs, truth, n_kp, keypoints):
        k = int(k)
        a, x = a[:k, :k] > 0, x[:, :k]
        kind = pair_kinds(a, x)
        t_, f_, n_, kinds = classify(a, p[:k, :k] >= t, x, kind)
        tp, fp, fn = tp + t_, fp + f_, fn + n_
        for (h, c), n in kinds.items():
            apart[h] += n
            kind_fp[c] += n
        i, j = np.triu_indices(k, 1)
        links += int(a[i, j].sum())
        like.update(str(c) for c in kind[i, j][~a[i, j]] if c)
        cv = distance_cv(x)[i, j]
        other = ~a[i, j] & (kind[i, j] == "")
        called = p[:k, :k][i, j] >= t
        spread["links"].append(cv[a[i, j]])
        spread["other false links"].append(cv[other & called])
        spread["other rejected"].append(cv[other & ~called])
    called = links + sum(like.values())
    return {
        "threshold": t,
        "tp": tp,
        "fp": fp,
        "fn": fn,
        "rigid_fp": kind_fp["rigid"],
        "slide_like_fp": kind_fp["slide-like"],
        "fp_hops": apart,
        "links": links,
        "rigid_non_links": like["rigid"],
        "slide_like_non_links": like["slide-like"],
        # every link and every non-link that moves like one called linked, nothing else
        "distance_f1": 2 * links / max(links + called, 1),
        "distance_cv": {name: np.concatenate(v) for name, v in spread.items()},
    }


def distance_cv(x: np.ndarray) -> np.ndarray:
    """[k, k] coefficient of variation of each pair's distance over the clip (x [T, k, D])."""
    d = np.linalg.norm(x[:, :, None] - x[:, None], axis=-1)
    return np.nanstd(d, 0) / np.maximum(np.nanmean(d, 0), 1e-12)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="*", help="run directories holding predictions.h5")
    ap.add_argument("--threshold", type=float, default=None)
    ap.add_argument("--family", default=None, help="count only the test episodes of this family")
    ap.add_argument(
        "--spread",
        action="store_true",
        help="how much the distances of links and false links change",
    )
    args = ap.parse_args(argv)
    if not args.runs:  # `make bench` runs every script without arguments
        print(
            "bench/errors.py: no run directory given (python bench/errors.py RUN_DIR ...); skipped"
        )
        return 0
    for run in map(Path, args.runs):
        if not (run / "predictions.h5").is_file():
            print(f"{run}: no predictions.h5", file=sys.stderr)
            return 2
        try:
            e = errors(run, args.threshold, args.family)
        except ValueError as err:
            print(f"{run}: {err}", file=sys.stderr)
            return 2
        hops = ", ".join(
            f"{'other object' if h < 0 else h}: {n}" for h, n in sorted(e["fp_hops"].items())
        )
        print(
            f"{run}: true {e['tp']}, false {e['fp']} (rigid {e['rigid_fp']}, slide-like "
            f"{e['slide_like_fp']}), missed {e['fn']}; false links by links apart: {hops}; "
            f"the test part: {e['links']} links, {e['rigid_non_links']} rigid and "
            f"{e['slide_like_non_links']} slide-like non-links, F1 {100 * e['distance_f1']:.2f} "
            "calling those linked"
        )
        if args.spread:
            parts = []
            for name, cv in e["distance_cv"].items():
                if len(cv):
                    lo, mid, hi = np.percentile(cv, [10, 50, 90])
                    parts.append(f"{name} ({len(cv)}) {mid:.3f} ({lo:.3f}-{hi:.3f})")
                else:
                    parts.append(f"{name} (0)")
            print(f"  distance CV, median (10-90 %): {'; '.join(parts)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
