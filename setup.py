"""One build step beyond pyproject.toml: the wheel carries the top-level `conf/` and
`mjcf_templates/` (their one source in this repository) inside the `arms` package, where
`arms.shared_dir` finds them once installed. An editable install reads them in place."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SHARED = ("conf", "mjcf_templates")


class BuildPyWithShared(build_py):
    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for name in SHARED:
            shutil.copytree(
                Path(name),
                Path(self.build_lib) / "arms" / name,
                dirs_exist_ok=True,
                ignore=shutil.ignore_patterns("__pycache__", "*.pyc"),
            )


setup(cmdclass={"build_py": BuildPyWithShared})
