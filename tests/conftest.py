import pytest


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


def pytest_terminal_summary(terminalreporter):
    """One line with the skip count: on a CPU machine only the `gpu` tests may skip, so any
    other skip (a missing extra, say) is a test that cannot fail, and shows here."""
    skipped = terminalreporter.stats.get("skipped", [])
    gpu = sum(1 for r in skipped if "gpu" in getattr(r, "keywords", {}))
    other = len(skipped) - gpu
    line = f"skipped: {len(skipped)} ({gpu} marked gpu, {other} other)"
    terminalreporter.write_line(line, red=other > 0, green=other == 0)
