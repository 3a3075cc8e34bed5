"""The GL backend is chosen once, before mujoco is imported; a backend that cannot start is a
reason to skip or to fall back, never an abort of the process."""

from __future__ import annotations

import os
import subprocess
import sys

from arms.gl import choose_backend


def test_the_suite_has_a_backend_before_mujoco_is_imported():
    assert os.environ.get("MUJOCO_GL") == choose_backend()


def _child(code: str, backend: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = backend
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)


def test_a_backend_that_cannot_start_is_a_reason_not_an_abort():
    r = _child("from arms.gl import render_problem; print(render_problem())", "glfw")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("MuJoCo cannot render with MUJOCO_GL=glfw")


def test_render_falls_back_to_matplotlib_where_mujoco_cannot_render(datasets, tmp_path):
    code = (
        "from arms.render import render_episode\n"
        f"out, used = render_episode({str(datasets['fixed'])!r}, 0, {str(tmp_path / 'a.png')!r},"
        " size=32)\n"
        "print(used)\n"
    )
    r = _child(code, "glfw")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "matplotlib" and (tmp_path / "a.png").exists()
