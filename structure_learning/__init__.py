"""Learn the kinematic structure of articulated objects from keypoint trajectories."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("structure-learning")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
