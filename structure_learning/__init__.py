"""Learn the kinematic structure of articulated objects from keypoint trajectories."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("structure-learning")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__", "infer_structure"]


def __getattr__(name: str):
    # the API pulls in numpy, scipy and (for trained models) torch: only when first used
    if name == "infer_structure":
        from structure_learning.inference.api import infer_structure

        return infer_structure
    raise AttributeError(f"module 'structure_learning' has no attribute '{name}'")
