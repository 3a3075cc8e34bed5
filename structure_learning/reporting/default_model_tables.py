"""The tables of docs/results.md, "The shipped default model", generated from the bench outputs
in docs/results/default_model/ (`STEM_TAG.txt`: what one bench command printed for one model;
the commands and tags are in that folder's README.md), and the listing of the packaged files
in docs/models.md (what `structure-learning models` prints).

    python -m structure_learning.reporting.default_model_tables --write   # into the docs
    python -m structure_learning.reporting.default_model_tables --check   # exit 1 if stale

Each table has one column per model (`COLUMNS`: tag and heading) and one row per measurement;
a cell reads one output file (`files_*`: the table rows of `python -m bench.files`; `views_*`
and `tilts_*`: those of `python -m bench.views`; the others: their `name=value` figures) and
is "-" where that model has no such output. The camera-views table (`TILTS`) has one row per
file, of the shipped model only. A block lies between `<!-- generated:NAME -->` and
`<!-- /generated:NAME -->` as in `docs_tables`.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from structure_learning.reporting.docs_tables import blocks_main

ROOT = Path(__file__).resolve().parents[2]
OUTPUTS = ROOT / "docs" / "results" / "default_model"
DOC = ROOT / "docs" / "results.md"
#: docs/models.md holds the listing of `structure-learning models` (the packaged files' cards)
MODELS_DOC = ROOT / "docs" / "models.md"
#: (tag of the output files, column heading)
COLUMNS = (
    ("before", "before (2026-12-18)"),
    ("short_e", "E and F of 500 batches (5b7ac97)"),
    ("short_f", "F of 500 batches (f32a500)"),
    ("bent_e", "E of bending trunks (08dc105)"),
    ("still_e", "E of still trunks (f8d771f)"),
    ("shipped", "shipped"),
)
MISSING = "-"


class Outputs:
    """The bench outputs of one folder, read once each."""

    def __init__(self, folder: str | Path = OUTPUTS):
        self.folder = Path(folder)
        self._text: dict[str, str | None] = {}

    def text(self, stem: str, tag: str) -> str | None:
        name = f"{stem}_{tag}.txt"
        if name not in self._text:
            path = self.folder / name
            self._text[name] = path.read_text() if path.is_file() else None
        return self._text[name]

    def figures(self, stem: str, tag: str) -> dict[str, str] | None:
        """name=value lines; a structureless output's model prefix (the first of its models
        but `rigidity`) is dropped from its names."""
        text = self.text(stem, tag)
        if text is None:
            return None
        out = {}
        for line in text.splitlines():
            name, eq, value = line.partition("=")
            if eq and " " not in name:
                out[name] = value.strip()
        if stem == "structureless":
            models = [k.split(".")[0] for k in out if "." in k]
            first = next((m for m in models if m != "rigidity"), None)
            out = {k[len(first) + 1 :]: v for k, v in out.items() if k.startswith(f"{first}.")}
        return out

    def sections(self, stem: str, tag: str) -> dict[str, dict[str, str]] | None:
        """The figures of each `== COMMAND` section of an output of several commands (the
        mocap variants), by the words of its command after `python -m bench.mocap FILE`."""
        text = self.text(stem, tag)
        if text is None:
            return None
        out: dict[str, dict[str, str]] = {}
        current = None
        for line in text.splitlines():
            if line.startswith("== "):
                current = " ".join(line[3:].split()[4:])
                out[current] = {}
            elif current is not None:
                name, eq, value = line.partition("=")
                if eq and " " not in name:
                    out[current][name] = value.strip()
        return out

    def files_f1(self, stem: str, tag: str) -> dict[tuple[str, float], float] | None:
        """(file name, noise) -> F1 of a `bench.files` output."""
        text = self.text(stem, tag)
        if text is None:
            return None
        out = {}
        for line in text.splitlines():
            w = line.split()
            if len(w) >= 5 and w[0].endswith(".h5") and _number(w[2]) and _number(w[4]):
                out[(w[0], round(float(w[2]), 4))] = float(w[4])
        return out

    def views_lowest(self, stem: str, tag: str) -> dict[float, float] | None:
        """noise -> the lowest rectified F1 over tilts and perspectives of a `bench.views`
        output."""
        text = self.text(stem, tag)
        if text is None:
            return None
        out: dict[float, float] = {}
        for line in text.splitlines():
            w = line.split()
            if len(w) == 5 and all(_number(x) for x in w):
                noise = round(float(w[0]), 4)
                out[noise] = min(out.get(noise, 1.0), float(w[3]))
        return out


def _number(text: str) -> bool:
    return re.fullmatch(r"-?\d+(\.\d+)?", text) is not None


Cell = Callable[[Outputs, str], str | None]


def files_cell(stem: str, file: str, noises: Sequence[float], digits: int = 4) -> Cell:
    def cell(out: Outputs, tag: str) -> str | None:
        f1 = out.files_f1(stem, tag)
        if f1 is None or any((file, n) not in f1 for n in noises):
            return None
        return " / ".join(f"{f1[(file, n)]:.{digits}f}" for n in noises)

    return cell


def views_cell(stem: str, noises: Sequence[float]) -> Cell:
    def cell(out: Outputs, tag: str) -> str | None:
        low = out.views_lowest(stem, tag)
        if low is None or any(n not in low for n in noises):
            return None
        return " / ".join(f"{low[n]:.4f}" for n in noises)

    return cell


def figure_cell(stem: str, names: Sequence[str], fmt: str = "{}") -> Cell:
    def cell(out: Outputs, tag: str) -> str | None:
        fig = out.figures(stem, tag)
        if fig is None or any(n not in fig for n in names):
            return None
        return " / ".join(fmt.format(float(fig[n])) for n in names)

    return cell


def mocap_cell(view: str, stem: str = "mocap") -> Cell:
    """clean / 1 % noise F1, in brackets without the rigid non-links, of a `bench.mocap` output
    (`mocap`: the walk; `mocap_people`: generated people)."""

    def cell(out: Outputs, tag: str) -> str | None:
        fig = out.figures(stem, tag)
        names = [f"f1_{view}{s}" for s in ("", "_noisy")]
        if fig is None or any(n not in fig for n in names):
            return None
        f1 = " / ".join(f"{float(fig[n]):.3f}" for n in names)
        kept = [fig.get(f"{n}_rigid_excluded") for n in names]
        if None in kept:
            return f1
        return f1 + " (" + " / ".join(f"{float(k):.3f}" for k in kept) + ")"

    return cell


def variant_cell(variant: str, view: str) -> Cell:
    """clean / 1 % noise F1 of one view of the walk under one variant of `bench.mocap`."""

    def cell(out: Outputs, tag: str) -> str | None:
        fig = (out.sections("mocap_variants", tag) or {}).get(variant)
        names = [f"f1_{view}{s}" for s in ("", "_noisy")]
        if fig is None or any(n not in fig for n in names):
            return None
        return " / ".join(f"{float(fig[n]):.3f}" for n in names)

    return cell


def structureless_cell(kind: str, f1: bool = False) -> Cell:
    """false links per scene, 2-D / 3-D (and the F1 of a kind with links)."""

    def cell(out: Outputs, tag: str) -> str | None:
        fig = out.figures("structureless", tag)
        names = [f"{kind}_{d}d.false_links" for d in (2, 3)]
        if fig is None or any(n not in fig for n in names):
            return None
        text = " / ".join(f"{float(fig[n]):g}" for n in names)
        scores = [fig.get(f"{kind}_{d}d.f1") for d in (2, 3)]
        if f1 and None not in scores:
            text += " (" + " / ".join(f"{float(s):.3f}" for s in scores) + ")"
        return text

    return cell


def mean_nolinks(out: Outputs, tag: str) -> str | None:
    fig = out.figures("structureless", tag)
    if fig is None or "false_links_nolinks" not in fig:
        return None
    return f"{float(fig['false_links_nolinks']):.2f}"


TABLES: dict[str, tuple[str, list[tuple[str, Cell]]]] = {
    "default-model-files": (
        "input (F1, noise 0 / 1 / 3 % where three)",
        [
            ("`fixed.h5`, 2-D (0 / 1 %)", files_cell("files", "fixed.h5", (0.0, 0.01))),
            ("`dynamic.h5`, 2-D (0 / 1 %)", files_cell("files", "dynamic.h5", (0.0, 0.01))),
            ("`fixed.h5` through tilted cameras, lowest (0 %)", views_cell("views", (0.0,))),
            (
                "`dynamic.h5` through tilted cameras, lowest (1 / 3 %)",
                views_cell("views_dynamic", (0.01, 0.03)),
            ),
            (
                "spatial arms through one camera (`spatial_fixed_tilted_s3.h5`, 0 / 1 %)",
                files_cell("files_spatial", "spatial_fixed_tilted_s3.h5", (0.0, 0.01)),
            ),
            (
                "sliding spatial arms through one camera (`spatial_dynamic_tilted.h5`, 0 / 1 %)",
                files_cell("files_spatial", "spatial_dynamic_tilted.h5", (0.0, 0.01)),
            ),
            (
                "people through one camera, held out (`humans_camera_s9.h5`, 0 / 1 %)",
                files_cell("files_humans", "humans_camera_s9.h5", (0.0, 0.01), 3),
            ),
            (
                "the same people with a shoulder girdle that keeps still "
                "(`humans_still_camera_s9.h5`, 0 / 1 %)",
                files_cell("files_humans", "humans_still_camera_s9.h5", (0.0, 0.01), 3),
            ),
            (
                "the same people making big moves (`humans_moves_camera_s9.h5`, 0 / 1 %)",
                files_cell("files_humans", "humans_moves_camera_s9.h5", (0.0, 0.01), 3),
            ),
            (
                "the same people with a spine and collar bones that keep still "
                "(`humans_stiff_camera_s9.h5`, 0 / 1 %)",
                files_cell("files_humans", "humans_stiff_camera_s9.h5", (0.0, 0.01), 3),
            ),
            (
                "`fixed.h5` as 3-D keypoints",
                files_cell("files_lifted", "fixed.h5", (0.0, 0.01, 0.03)),
            ),
            (
                "`dynamic.h5` as 3-D keypoints",
                files_cell("files_lifted", "dynamic.h5", (0.0, 0.01, 0.03)),
            ),
            (
                "spatial arms in 3-D (`spatial_fixed.h5`)",
                files_cell("files_3d", "spatial_fixed.h5", (0.0, 0.01, 0.03)),
            ),
            (
                "sliding spatial arms in 3-D (`spatial_dynamic.h5`)",
                files_cell("files_3d", "spatial_dynamic.h5", (0.0, 0.01, 0.03)),
            ),
            (
                "walking bodies in 3-D (`bodies_s7.h5`, 40 scenes)",
                files_cell("files_3d", "bodies_s7.h5", (0.0, 0.01, 0.03)),
            ),
            (
                "crowded chains (`bench.chains`), false links",
                figure_cell("chains", ("crowded_false",), "{:.0f}"),
            ),
        ],
    ),
    "default-model-mocap": (
        "the walk (F1 clean / 1 % noise; without rigid non-links)",
        [
            ("3-D joint positions", mocap_cell("3d")),
            ("front view", mocap_cell("front")),
            ("side view", mocap_cell("side")),
            ("30° tilted, perspective 0.3", mocap_cell("tilt30")),
        ],
    ),
    "default-model-people": (
        "generated people, the walk's views (F1 clean / 1 % noise; without rigid non-links)",
        [
            (prefix + label, mocap_cell(view, stem))
            for stem, prefix in (
                ("mocap_people", ""),
                ("mocap_people_still", "spine and collar bones still, "),
                ("mocap_people_low", "still, thorax low on the chest, "),
                ("mocap_people_pelvis", "pelvis high above the hips, "),
            )
            for view, label in (
                ("3d", "3-D joint positions"),
                ("front", "front view"),
                ("side", "side view"),
                ("tilt30", "30° tilted, perspective 0.3"),
            )  # fmt: skip
        ],
    ),
    "default-model-mocap-variants": (
        "clips of the walk, view (F1 clean / 1 % noise)",
        [
            (f"`{variant}`, {label}", variant_cell(variant, view))
            for variant in ("--frames 100", "--frames 400", "--fps 60")
            for view, label in (
                ("3d", "3-D"),
                ("front", "front"),
                ("side", "side"),
                ("tilt30", "tilted"),
            )  # fmt: skip
        ],
    ),
    "default-model-structureless": (
        "scene (false links per scene, 2-D / 3-D)",
        [
            ("i.i.d. noise", structureless_cell("iid_noise")),
            ("random walks", structureless_cell("random_walks")),
            ("smooth independent paths", structureless_cell("smooth_paths")),
            ("still points, 1 % jitter (a warning, no link)", structureless_cell("still_points")),
            ("single joints of different arms", structureless_cell("single_keypoints")),
            ("mean of the kinds above, 2-D and 3-D", mean_nolinks),
            ("three independent rigid bars (F1)", structureless_cell("rigid_bars", True)),
            ("bodies of 2-3 keypoints (F1)", structureless_cell("rigid_bodies", True)),
        ],
    ),
    "default-model-calibration": (
        "set (expected calibration error)",
        [
            (name, figure_cell("calibration", (f"ece_{key}",), "{:.4f}"))
            for name, key in (
                ("planar arms", "planar"),
                ("spatial arms", "spatial"),
                ("bodies through one camera", "bodies"),
                ("independent movers", "movers"),
                ("all sets pooled", "all"),
            )
        ],
    ),
}


def table_md(first: str, rows: list[tuple[str, Cell]], out: Outputs) -> list[str]:
    lines = [
        "| " + " | ".join([first] + [head for _, head in COLUMNS]) + " |",
        "|" + "---|" * (len(COLUMNS) + 1),
    ]
    for label, cell in rows:
        values = [cell(out, tag) or MISSING for tag, _ in COLUMNS]
        lines.append("| " + " | ".join([label] + values) + " |")
    return lines


#: (stem of the shipped file's output, row label) of the camera-views table: `bench.views` on
#: each file at tilts 0-60 deg, perspectives 0 and 0.3, noise 0, 1 and 3 % (with its figure)
TILTS = (
    ("tilts_fixed", "`fixed.h5` (planar)"),
    ("tilts_dynamic", "`dynamic.h5` (planar, sliding links)"),
    ("tilts_spatial_fixed", "`spatial_fixed.h5` (3-D arms through one camera)"),
)
TILT_NOISES = (0.0, 0.01, 0.03)


def tilts_md(out: Outputs, tag: str = "shipped") -> list[str]:
    """One row per file of the shipped model's `bench.views` outputs: its lowest F1 with and
    without the rectification, the time ratio and the lowest rectified F1 at each noise."""
    lines = [
        "| file | `f1_rectify_min` | `f1_plane_min` | `time_ratio` | rectified F1, noise "
        + " / ".join(f"{100 * n:g}" for n in TILT_NOISES)
        + " %, lowest over tilts and perspectives |",
        "|---|---|---|---|---|",
    ]
    for stem, label in TILTS:
        fig = out.figures(stem, tag) or {}
        low = views_cell(stem, TILT_NOISES)(out, tag) or MISSING
        values = [fig.get(k, MISSING) for k in ("f1_rectify_min", "f1_plane_min", "time_ratio")]
        lines.append("| " + " | ".join([label, *values, low]) + " |")
    return lines


def models_listing() -> list[str]:
    """What `structure-learning models` prints for the packaged files, as a code block."""
    import contextlib
    import io

    from structure_learning.inference.cli import main as cli_main

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        cli_main(["models"])
    return ["```", *text.getvalue().rstrip("\n").splitlines(), "```"]


def blocks(folder: str | Path = OUTPUTS) -> dict[str, list[str]]:
    out = Outputs(folder)
    tables = {name: table_md(first, rows, out) for name, (first, rows) in TABLES.items()}
    return {**tables, "default-model-tilts": tilts_md(out), "models-listing": models_listing()}


def main(argv: Sequence[str] | None = None) -> int:
    return blocks_main(
        argv,
        "structure_learning.reporting.default_model_tables",
        __doc__,
        OUTPUTS,
        "bench outputs",
        blocks,
        (DOC, MODELS_DOC),
        "`python -m structure_learning.reporting.default_model_tables --write`",
    )


if __name__ == "__main__":
    sys.exit(main())
