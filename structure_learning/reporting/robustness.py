"""Score finished training runs under new conditions: noisy keypoints, or other dataset files.

    python -m structure_learning.reporting.robustness noise RUN_DIR... --sigmas 0 0.005 0.01 0.02 0.05
    python -m structure_learning.reporting.robustness missing RUN_DIR... --rates 0 0.1 0.2 0.4
    python -m structure_learning.reporting.robustness frames RUN_DIR... --lengths 200 100 50 25
    python -m structure_learning.reporting.robustness size RUN_DIR... --data data/scaling.h5 data/multi3_fixed.h5
    python -m structure_learning.reporting.robustness view RUN_DIR... --tilts 0 15 30 45 60 --perspective 0 0.3

Each RUN_DIR is a run of `train.py` (its config.yaml, metrics.json and, for trained models,
checkpoints/best.ckpt). Every (run, setting) is one `train.py checkpoint=<best.ckpt>` evaluation,
written as a run directory of its own under <--out>/runs/ (skipped when its metrics.json exists,
so an interrupted evaluation loses no finished work). `noise` corrupts the test part with Gaussian
noise of sigma = a fraction of the mean link length (`corrupt.noise`; the physics baselines keep
the cv threshold they fitted on clean data), `missing` takes each keypoint out of a frame with
the given probability (`corrupt.missing`: NaN, interpolated in time for the feature models),
`frames` resamples every test clip to T frames (`corrupt.n_frames`: the same motion seen at
another frame rate); `size` scores every episode of other files
(`data.split=all`), e.g. longer arms and scenes with more arms; `view` sees every test scene
through a camera (`corrupt.camera`): each (tilt, perspective) of the grid is a setting, the tilt
fixed, the azimuth uniform and the image rolled at random (the same as a random turn of the
scene in its plane), drawn per episode; planar scenes are the plane z = 0, the scenes of a run
trained on a spatial file are projected in 3-D. The summary (mean and sample std of F1 over the
seeds of each source cell) goes to --out as evaluate.json, evaluate.md and a figure: F1
against the setting (`view`: against tilt, one line per perspective), or F1 against the number
of keypoints K (`size`, whose evaluate.md also gives F1 per structure family of the files).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path

import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from structure_learning.data import DataError
from structure_learning.data.corruption import corruption
from structure_learning.reporting.cells import Stat
from structure_learning.training import runs
from structure_learning.training.runs import RunError, load_run

#: the command, in --help and in each summary's `command`
PROG = "python -m structure_learning.reporting.robustness"

#: the kinds that corrupt the test part: kind -> (corrupt key, type, what the column means,
#: the figure's x axis, the factor from a setting to that axis)
CORRUPTIONS = {
    "noise": (
        "noise", float, "noise sigma (fraction of the mean link length)",
        "noise sigma, % of the mean link length", 100,
    ),
    "missing": (
        "missing", float, "probability that a keypoint is missing in a frame",
        "missing keypoints, % of (keypoint, frame)", 100,
    ),
    "frames": (
        "n_frames", int, "frames per test clip, T (resampled)", "frames per clip, T", 1,
    ),
}  # fmt: skip


#: `view`: a setting is (tilt in degrees, perspective); what a column means
VIEW = "camera tilt (deg) and perspective (extent / distance); azimuth and roll uniform"


def view_camera(tilt: float, perspective: float) -> dict:
    """The `corrupt.camera` of one `view` setting."""
    return {"enabled": True, "tilt": [float(tilt)] * 2, "azimuth": [0.0, 360.0],
            "perspective": [float(perspective)] * 2, "roll": [0.0, 360.0]}  # fmt: skip


#: what a run's config.yaml may ask Hydra to build (what conf/ names): a run directory may come
#: from someone else, and `_target_` is a call, so evaluate builds nothing else from one
KNOWN_TARGETS = frozenset(
    {
        "lightning.pytorch.Trainer",
        "lightning.pytorch.callbacks.ModelCheckpoint",
        "lightning.pytorch.callbacks.EarlyStopping",
        "lightning.pytorch.loggers.CSVLogger",
        "lightning.pytorch.loggers.TensorBoardLogger",
    }
)


class EvaluateError(ValueError):
    """A run directory or option that cannot be evaluated; the message is one line."""


def _targets(node) -> list[str]:
    """Every `_target_` value in a config (nested dicts and lists)."""
    if isinstance(node, dict):
        found = [str(node["_target_"])] if "_target_" in node else []
        return found + [t for v in node.values() for t in _targets(v)]
    if isinstance(node, list):
        return [t for v in node for t in _targets(v)]
    return []


def _source(run_dir: Path) -> tuple[dict, object]:
    """(metrics, config) of a finished run."""
    if not (run_dir / runs.CONFIG).is_file():
        raise EvaluateError(f"{run_dir} has no config.yaml: it is not a train.py run directory")
    try:
        metrics = load_run(run_dir / runs.METRICS).metrics
    except RunError as err:
        raise EvaluateError(str(err)) from None
    if metrics.get("evaluated_checkpoint") or metrics.get("corrupt", "none") != "none":
        raise EvaluateError(f"{run_dir} is itself an evaluation, not a training run")
    config = run_dir / runs.CONFIG
    not_a_run = f"{config} is not the config of a train.py run"
    try:
        cfg = OmegaConf.load(config)
        plain = OmegaConf.to_container(cfg, resolve=False)
        lacks = [
            key
            for key in ("model.name", "features.nperseg", "trainer._target_")
            if not isinstance(plain, dict) or OmegaConf.select(cfg, key) is None
        ]
    except (OmegaConfBaseException, yaml.YAMLError, ValueError) as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise EvaluateError(f"{not_a_run}: {first}") from None
    if lacks:
        raise EvaluateError(f"{not_a_run}: it has no {', '.join(lacks)}")
    unknown = sorted(set(_targets(plain)) - KNOWN_TARGETS)
    if unknown:
        raise EvaluateError(
            f"{config} names _target_ {', '.join(unknown)}, which evaluate does not build "
            f"(it builds only {', '.join(sorted(KNOWN_TARGETS))})"
        )
    OmegaConf.set_struct(cfg, False)
    return metrics, cfg


def _setting_cfg(
    cfg, metrics: dict, run_dir: Path, out_dir: Path, kind: str, value, refit: bool = False
):
    from structure_learning.models import is_physics, reads_features

    cfg = cfg.copy()
    OmegaConf.set_struct(cfg, False)
    cfg.paths.output_dir = str(out_dir)
    cfg.trainer.default_root_dir = str(out_dir)
    cfg.trainer_profile = str(metrics.get("trainer", "default"))
    cfg.resume = False
    cfg.corrupt = {"parts": ["test"], "seed": 0}
    if is_physics(str(cfg.model.name)) and refit:  # threshold fitted on the corrupted train+val
        cfg.model.cv_threshold = "fit"
        cfg.corrupt.parts = ["train", "val", "test"]
        cfg.checkpoint = None
    elif is_physics(str(cfg.model.name)):
        cfg.model.cv_threshold = float(metrics["cv_threshold"])  # fitted on the clean data
        cfg.checkpoint = None
    else:
        best = run_dir / runs.CHECKPOINTS / runs.BEST
        if not best.is_file():
            raise EvaluateError(f"{run_dir} has no checkpoints/best.ckpt")
        cfg.checkpoint = str(best.resolve())
    if kind in CORRUPTIONS:
        key, cast = CORRUPTIONS[kind][:2]
        cfg.corrupt[key] = cast(value)
        if kind == "frames" and int(value) < int(cfg.features.nperseg):
            if reads_features(str(cfg.model.name)):
                raise EvaluateError(
                    f"{run_dir.name}: model {cfg.model.name} reads features over a "
                    f"{cfg.features.nperseg}-frame Welch segment; it cannot be scored on clips "
                    f"of {int(value)} frames"
                )
            # the DataModule still computes the features: keep its Welch segment within T
            cfg.features.nperseg = int(value)
    elif kind == "view":
        cfg.corrupt.camera = view_camera(*value)
    else:
        path = Path(value).resolve()
        if not path.is_file():
            raise EvaluateError(f"dataset file {value} does not exist")
        cfg.paths.data_dir = str(path.parent)
        cfg.data.file = path.name
        cfg.data.name = path.stem
        cfg.data.split = "all"
    return cfg


def _setting_name(kind: str, value) -> str:
    if kind in CORRUPTIONS:
        return f"{kind}={float(value):g}"
    if kind == "view":
        return f"tilt={float(value[0]):g},perspective={float(value[1]):g}"
    return f"data={Path(value).stem}"


def view_grid(tilts: Sequence[float], perspectives: Sequence[float]) -> list[tuple[float, float]]:
    """Every (tilt, perspective) combination, perspective by perspective."""
    return [(float(t), float(p)) for p in perspectives for t in tilts]


def evaluate_runs(
    run_dirs: Sequence[str | Path],
    kind: str,
    values: Sequence,
    out: str | Path,
    log=print,
    refit_physics: bool = False,
) -> dict:
    """Evaluate every run in every setting; returns the summary written to `out`. With
    `refit_physics`, the physics baselines are scored twice: with their clean threshold and
    with one refitted on the corrupted train and val parts (row `<model> refit`)."""
    from structure_learning.models import is_physics
    from structure_learning.training.run import train

    out = Path(out)
    sources = []
    for d in run_dirs:
        d = Path(d)
        metrics, cfg = _source(d)
        sources.append((d, metrics, cfg))
    if not sources:
        raise EvaluateError("no run directories given")
    jobs = [(d, metrics, cfg, False) for d, metrics, cfg in sources]
    if refit_physics and (kind in CORRUPTIONS or kind == "view"):
        jobs += [(d, m, c, True) for d, m, c in sources if is_physics(m["model"])]
    results = []
    for d, metrics, cfg, refit in jobs:
        for value in values:
            name = _setting_name(kind, value)
            target = out / "runs" / (d.name + (",refit" if refit else "")) / name
            done = target / runs.METRICS
            if done.is_file():
                result = json.loads(done.read_text())
                log(f"{target.parent.name} {name}: done before (f1 {result['test']['f1']:.4f})")
            else:
                try:
                    result, _ = train(_setting_cfg(cfg, metrics, d, target, kind, value, refit))
                except DataError as err:
                    raise EvaluateError(f"{d.name} {name}: {err}") from None
                log(f"{target.parent.name} {name}: f1 {result['test']['f1']:.4f}")
            source = {**metrics, "trained_with": _training_options(cfg)}
            if refit:
                source["model"] = metrics["model"] + " refit"
            results.append((source, name, result))
    summary = summarise(results, kind, [_setting_name(kind, v) for v in values])
    if kind == "view":  # the figure's axes: tilt, and a line per perspective
        summary["views"] = [{"tilt": float(t), "perspective": float(p)} for t, p in values]
    summary["command"] = " ".join([PROG, *sys.argv[1:]])
    write_summary(summary, out)
    return summary


def _training_options(cfg) -> str:
    """The data options a run was trained with (`augment.noise=0.05`, ...), or ''."""
    out = []
    for group in ("augment", "corrupt"):
        node = cfg.get(group) or {}
        if group == "corrupt" and "train" not in list(node.get("parts") or []):
            continue
        for k, v in node.items():
            if k == "camera":  # a block of its own: named when it is on
                if v and v.get("enabled"):
                    out.append(f"{group}.{corruption({'camera': dict(v)}).camera.describe()}")
            elif k not in ("parts", "seed") and v:
                out.append(f"{group}.{k}={v}")
    return " ".join(out)


def _row_key(metrics: dict) -> tuple[str, str, str, str]:
    return (metrics["model"], metrics["data"], metrics["kinematics"], metrics["config_id"])


def summarise(results: list[tuple[dict, str, dict]], kind: str, settings: list[str]) -> dict:
    """Rows: source cells (model, data, kinematics, config_id); per setting mean/std of F1."""
    rows: dict[tuple, dict] = {}
    for source, name, result in results:
        row = rows.setdefault(
            _row_key(source),
            {"model": source["model"], "data": source["data"], "kinematics": source["kinematics"],
             "config_id": source["config_id"], "trained_with": source.get("trained_with", ""),
             "seeds": set(), "f1": {}, "by_k": {}, "by_family": {}},
        )  # fmt: skip
        row["seeds"].add(int(source["seed"]))
        row["f1"].setdefault(name, []).append(result["test"]["f1"])
        for k, f1 in (result.get("per_n_keypoints_f1") or {}).items():
            row["by_k"].setdefault(int(k), []).append(f1)
        for family, f1 in (result.get("per_family_f1") or {}).items():
            row["by_family"].setdefault(family, []).append(f1)
    out_rows = []
    for row in rows.values():
        out_rows.append(
            {
                **{k: row[k] for k in ("model", "data", "kinematics", "config_id", "trained_with")},
                "seeds": sorted(row["seeds"]),
                "f1": {s: Stat.of(row["f1"].get(s, [])).to_json() for s in settings},
                "f1_by_n_keypoints": {
                    str(k): Stat.of(v).to_json() for k, v in sorted(row["by_k"].items())
                },
                "f1_by_family": {
                    f: Stat.of(v).to_json() for f, v in sorted(row["by_family"].items())
                },
            }
        )
    return {
        "generated": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "kind": kind,
        "settings": settings,
        "aggregation": "mean and sample standard deviation (ddof=1) of test F1 over seeds",
        "rows": out_rows,
    }


def _pct(stat: dict) -> str:
    if stat["mean"] is None:
        return "–"
    text = f"{100 * stat['mean']:.2f}"
    return text + (f" ± {100 * stat['std']:.2f}" if stat["std"] is not None else "")


def _label(row: dict) -> str:
    extra = f", {row['trained_with']}" if row.get("trained_with") else ""
    return f"{row['model']} ({row['data']}, {row['kinematics']}{extra}, {row['config_id'][:6]})"


def write_summary(summary: dict, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    settings = summary["settings"]
    what = CORRUPTIONS[summary["kind"]][2] if summary["kind"] in CORRUPTIONS else ""
    what = VIEW if summary["kind"] == "view" else what
    md = [
        f"Test F1 % (mean ± sample std over seeds) of each trained cell; columns: "
        f"{what or 'the evaluation file (every episode)'}. `{summary.get('command', '')}`",
        "",
        "| model (trained on) | seeds | " + " | ".join(settings) + " |",
        "|---|---|" + "---|" * len(settings),
    ]
    for row in summary["rows"]:
        cells = [_pct(row["f1"][s]) for s in settings]
        md.append(f"| {_label(row)} | {len(row['seeds'])} | " + " | ".join(cells) + " |")
    if summary["kind"] == "size":
        ks = [
            str(k)
            for k in sorted({int(k) for r in summary["rows"] for k in r["f1_by_n_keypoints"]})
        ]
        md += _by_table(summary, "f1_by_n_keypoints", ks, "the number of keypoints K in the scene")
        families = sorted({f for r in summary["rows"] for f in r.get("f1_by_family", {})})
        md += _by_table(summary, "f1_by_family", families, "the structure family (arms.families)")
    (out / "evaluate.md").write_text("\n".join(md) + "\n")
    (out / "evaluate.json").write_text(json.dumps(summary, indent=2) + "\n")
    _figure(summary, out / "evaluate.png")


def _by_table(summary: dict, key: str, columns: list[str], what: str) -> list[str]:
    """The markdown lines of F1 % against `what`: one row per cell, a column per value."""
    md = ["", f"F1 % against {what}:", ""]
    md += ["| model | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
    for row in summary["rows"]:
        by = row.get(key, {})
        md.append(
            f"| {_label(row)} | "
            + " | ".join(_pct(by[c]) if c in by else "" for c in columns)
            + " |"
        )
    return md


def _lines(summary: dict) -> tuple[str, list[tuple[str, list, list[dict]]]]:
    """(x-axis label, [(label, xs, F1 stats)]) of the figure: one line per row (`view`: per
    row and perspective, against tilt); settings without a score are left out."""
    kind, settings = summary["kind"], summary["settings"]
    lines = []
    for row in summary["rows"]:
        if kind == "view":
            views = summary["views"]
            xlabel = "camera tilt, degrees (azimuth and roll uniform)"
            for p in dict.fromkeys(v["perspective"] for v in views):
                cells = [(v["tilt"], row["f1"][s]) for v, s in zip(views, settings)
                         if v["perspective"] == p]  # fmt: skip
                lines.append((f"{_label(row)}, perspective {p:g}", cells))
            continue
        if kind in CORRUPTIONS:
            xlabel, factor = CORRUPTIONS[kind][3:]
            cells = [(factor * float(s.split("=")[1]), row["f1"][s]) for s in settings]
        else:
            xlabel = "keypoints in the scene, K"
            items = sorted(row["f1_by_n_keypoints"].items(), key=lambda kv: int(kv[0]))
            cells = [(int(k), v) for k, v in items]
        lines.append((_label(row), cells))
    out = []
    for label, cells in lines:
        ok = [(x, st) for x, st in cells if st["mean"] is not None]
        if ok:
            xs, stats = zip(*ok)
            out.append((label, list(xs), list(stats)))
    return (xlabel if summary["rows"] else ""), out


def _figure(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    xlabel, lines = _lines(summary)
    for label, xs, stats in lines:
        mean = [v["mean"] for v in stats]
        err = [v["std"] or 0.0 for v in stats]
        ax.errorbar(xs, mean, yerr=err, marker="o", capsize=3, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("test F1")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


REFIT_HELP = "also score rigidity baselines with a threshold refitted on the corrupted train part"


def _subcommand(sub, kind: str, help: str, options: dict, out: str, refit: bool = True) -> None:
    """Subcommand `kind`: run directories, its settings (`options`: flag -> add_argument
    keywords), --out (default `out`) and, for the corrupting kinds, --refit-physics."""
    p = sub.add_parser(kind, help=help)
    p.add_argument("runs", nargs="+", help="train.py run directories")
    for flag, keywords in options.items():
        p.add_argument(flag, **keywords)
    p.add_argument("--out", default=out)
    if refit:
        p.add_argument("--refit-physics", action="store_true", help=REFIT_HELP)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="kind", required=True)
    many = {"dest": "values", "nargs": "+"}
    _subcommand(
        sub, "noise", "F1 against Gaussian keypoint noise on the test part",
        {"--sigmas": {**many, "metavar": "SIGMA", "type": float,
                      "default": [0, 0.005, 0.01, 0.02, 0.05]}},
        "reports/robustness",
    )  # fmt: skip
    _subcommand(
        sub, "missing", "F1 against keypoints missing in some frames",
        {"--rates": {**many, "metavar": "RATE", "type": float, "default": [0, 0.1, 0.2, 0.4]}},
        "reports/missing",
    )  # fmt: skip
    _subcommand(
        sub, "frames", "F1 against the number of frames of a test clip",
        {"--lengths": {**many, "metavar": "T", "type": int, "default": [200, 100, 50, 25]}},
        "reports/frames", refit=False,
    )  # fmt: skip
    _subcommand(
        sub, "size", "F1 on every episode of other dataset files, against K",
        {"--data": {**many, "metavar": "FILE", "required": True, "help": "dataset files (.h5)"}},
        "reports/size", refit=False,
    )  # fmt: skip
    _subcommand(
        sub, "view", "F1 against camera tilt and perspective on the test part",
        {"--tilts": {"metavar": "DEG", "nargs": "+", "type": float, "default": [0, 15, 30, 45, 60],
                     "help": "camera tilts, degrees between the image plane and the plane of motion"},
         "--perspective": {"metavar": "P", "nargs": "+", "type": float, "default": [0, 0.3],
                           "help": "perspective strengths, object extent / camera distance "
                                   "(0 = orthographic)"}},
        "reports/view",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.kind == "view":
        if any(not 0 <= t < 90 for t in args.tilts):
            parser.exit(2, "error: camera tilts must be in [0, 90) degrees\n")
        if any(not 0 <= p < 1 for p in args.perspective):
            parser.exit(2, "error: perspectives must be in [0, 1)\n")
        args.values = view_grid(args.tilts, args.perspective)
    values = args.values
    if args.kind == "noise" and any(s < 0 for s in values):
        parser.exit(2, "error: noise sigmas must be >= 0\n")
    if args.kind == "missing" and any(not 0 <= r < 1 for r in values):
        parser.exit(2, "error: missing rates must be in [0, 1)\n")
    if args.kind == "frames" and any(t < 16 for t in values):
        parser.exit(2, "error: frame counts must be >= 16\n")
    try:
        evaluate_runs(
            args.runs,
            args.kind,
            values,
            args.out,
            refit_physics=getattr(args, "refit_physics", False),
        )
    except EvaluateError as err:
        parser.exit(2, f"error: {err}\n")
    print(f"summary -> {Path(args.out) / 'evaluate.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
