"""Dataset generator: random planar MJCF arms tracked by IK in MuJoCo, recorded to HDF5."""

__all__: list[str] = []
