"""Suite-wide: MuJoCo's GL backend before any test imports mujoco; gpu skips; the skip count."""

import os
import time

import pytest

import structure_learning.training  # noqa: F401  (the structured configs every compose reads)
from arms.gl import choose_backend

choose_backend()  # MuJoCo reads MUJOCO_GL once, at its first import (arms/gl.py)

_START = time.perf_counter()


def pytest_collection_modifyitems(config, items):
    """Skip `gpu` tests where CUDA is absent, so one suite runs everywhere."""
    try:
        import torch

        has_cuda = torch.cuda.is_available()
    except ImportError:
        has_cuda = False
    if has_cuda:
        return
    skip = pytest.mark.skip(reason="needs CUDA")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


def _other_skips(stats) -> int:
    return sum(1 for r in stats.get("skipped", []) if "gpu" not in getattr(r, "keywords", {}))


def pytest_sessionfinish(session, exitstatus):
    """With STRICT_SKIPS=1 (CI), a skip for any reason but a missing GPU fails the run."""
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    if os.environ.get("STRICT_SKIPS") == "1" and reporter and _other_skips(reporter.stats):
        session.exitstatus = 1


def pytest_terminal_summary(terminalreporter):
    """One line with the skip count: on a CPU machine only the `gpu` tests may skip, so any
    other skip (a missing extra, say) is a test that cannot fail, and shows here."""
    skipped = terminalreporter.stats.get("skipped", [])
    other = _other_skips(terminalreporter.stats)
    gpu = len(skipped) - other
    line = f"skipped: {len(skipped)} ({gpu} marked gpu, {other} other)"
    if other and os.environ.get("STRICT_SKIPS") == "1":
        line += ": STRICT_SKIPS=1 allows gpu skips only"
    terminalreporter.write_line(line, red=other > 0, green=other == 0)
    terminalreporter.write_line(f"suite wall time: {time.perf_counter() - _START:.0f} s")
