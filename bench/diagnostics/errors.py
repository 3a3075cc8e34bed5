"""Where a run's false and missed links lie: false links by their distance in the skeleton.

    python -m bench.diagnostics.errors RUN_DIR [RUN_DIR ...] [--threshold T] [--family NAME]
                                       [--spread]

Reads each run's predictions.h5 (the test part it was scored on, through
`structure_learning.reporting.figures.read_predictions`) and prints, pooled over its test
episodes (those of structure family NAME only, with --family): true, false and missed links at
the threshold (default: the run's own), the false links counted by the number of links between
their two keypoints in the true skeleton (2: two keypoints joined through a third), and how
many false links are pairs whose distance moves as a link's does (`bench.common.pair_kinds`):

- rigid: the coefficient of variation of their distance below 1e-3 (on fixed arms every link
  is such a pair; so are an end effector's fingers, which the skeleton does not join);
- slide-like: two keypoints u, w whose distance changes only through one sliding link, a
  keypoint v between them with u-v rigid, v-w sliding (or the other way round) and the angle
  u-v-w fixed. w moves along a line fixed to u's body, as along a sliding link, only that the
  line passes through v and not through u.

It also prints the test part's links and such non-links and `distance_f1=`, the F1 a model
would score that called every link and every such pair linked and nothing else: what reading
one pair's distance alone reaches on these scenes (the `rigidity` row on fixed arms).

With --spread, also how much the distance changes (its coefficient of variation over the clip:
median and 10 %-90 %) for the links, for the other false links (neither rigid nor slide-like)
and for the other non-links the run rejects: whether the false links move as little as links do.

Per run: the line `run=RUN_DIR`, then name=value lines: `true=`, `false=`, `false_rigid=`,
`false_slide_like=`, `missed=`, `false_links_apart_<n>=` (`false_other_object=` between two
objects), `links=`, `rigid_non_links=`, `slide_like_non_links=`, `distance_f1=` (%); with
--spread `cv_<group>_n=`, `cv_<group>_median=`, `cv_<group>_p10=`, `cv_<group>_p90=`.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from bench.common import classify, distance_cv, figure, pair_kinds, parser
from structure_learning.reporting.figures import read_predictions

SPREAD_GROUPS = {"links": "links", "other false links": "other_false", "other rejected": "rejected"}


def errors(run: Path, threshold: float | None = None, family: str | None = None) -> dict:
    """The counts of the module docstring, over the test episodes of `run` (those of structure
    family `family` only, when it is given); ValueError for a family the run has no episode of."""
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
    spread: dict[str, list] = {name: [] for name in SPREAD_GROUPS}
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
        "distance_cv": {
            name: np.concatenate(v) if v else np.zeros(0) for name, v in spread.items()
        },
    }


def report(run: Path, e: dict, spread: bool) -> None:
    """The name=value lines of one run (module docstring)."""
    figure("run", run)
    figure("threshold", e["threshold"], ".3f")
    figure("true", e["tp"])
    figure("false", e["fp"])
    figure("false_rigid", e["rigid_fp"])
    figure("false_slide_like", e["slide_like_fp"])
    figure("missed", e["fn"])
    for h, n in sorted(e["fp_hops"].items()):
        figure("false_other_object" if h < 0 else f"false_links_apart_{h}", n)
    figure("links", e["links"])
    figure("rigid_non_links", e["rigid_non_links"])
    figure("slide_like_non_links", e["slide_like_non_links"])
    figure("distance_f1", 100 * e["distance_f1"], ".2f")
    if spread:
        for name, cv in e["distance_cv"].items():
            group = SPREAD_GROUPS[name]
            figure(f"cv_{group}_n", len(cv))
            if len(cv):
                lo, mid, hi = np.percentile(cv, [10, 50, 90])
                figure(f"cv_{group}_median", mid, ".3f")
                figure(f"cv_{group}_p10", lo, ".3f")
                figure(f"cv_{group}_p90", hi, ".3f")


def main(argv: list[str] | None = None) -> int:
    ap = parser("bench.diagnostics.errors", __doc__)
    ap.add_argument("runs", nargs="+", help="run directories holding predictions.h5")
    ap.add_argument("--threshold", type=float, default=None)
    ap.add_argument("--family", default=None, help="count only the test episodes of this family")
    ap.add_argument(
        "--spread",
        action="store_true",
        help="how much the distances of links and false links change",
    )
    args = ap.parse_args(argv)
    for run in map(Path, args.runs):
        if not (run / "predictions.h5").is_file():
            return ap.fail(f"{run}: no predictions.h5")
        try:
            e = errors(run, args.threshold, args.family)
        except (ValueError, KeyError) as err:
            return ap.fail(f"{run}: {err}")
        report(run, e, args.spread)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
