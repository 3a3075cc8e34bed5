"""`make demo` end to end on a tiny scale: dataset, two models, report with its pictures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.slow
def test_report_demo_runs_end_to_end(tmp_path: Path):
    out = tmp_path / "demo"
    cmd = [
        sys.executable,
        "-m",
        "structure_learning.reporting.demo",
        "--episodes-per-structure",
        "2",
        "--data-dir",
        str(tmp_path / "data"),
        "--out",
        str(out),
        "++trainer.fast_dev_run=true",
    ]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert f"report:  {out / 'results.md'}" in done.stdout
    md = (out / "results.md").read_text()
    assert "| transformer | fixed |" in md and "| lstm_freq_jerk | fixed |" in md
    assert "figures/samples_unseen_fixed.png" in md
    assert (out / "figures" / "samples_unseen_fixed.png").is_file()
