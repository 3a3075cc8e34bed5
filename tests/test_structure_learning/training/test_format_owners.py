"""Each file format has one reader and writer (docs/CONTRACTS.md): no module of arms/,
structure_learning/ or bench/ opens an HDF5 file with h5py except the format's owner."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SCANNED = ("arms", "structure_learning", "bench")

#: the modules that open HDF5 files, and the format each one owns
OPENS_HDF5 = {
    "arms/schema.py": "dataset files (write_episodes, read_episodes, read_arrays, read_episode)",
    "structure_learning/training/runs.py": "a run's predictions.h5 (write/read_predictions)",
    # a third format: people's own keypoint files (DeepLabCut, SLEAP, plain `keypoints`)
    "structure_learning/inference/readers.py": "users' own HDF5 keypoint files",
}
#: modules that import h5py without opening a file
IMPORTS_H5PY = {
    "arms/dataset.py": "records h5py's version in a dataset file's attrs",
}


def h5py_uses(source: str) -> tuple[list[int], list[int]]:
    """(lines importing h5py, lines calling `<h5py>.File(` or a `File` imported from h5py)."""
    tree = ast.parse(source)
    imports, opens = [], []
    modules, files = {"h5py"}, set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "h5py":
                    imports.append(node.lineno)
                    modules.add(alias.asname or "h5py")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "h5py":
            imports.append(node.lineno)
            files |= {a.asname or a.name for a in node.names if a.name == "File"}
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if (
            isinstance(f, ast.Attribute)
            and f.attr == "File"
            and isinstance(f.value, ast.Name)
            and f.value.id in modules
        ) or (isinstance(f, ast.Name) and f.id in files):
            opens.append(node.lineno)
    return imports, opens


def test_the_checker_finds_every_way_of_opening_a_file():
    source = (
        "import h5py\nimport h5py as h\nfrom h5py import File as F\n"
        "h5py.File('a.h5')\nh.File('b.h5', 'r')\nF('c.h5')\nh5py.string_dtype()\n"
    )
    assert h5py_uses(source) == ([1, 2, 3], [4, 5, 6])
    assert h5py_uses("import numpy as np\nnp.load('a.npz')\n") == ([], [])


def test_only_the_owning_modules_open_hdf5_files():
    found = []
    for room in SCANNED:
        for path in sorted((ROOT / room).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            imports, opens = h5py_uses(path.read_text())
            if opens and rel not in OPENS_HDF5:
                found.append(f"{rel}:{opens[0]} opens an HDF5 file with h5py")
            elif imports and rel not in OPENS_HDF5 and rel not in IMPORTS_H5PY:
                found.append(f"{rel}:{imports[0]} imports h5py")
    assert not found, (
        "read and write HDF5 files through their owner (arms.schema for datasets, "
        "structure_learning.training.runs for run directories): " + "; ".join(found)
    )


def test_the_allow_lists_name_modules_that_exist_and_use_h5py():
    for rel in OPENS_HDF5:
        assert h5py_uses((ROOT / rel).read_text())[1], f"{rel} no longer opens files: drop it"
    for rel in IMPORTS_H5PY:
        imports, opens = h5py_uses((ROOT / rel).read_text())
        assert imports and not opens, f"{rel}: allowed to import h5py, not to open files"
