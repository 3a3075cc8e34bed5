"""The reporting commands run as `python -m structure_learning.reporting.NAME` and say so."""

from __future__ import annotations

import importlib.util
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("name", ["report", "robustness", "demo"])
def test_each_reporting_module_is_a_command_named_in_its_help(name, monkeypatch, capsys):
    module = f"structure_learning.reporting.{name}"
    monkeypatch.setattr(sys, "argv", [module, "--help"])
    with pytest.raises(SystemExit) as done:  # as `python -m` runs it: its __main__ block
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: python -m {module} ")


@pytest.mark.parametrize("old", ["report", "evaluate", "demo"])
def test_the_old_top_level_commands_are_gone(old):
    assert importlib.util.find_spec(f"structure_learning.{old}") is None


def test_the_makefile_calls_the_reporting_commands():
    makefile = (ROOT / "Makefile").read_text()
    for name in ("report", "robustness", "demo"):
        assert f"-m structure_learning.reporting.{name} " in makefile
    for old in ("report", "evaluate", "demo"):
        assert f"-m structure_learning.{old} " not in makefile
