"""The bench scripts: each says in its first lines how it is run, answers --help, and every
path or bench name its text gives exists."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = [
    "bench.generator",
    "bench.train",
    "bench.predict",
    "bench.relational",
    "bench.scale",
    "bench.chains",
    "bench.synthetic",
    "bench.files",
    "bench.views",
    "bench.diagnostics.errors",
    "bench.diagnostics.sparse_check",
    "bench.diagnostics.view_objective",
]
#: first folders of the repository's own paths; data/, outputs/, multirun/ and reports/ are
#: made by its commands, not kept in it
TRACKED = {"arms", "bench", "conf", "docs", "mjcf_templates", "structure_learning", "tests"}
PATH = re.compile(r"(?<![\w./-])((?:[A-Za-z_][\w.-]*/)+[\w.-]*)")
BENCH_NAME = re.compile(r"(?<![\w./-])(bench(?:\.\w+)+)")


@pytest.mark.parametrize("name", SCRIPTS)
def test_a_script_says_how_it_is_run_and_answers_help(name, capsys):
    module = importlib.import_module(name)
    assert f"python -m {name}" in "\n".join(module.__doc__.splitlines()[:4])
    with pytest.raises(SystemExit) as done:
        module.main(["--help"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: {name}")


def _texts():
    return [(p, p.read_text()) for p in sorted((ROOT / "bench").rglob("*.py"))]


def test_every_path_the_bench_files_name_exists():
    named = {
        (p.relative_to(ROOT), m.rstrip(".,:;)`'\""))
        for p, text in _texts()
        for m in PATH.findall(text)
    }
    missing = [f"{src}: {p}" for src, p in named if p.split("/")[0] in TRACKED]
    missing = [m for m in missing if not (ROOT / m.split(": ")[1]).exists()]
    assert not missing


def test_every_bench_name_the_bench_files_give_exists():
    missing = []
    for src, text in _texts():
        for name in set(BENCH_NAME.findall(text)):
            parts = name.rstrip(".").split(".")
            if any(part.isupper() for part in parts):  # a placeholder: bench.NAME
                continue
            for n in range(len(parts), 0, -1):  # the longest importable module, then attributes
                try:
                    obj = importlib.import_module(".".join(parts[:n]))
                except ImportError:
                    continue
                for attr in parts[n:]:
                    obj = getattr(obj, attr, None)
                if obj is None:
                    missing.append(f"{src.relative_to(ROOT)}: {name}")
                break
            else:
                missing.append(f"{src.relative_to(ROOT)}: {name}")
    assert not missing
