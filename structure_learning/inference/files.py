"""Many keypoint files through one model: `structure-learning predict FOLDER|GLOB|FILES --out-dir`.

    expand_inputs(["runs/", "more/*.npz"]) -> sorted keypoint files (InputError if none)
    output_paths(files, out_dir) -> one DIR/<stem>.json per file (InputError on a clash)
    predict_files(files, outputs, options, jobs=N, on_done=callback) -> {file: error or None}

Each worker process loads the model once and takes files one after another; a file with bad
input gets its one-line error and the others go on. With `jobs` > 1 each worker runs torch on
one thread, so N workers use N cores.
"""

from __future__ import annotations

import glob
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from structure_learning.inference.readers import InputError

#: extensions a folder is searched for (the readers of `structure_learning.inference.readers`)
KEYPOINT_EXTENSIONS = (".npz", ".npy", ".csv", ".h5", ".hdf5", ".slp")


@dataclass(frozen=True)
class PredictOptions:
    """What `structure-learning predict` passes on for every file."""

    model: str | None = None
    checkpoint: str | None = None
    threshold: float = 0.5
    format: str = "auto"
    individual: str | None = None
    episode: int | None = None


def is_pattern(text: str) -> bool:
    return any(c in text for c in "*?[")


def expand_inputs(inputs: list[str]) -> list[Path]:
    """Files named by `inputs`: files as they are, folders' keypoint files (not recursive),
    glob patterns (`**` recursive) expanded; sorted, each once."""
    files: list[Path] = []
    for item in inputs:
        if is_pattern(item):
            hits = [Path(p) for p in glob.glob(item, recursive=True) if Path(p).is_file()]
            if not hits:
                raise InputError(f"no file matches '{item}'")
            files += hits
        elif Path(item).is_dir():
            hits = [p for p in Path(item).iterdir() if p.suffix.lower() in KEYPOINT_EXTENSIONS]
            if not hits:
                known = ", ".join(KEYPOINT_EXTENSIONS)
                raise InputError(f"folder {item} holds no keypoint file ({known})")
            files += hits
        else:
            files.append(Path(item))  # a missing file is reported with the others' results
    return sorted(set(files))


def output_paths(files: list[Path], out_dir: str | os.PathLike) -> dict[Path, Path]:
    """DIR/<stem>.json for each file; two inputs of one stem would overwrite each other."""
    out: dict[Path, Path] = {}
    seen: dict[Path, Path] = {}
    for f in files:
        target = Path(out_dir) / f"{f.stem}.json"
        if target in seen:
            raise InputError(
                f"{seen[target]} and {f} would both write {target}; give them different names"
            )
        seen[target] = f
        out[f] = target
    return out


_PREDICTOR = None  # the model of this worker process, loaded once


def _load(options: PredictOptions, threads: int | None) -> None:
    global _PREDICTOR
    if threads is not None:
        import torch

        torch.set_num_threads(threads)
    from structure_learning.inference.predictor import load_predictor

    _PREDICTOR = load_predictor(model=options.model, checkpoint=options.checkpoint)


def predict_one(path: Path, target: Path, options: PredictOptions) -> tuple[str | None, str]:
    """Infer one file's structure and write its JSON: (error or None, a short note)."""
    import warnings

    from structure_learning.inference.api import infer_structure
    from structure_learning.inference.predictor import prepare_keypoints
    from structure_learning.inference.readers import read_keypoints

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = read_keypoints(path, options.format, options.individual, options.episode)
            clean, _ = prepare_keypoints(data.keypoints, data.names, _PREDICTOR.min_frames)
            result = infer_structure(
                data.keypoints, threshold=options.threshold, names=data.names, predictor=_PREDICTOR
            )
    except InputError as e:
        return str(e), ""
    result.object_id = data.object_id
    source = {"path": data.source, "format": data.format, "n_frames": int(clean.shape[0])}
    try:
        target.write_text(result.to_json({"input": source}))
    except OSError as e:
        return f"cannot write {target}: {str(e).splitlines()[0]}", ""
    notes = f", {len(result.warnings)} warning(s)" if result.warnings else ""
    return None, f"{len(result.names)} keypoints, {len(result.edges)} links{notes}"


def _work(path: Path, target: Path, options: PredictOptions):
    return (path, *predict_one(path, target, options))


def predict_files(
    outputs: dict[Path, Path], options: PredictOptions, jobs: int = 1, on_done=None
) -> dict[Path, str | None]:
    """Run every file of `outputs` (input -> JSON path) in `jobs` processes; `on_done(path,
    error, note)` after each. Returns {input: its one-line error, or None}. The model is
    loaded before any file is read, so a bad --model or --checkpoint fails once (InputError)."""
    errors: dict[Path, str | None] = {}

    def done(path, error, note):
        errors[path] = error
        if on_done is not None:
            on_done(path, error, note)

    if jobs <= 1 or len(outputs) == 1:
        _load(options, None)
        for path, target in outputs.items():
            done(path, *predict_one(path, target, options))
        return errors
    _load(options, None)  # in this process too: a bad model fails here, once
    import multiprocessing

    context = multiprocessing.get_context("spawn")  # no forked torch thread pools
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(outputs)),
        mp_context=context,
        initializer=_load,
        initargs=(options, 1),
    ) as pool:
        futures = [pool.submit(_work, p, t, options) for p, t in outputs.items()]
        for future in as_completed(futures):
            done(*future.result())
    return errors
