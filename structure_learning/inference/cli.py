"""The `structure-learning` console script: subcommands for users of the toolkit.

    structure-learning predict INPUT [--model NAME | --checkpoint PATH] [--threshold P]
                               [--out RESULT.json] [--plot PICTURE.png] [--format FMT]
                               [--individual NAME] [--episode I]
    structure-learning predict FOLDER | 'GLOB' | FILE... --out-dir DIR [--jobs N] [...]
    structure-learning models
    structure-learning export RUN_DIR_OR_CKPT --out FILE.pt
    structure-learning join PLANAR.pt PROJECTED.pt [--spatial SPATIAL.pt] --out FILE.pt

Problems with the user's input end with one line on stderr and exit code 2; with many files,
one line per bad file (the others are done) and exit code 2 at the end.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

from structure_learning import __version__

EXIT_INPUT = 2
FORMATS = ("auto", "npz", "npy", "csv", "h5", "dlc", "sleap")  # = io.FORMATS, kept import-free


PREFIX = "structure-learning: error: "  # every error of the command starts so


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line on stderr (exit code 2), in the format of every
    other error of the command (`_fail`)."""

    def error(self, message: str):
        self.exit(EXIT_INPUT, f"{PREFIX}{message} (see {self.prog} --help)\n")


def _probability(text: str) -> float:
    try:
        p = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not 0.0 <= p <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is not a probability in [0, 1]")
    return p


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text} is not at least 1")
    return n


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="structure-learning",
        description="Infer which keypoints of an articulated object are linked, "
        "from their x-y trajectories.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "predict",
        help="infer the skeleton of a keypoint file",
        description="Infer the links between the keypoints of INPUT. Prints a summary; "
        "--out writes the full result as JSON, --plot a picture.",
        epilog="Input: at least 2 keypoints and 20 frames (more for some trained models); NaN "
        "marks a missing value. Bad input ends with one line on stderr and exit code 2. "
        "Models and input rules: docs/models.md.",
    )
    p.add_argument(
        "input",
        metavar="INPUT",
        nargs="+",
        help="keypoint file (npz, npy, csv, h5, dlc, sleap); or several, a folder or a glob "
        "pattern (quoted, '**' recursive) with --out-dir",
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--model",
        default=None,
        help="model name from `structure-learning models` (default: relational, the shipped "
        "trained model; rigidity where it is absent)",
    )
    which.add_argument("--checkpoint", metavar="PATH", help="a packaged model file (.pt)")
    p.add_argument(
        "--threshold",
        type=_probability,
        default=0.5,
        metavar="P",
        help="probability at which a pair counts as linked (default 0.5)",
    )
    p.add_argument("--out", metavar="RESULT.json", help="write the result as JSON")
    p.add_argument("--plot", metavar="PICTURE.png", help="draw the skeleton over the first frame")
    p.add_argument("--format", choices=FORMATS, default="auto", help="input format (default auto)")
    p.add_argument(
        "--individual",
        metavar="NAME",
        help="only this tracked individual (default: all of them as one scene)",
    )
    p.add_argument("--episode", type=int, metavar="I", help="episode I of a file holding several")
    p.add_argument(
        "--out-dir",
        metavar="DIR",
        help="many files: write one JSON per input file, DIR/<name>.json (the folder is made)",
    )
    jobs = "many files: N processes, each loading the model once (default 1)"
    p.add_argument("--jobs", type=_positive, default=1, metavar="N", help=jobs)

    sub.add_parser("models", help="list the available models", description="List the models.")

    e = sub.add_parser(
        "export",
        help="package a training run's best checkpoint as a model file",
        description="Convert a training run (its folder or a Lightning .ckpt) into a packaged "
        "model file that `predict --checkpoint` loads safely.",
    )
    e.add_argument("source", metavar="RUN_DIR_OR_CKPT")
    e.add_argument("--out", metavar="FILE.pt", required=True)

    j = sub.add_parser(
        "join",
        help="join relational model files: planar scenes, projected 3-D, and 3-D input",
        description="Write one relational model file that reads 2-D scenes with a rigid part "
        "(a planar mechanism under any view) with PLANAR's and PROJECTED's weights together "
        "(the mean of their logits, never far below PLANAR's own; crowded scenes with PLANAR's alone) and the others (3-D "
        "motion through one camera) with PROJECTED's; 3-D scenes go to SPATIAL's when given, but a "
        "planar mechanism's (in one plane, with a rigid part), which go to PLANAR's; without "
        "SPATIAL.pt, PLANAR's read every 3-D scene.",
    )
    j.add_argument("planar", metavar="PLANAR.pt")
    j.add_argument("projected", metavar="PROJECTED.pt")
    j.add_argument(
        "--spatial", metavar="SPATIAL.pt", help="weights for 3-D scenes (not planar mechanisms)"
    )
    j.add_argument("--out", metavar="FILE.pt", required=True)
    return parser


