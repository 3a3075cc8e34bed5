"""Small generated datasets shared by the arms tests (made once per session, in-process)."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.arms import make


@pytest.fixture(scope="session")
def datasets(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("arms_data")
    return {
        name: make(root / f"{name}.h5", f"dataset={name}")
        for name in (
            "fixed",
            "dynamic",
            "multi_fixed",
            "multi_dynamic",
            "spatial_fixed",
            "spatial_dynamic",
        )
    }
