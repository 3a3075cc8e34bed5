"""The GL backend MuJoCo renders with, chosen in one place, before anything imports mujoco.

MuJoCo reads `MUJOCO_GL` once, when it is first imported, and a backend that cannot start (GLFW
without a display) aborts the process instead of raising. So `choose_backend` runs when `arms`
is imported (and from the test suite's root conftest), and `render_problem` tries a render in a
child process, where an abort costs nothing.

    choose_backend() -> str      MUJOCO_GL as set by the user, else osmesa / egl / glfw
    render_problem() -> str|None None where MuJoCo renders here, else why not (one line)
"""

from __future__ import annotations

import ctypes.util
import functools
import os
import subprocess
import sys

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 8, 8)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "r.render()\n"
)


def choose_backend() -> str:
    """Set `MUJOCO_GL` where the user has not: a display keeps GLFW (MuJoCo's own default);
    without one, OSMesa (offscreen on the CPU) where libOSMesa is installed, else EGL (a GPU).
    Returns the backend in force."""
    if os.environ.get("MUJOCO_GL"):
        return os.environ["MUJOCO_GL"]
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return "glfw"
    for backend, lib in (("osmesa", "OSMesa"), ("egl", "EGL")):
        if ctypes.util.find_library(lib):
            os.environ["MUJOCO_GL"] = backend
            return backend
    os.environ["MUJOCO_GL"] = "osmesa"  # fails in Python (no library), where GLFW would abort
    return "osmesa"


@functools.lru_cache(maxsize=1)
def render_problem() -> str | None:
    """None where MuJoCo can render with the chosen backend, else a one-line reason."""
    backend = choose_backend()
    try:
        r = subprocess.run(
            [sys.executable, "-c", _PROBE],
            env={**os.environ, "MUJOCO_GL": backend},
            capture_output=True,
            text=True,
            timeout=60,
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"MuJoCo could not render with MUJOCO_GL={backend}: {err}"
    if r.returncode == 0:
        return None
    lines = [x for x in (r.stderr or "").strip().splitlines() if x.strip()]
    why = lines[-1] if lines else f"exit code {r.returncode}"
    hint = " (apt-get install libosmesa6, or `make gl`)" if backend == "osmesa" else ""
    return f"MuJoCo cannot render with MUJOCO_GL={backend}{hint}: {why}"