def _fail(message: str) -> int:
    print(f"{PREFIX}{message}", file=sys.stderr)
    return EXIT_INPUT


def _reason(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return text[0] if text else type(e).__name__


def _make_folder_of(path: str) -> None:
    """Make the folder `path` goes in, where it does not exist; OSError (one line) where a
    file stands in its way."""
    for parent in Path(path).parents:  # the nearest first
        if parent.exists():
            if not parent.is_dir():
                raise OSError(f"{parent} is a file, not a folder")
            break
    Path(path).parent.mkdir(parents=True, exist_ok=True)


def _predict(args) -> int:
    from structure_learning.inference.files import is_pattern

    if (
        args.out_dir
        or len(args.input) > 1
        or is_pattern(args.input[0])
        or (os.path.isdir(args.input[0]))
    ):
        return _predict_many(args)
    args.input = args.input[0]
    return _predict_one(args)


def _predict_many(args) -> int:
    """Several files, a folder or a glob: one JSON per file into --out-dir, a progress line."""
    import time

    from structure_learning.inference.files import (
        PredictOptions,
        expand_inputs,
        output_paths,
        predict_files,
    )
    from structure_learning.inference.readers import InputError

    if args.out or args.plot:
        return _fail("--out and --plot take one input file; for many, use --out-dir DIR")
    if not args.out_dir:
        return _fail(
            "many inputs (several files, a folder or a pattern) need --out-dir DIR, one JSON per file"
        )
    try:
        files = expand_inputs(args.input)
        outputs = output_paths(files, args.out_dir)
        if os.path.exists(args.out_dir) and not os.path.isdir(args.out_dir):
            raise OSError(f"{args.out_dir} is a file")
        os.makedirs(args.out_dir, exist_ok=True)
    except InputError as e:
        return _fail(str(e))
    except OSError as e:
        return _fail(f"cannot make the folder {args.out_dir}: {_reason(e)}")
    options = PredictOptions(
        model=args.model,
        checkpoint=args.checkpoint,
        threshold=args.threshold,
        format=args.format,
        individual=args.individual,
        episode=args.episode,
    )
    start, count, failed = time.monotonic(), [0], [0]
    tty = sys.stderr.isatty()

    def on_done(path, error, note):
        count[0] += 1
        failed[0] += error is not None
        if tty:  # the progress line, rewritten in place
            print("\r\033[K", end="", file=sys.stderr)
        if error is None:
            print(f"{path}: {note} -> {outputs[path]}", flush=True)
        else:
            print(f"{PREFIX}{path}: {error}", file=sys.stderr, flush=True)
        if tty:
            rate = count[0] / max(time.monotonic() - start, 1e-9)
            left = (len(outputs) - count[0]) / rate
            print(
                f"predict: {count[0]}/{len(outputs)} files, {failed[0]} failed, "
                f"{time.monotonic() - start:.0f} s, about {left:.0f} s left",
                end="",
                file=sys.stderr,
                flush=True,
            )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            predict_files(outputs, options, args.jobs, on_done)
        except InputError as e:
            return _fail(str(e))
    if tty:
        print(file=sys.stderr)
    print(
        f"{count[0] - failed[0]} of {len(outputs)} files written to {args.out_dir} "
        f"in {time.monotonic() - start:.1f} s ({args.jobs} process(es))"
    )
    return EXIT_INPUT if failed[0] else 0


def _predict_one(args) -> int:
    from structure_learning.inference.api import infer_structure
    from structure_learning.inference.plot import plot_structure
    from structure_learning.inference.predictor import load_predictor, prepare_keypoints
    from structure_learning.inference.readers import InputError, read_keypoints

    try:
        # libraries' warnings would break the one-line errors; ours the result carries
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = read_keypoints(args.input, args.format, args.individual, args.episode)
            predictor = load_predictor(model=args.model, checkpoint=args.checkpoint)
            clean, _ = prepare_keypoints(data.keypoints, data.names, predictor.min_frames)
            result = infer_structure(
                data.keypoints, threshold=args.threshold, names=data.names, predictor=predictor
            )
    except InputError as e:
        return _fail(str(e))
    result.object_id = data.object_id
    for message in result.warnings:
        print(f"warning: {message}", file=sys.stderr)
    if args.out:  # its folder is made where it does not exist (and the picture's below)
        source = {"path": data.source, "format": data.format, "n_frames": int(clean.shape[0])}
        try:
            _make_folder_of(args.out)
            Path(args.out).write_text(result.to_json({"input": source}))
        except OSError as e:
            return _fail(f"cannot write {args.out}: {_reason(e)}")
    if args.plot:
        try:
            _make_folder_of(args.plot)
            plot_structure(result, clean, args.plot)
        except (OSError, ValueError) as e:
            return _fail(f"cannot write the picture {args.plot}: {_reason(e)}")
    print(result.summary(warnings=False))  # the warnings went to stderr above
    if args.out:
        print(f"wrote {args.out}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _scores(metrics: dict, threshold) -> str:
    """'test F1 0.982 (precision 0.980, recall 0.983; AP 0.999; 41880 pairs at p >= 0.5)'."""

    def num(key):
        v = metrics.get(key)
        return f"{v:.3f}" if isinstance(v, (int, float)) else "?"

    parts = [f"precision {num('precision')}", f"recall {num('recall')}"]
    extra = [f"AP {num('ap')}"] if "ap" in metrics else []
    pairs = metrics.get("n_pairs")
    cut = f"at p >= {threshold:g}" if isinstance(threshold, (int, float)) else ""
    extra.append(" ".join(x for x in (f"{pairs} pairs" if pairs else "", cut) if x))
    return f"test F1 {num('f1')} ({', '.join(parts)}; {'; '.join(e for e in extra if e)})"


def _packaged_lines(info: dict, sha256: str | None) -> list[str]:
    """What a packaged file's record says: its test figures, on what data, and its command."""
    from structure_learning.inference.packaged import recipe_command, tested_on

    card = info.get("card") or {}
    lines = []
    runs = [("", info.get("train_command", ""), info.get("metrics") or {})]
    for name in ("projected", "spatial"):
        extra = card.get(name)
        if isinstance(extra, dict):
            runs.append((f"{name} weights: ", extra.get("train_command", ""), extra.get("metrics")))
    for label, command, metrics in runs:
        if metrics and metrics.get("f1") is not None:
            where = tested_on(command, card, sha256)
            on = f" on {where}" if where else " (the record does not say on which data)"
            lines.append(f"{label}{_scores(metrics, card.get('threshold'))}{on}")
        else:
            lines.append(f"{label}no test figures in the file's record")
        if command:
            lines.append(f"{'  ' if label else ''}trained by: {recipe_command(command, sha256)}")
    return lines


def _models(args) -> int:
    from structure_learning.inference.predictor import available_models, load_predictor
    from structure_learning.inference.readers import InputError

    pad = " " * 27
    for row in available_models():
        head = f"{row['name']:<16} {row['kind']:<9} "
        if row["kind"] == "physics":
            print(f"{head}{row['role']}".rstrip())
            print(f"{pad}{row['description']}")
            continue
        try:
            predictor = load_predictor(model=row["name"])
        except InputError as e:
            print(f"{row['name']:<16} unusable  {e}")
            continue
        print(f"{head}{row['role']}")
        for line in _packaged_lines(predictor.info, predictor.sha256):
            print(f"{pad}{line}")
    return 0


def _export(args) -> int:
    from structure_learning.inference.packaged import export_run
    from structure_learning.inference.readers import InputError

    try:
        path, sha = export_run(args.source, args.out)
    except InputError as e:
        return _fail(str(e))
    print(f"wrote {path} (sha256 {sha})")
    return 0


def _join(args) -> int:
    from structure_learning.inference.packaged import join_projected
    from structure_learning.inference.readers import InputError

    try:
        path, sha = join_projected(args.planar, args.projected, args.out, args.spatial)
    except InputError as e:
        return _fail(str(e))
    print(f"wrote {path} (sha256 {sha})")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return {"predict": _predict, "models": _models, "export": _export, "join": _join}[
            args.command
        ](args)
    except BrokenPipeError:  # `structure-learning predict ... | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
