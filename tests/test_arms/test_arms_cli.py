"""The command line: list, bad input (exit 2, one line), render, merge."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "arms", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def run_main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """`python -m arms ARGS` in this process (faster than a subprocess)."""
    from arms.__main__ import main

    monkeypatch.setattr(sys, "argv", ["arms", *args])
    code = 0
    try:
        main()
    except SystemExit as err:
        code = int(err.code or 0)
    out, err_ = capsys.readouterr()
    return code, out, err_


def test_list_prints_family_substructure_links_keypoints(monkeypatch, capsys):
    code, out, _ = run_main(monkeypatch, capsys, "list")
    assert code == 0
    lines = out.strip().splitlines()
    pat = re.compile(r"^([a-z0-9_]+)/([a-z_]+) (\d+) (\d+)$")
    assert all(pat.match(line) for line in lines), lines[:3]
    rows = [pat.match(line).groups() for line in lines]
    assert ("chain3", "tip", "3", "4") in rows
    assert ("parallel5", "fork", "5", "10") in rows
    assert len({f for f, *_ in rows}) >= 8 and len(rows) >= 32


BAD = [
    (["dataset=nope"], "unknown dataset"),
    (["T=8"], "T=8"),
    (["episodes_per_structure=0"], "episodes_per_structure"),
    (["link_length.min=-0.1"], "link lengths must be positive"),
    (["out=/proc/arms_test/x.h5"], "cannot write"),
    (["shard=5/2"], "shard"),
    (["no_such_key=1"], "no_such_key"),
    (["free_base=maybe"], "free_base"),
    (["base_motion.amplitude=-1"], "base_motion"),
    (["camera=tilted", "camera.tilt=[0,95]"], "camera.tilt"),
    (["camera.enabled=true", "camera.perspective=[0,1.5]"], "camera.perspective"),
    (["camera.enabled=true", "camera.roll=[10,5]"], "camera.roll"),
    (["camera=nope"], "camera"),
]


@pytest.mark.parametrize("args,needle", BAD)
def test_bad_input_exits_2_with_one_line(monkeypatch, capsys, tmp_path, args, needle):
    code, out, err = run_main(monkeypatch, capsys, *args, f"paths.data_dir={tmp_path}")
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert "Traceback" not in err


def test_existing_output_needs_overwrite(tmp_path):
    out = tmp_path / "x.h5"
    out.write_text("not a dataset")
    r = run_cli("dataset=fixed", f"out={out}")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"error: {out} exists; pass overwrite=true to replace it"
    ]
    assert out.read_text() == "not a dataset"


def test_render_png_and_gif(datasets, tmp_path, monkeypatch, capsys):
    png = tmp_path / "e.png"
    code, out, _ = run_main(
        monkeypatch,
        capsys,
        "render",
        str(datasets["multi_fixed"]),
        "--episode",
        "1",
        "--out",
        str(png),
        "--size",
        "96",
        "--backend",
        "matplotlib",
    )
    assert code == 0 and png.stat().st_size > 1000 and "matplotlib" in out
    from PIL import Image

    assert Image.open(png).size[0] > 3 * 96  # four panels side by side
    gif = tmp_path / "e.gif"
    code, _, _ = run_main(
        monkeypatch,
        capsys,
        "render",
        str(datasets["fixed"]),
        "--out",
        str(gif),
        "--size",
        "64",
        "--backend",
        "matplotlib",
    )
    assert code == 0 and Image.open(gif).n_frames == 20
    code, _, err = run_main(
        monkeypatch, capsys, "render", str(datasets["fixed"]), "--episode", "999", "--out", str(png)
    )
    assert code == 2 and "out of range" in err


def test_render_with_mujoco(datasets, tmp_path):
    """MuJoCo's renderer where it can render here; where no GL exists it falls back."""
    from arms.gl import render_problem

    png = tmp_path / "m.png"
    r = run_cli(
        "render", str(datasets["fixed"]), "--episode", "0", "--out", str(png), "--size", "64"
    )
    assert r.returncode == 0, r.stderr
    assert png.exists()
    assert ("(matplotlib)" if render_problem() else "(mujoco)") in r.stdout


def test_help_lists_the_generator_groups_only():
    r = run_cli("--help")
    assert r.returncode == 0, r.stderr
    groups = r.stdout.split("== Configuration groups ==")[1].split("== Config ==")[0]
    rows = [line for line in groups.splitlines()[2:] if line.strip()]
    assert rows == [
        f"{g}: " + ", ".join(sorted(p.stem for p in (ROOT / "conf" / g).glob("*.yaml")))
        for g in ("dataset", "camera")
    ]
    assert r.stdout.startswith("python -m arms is powered by Hydra.")


def test_combine_joins_files_and_their_splits(datasets, tmp_path, monkeypatch, capsys):
    from arms.schema import read_episodes

    out = tmp_path / "both.h5"
    rc, stdout, _ = run_main(
        monkeypatch, capsys, "combine", str(datasets["fixed"]), str(datasets["spatial_fixed"]),
        f"out={out}",
    )  # fmt: skip
    assert rc == 2  # planar and 3-D keypoints do not combine
    rc, stdout, err = run_main(
        monkeypatch, capsys, "combine", str(datasets["fixed"]), str(datasets["multi_dynamic"]),
        f"out={out}",
    )  # fmt: skip
    assert rc == 0, err
    a, b, both = (read_episodes(p) for p in (datasets["fixed"], datasets["multi_dynamic"], out))
    assert len(both) == len(a) + len(b)
    k = both["keypoints"].shape[2]
    assert k == max(a["keypoints"].shape[2], b["keypoints"].shape[2])
    n = len(a)
    np.testing.assert_array_equal(both["adjacency"][n:], b["adjacency"])
    np.testing.assert_array_equal(
        both["keypoints"][:n, :, : a["keypoints"].shape[2]], a["keypoints"]
    )
    assert np.isnan(both["keypoints"][:n, :, a["keypoints"].shape[2] :]).all()
    for split in set(a.splits) & set(b.splits):
        for part in ("train", "val", "test"):
            expected = np.concatenate([a.split(split, part), b.split(split, part) + n])
            np.testing.assert_array_equal(both.split(split, part), expected)


def test_combine_lifts_planar_files_into_the_plane_of_spatial_ones(
    datasets, tmp_path, monkeypatch, capsys
):
    """lift=true: a planar file joins a 3-D one as x-y-z keypoints with z = 0 (NaN kept)."""
    from arms.schema import read_episodes

    out = tmp_path / "lifted.h5"
    rc, _, err = run_main(
        monkeypatch, capsys, "combine", str(datasets["fixed"]), str(datasets["spatial_fixed"]),
        f"out={out}", "lift=true",
    )  # fmt: skip
    assert rc == 0, err
    a, b, both = (read_episodes(p) for p in (datasets["fixed"], datasets["spatial_fixed"], out))
    assert both.attrs["dim"] == 3 and both["keypoints"].shape[-1] == 3
    n, k = len(a), a["keypoints"].shape[2]
    np.testing.assert_array_equal(both["keypoints"][:n, :, :k, :2], a["keypoints"])
    z = both["keypoints"][:n, :, :k, 2]
    assert np.array_equal(np.isnan(z), np.isnan(a["keypoints"][..., 0])) and np.nanmax(abs(z)) == 0
    kb = b["keypoints"].shape[2]
    np.testing.assert_array_equal(both["keypoints"][n:, :, :kb], b["keypoints"])
