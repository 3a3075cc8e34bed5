"""A camera that views a scene: orthographic or pinhole, tilted from the plane of motion.

Pure numpy; MuJoCo is needed only to render through `mujoco_camera`'s output.

Conventions (world frame: planar arms move in the x-y plane, z up):

- The frontal camera (tilt 0) looks down the -z axis from above `centre`; image x is world x,
  image y is world y. Image coordinates are in world units *at the depth of `centre`*, with
  `centre` at the image origin, so the frontal orthographic view of a plane point (x, y, 0) is
  (x - cx, y - cy).
- `tilt` (degrees) turns the camera about the in-plane axis a = (cos azimuth, sin azimuth, 0)
  through `centre`, right-handed: the image plane then meets the plane of motion at `tilt`
  degrees. Orthographic, a plane vector along a keeps its length and one perpendicular to a
  shrinks by cos(tilt): the view of the plane is the affine map Rot(az) diag(1, cos t) Rot(-az).
- `roll` (degrees) turns the image about its centre, counter-clockwise, after the tilt.
- `perspective` = extent / distance: the pinhole sits `extent / perspective` from `centre`
  along the camera's backward axis; 0 is orthographic. A plane is then seen through a
  homography (`plane_homography`), which is the identity's scale at the depth of `centre`.

Camera axes in the world are the columns of `axes(view)`: image x, image y, backward (toward
the camera). A point p has camera coordinates q = axes^T (p - centre); its image is q[:2] times
d / (d - q[2]) with d the camera distance (times 1 when orthographic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the fields of a view, in the order of `CameraView.as_array` and of a dataset's camera arrays
VIEW_FIELDS = ("tilt", "azimuth", "perspective", "roll")


@dataclass(frozen=True)
class CameraView:
    """How a camera sees a scene; see the module docstring for the conventions.

    tilt: degrees between the image plane and the plane of motion (0 = frontal), in [0, 90).
    azimuth: degrees, direction in the plane of the axis the camera tilts about.
    perspective: object extent / camera distance, in [0, 1); 0 = orthographic.
    roll: degrees, a counter-clockwise turn of the image about its centre.
    """

    tilt: float = 0.0
    azimuth: float = 0.0
    perspective: float = 0.0
    roll: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.tilt < 90.0:
            raise ValueError(f"camera tilt={self.tilt} deg; it must be in [0, 90)")
        if not 0.0 <= self.perspective < 1.0:
            raise ValueError(f"camera perspective={self.perspective}; it must be in [0, 1)")

    def as_array(self) -> np.ndarray:
        """[4] float64: tilt, azimuth, perspective, roll (`VIEW_FIELDS`)."""
        return np.array([getattr(self, k) for k in VIEW_FIELDS], dtype=np.float64)

    @classmethod
    def from_array(cls, a) -> CameraView:
        return cls(**{k: float(v) for k, v in zip(VIEW_FIELDS, a)})


def axes(view: CameraView) -> np.ndarray:
    """[3, 3] camera axes in world coordinates, as columns: image x, image y, backward."""
    t, az, r = (math.radians(x) for x in (view.tilt, view.azimuth, view.roll))
    a = np.array([math.cos(az), math.sin(az), 0.0])
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    tilt = np.eye(3) + math.sin(t) * k + (1.0 - math.cos(t)) * (k @ k)  # Rodrigues about a
    # image = Rot(roll) q[:2]: the image axes are the tilted x, y turned by -roll
    cr, sr = math.cos(r), math.sin(r)
    unroll = np.array([[cr, sr, 0.0], [-sr, cr, 0.0], [0.0, 0.0, 1.0]])
    return tilt @ unroll


def distance(view: CameraView, extent: float) -> float:
    """Distance from the camera to `centre` (inf for an orthographic camera)."""
    return math.inf if view.perspective == 0 else float(extent) / view.perspective


def _as_3d(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.shape[-1] == 3:
        return points
    if points.shape[-1] == 2:
        return np.concatenate([points, np.zeros(points.shape[:-1] + (1,))], axis=-1)
    raise ValueError(f"points have {points.shape[-1]} coordinates; expected 2 (x, y) or 3")


def project(points, view: CameraView, centre, extent: float) -> np.ndarray:
    """Image coordinates [..., 2] of `points` [..., 3] (or [..., 2]: on the plane z = 0).

    centre: [3] or [2], the point the camera looks at (the image origin); extent: the object's
    size, which with `view.perspective` sets the camera distance. NaN points stay NaN.
    """
    q = (_as_3d(points) - _as_3d(centre)) @ axes(view)  # camera coordinates [..., 3]
    if view.perspective == 0:
        return q[..., :2]
    d = distance(view, extent)
    return q[..., :2] * (d / (d - q[..., 2:3]))


def plane_homography(view: CameraView, centre, extent: float) -> np.ndarray:
    """[3, 3] H with image ~ H (x, y, 1) for points (x, y, 0) of the plane of motion.

    The last row is (0, 0, 1) for an orthographic camera: the view is then an affine map.
    """
    R = axes(view)
    c = _as_3d(centre)
    # q = R^T ((x, y, 0) - c) = M (x, y, 1) with M [3, 3]
    M = np.column_stack([R[0], R[1], -(c @ R)])
    if view.perspective == 0:
        return np.vstack([M[:2], [0.0, 0.0, 1.0]])
    d = distance(view, extent)
    return np.vstack([M[:2], [0.0, 0.0, 1.0] - M[2] / d])


def scene_frame(points) -> tuple[np.ndarray, float]:
    """(centre [3], extent) of a scene's points [..., 2 or 3]: the middle and the longest side
    of their bounding box over every frame (NaN ignored); extent at least 1e-6."""
    p = _as_3d(points).reshape(-1, 3)
    lo, hi = np.nanmin(p, axis=0), np.nanmax(p, axis=0)
    return 0.5 * (lo + hi), max(float(np.max(hi - lo)), 1e-6)


def sample_view(
    rng: np.random.Generator,
    tilt_range=(0.0, 0.0),
    azimuth_range=(0.0, 360.0),
    perspective_range=(0.0, 0.0),
    roll_range=(0.0, 0.0),
) -> CameraView:
    """A view with each field uniform in its (low, high) range, in degrees where angular.

    Always four draws from `rng`, in the order tilt, azimuth, perspective, roll, so a range
    changes only its own field.
    """
    u = rng.random(4)
    lo_hi = (tilt_range, azimuth_range, perspective_range, roll_range)
    vals = [float(lo) + (float(hi) - float(lo)) * x for (lo, hi), x in zip(lo_hi, u)]
    return CameraView(tilt=vals[0], azimuth=vals[1] % 360.0, perspective=vals[2], roll=vals[3])


def mujoco_camera(view: CameraView, centre, extent: float, height: float | None = None) -> dict:
    """Attributes of an MJCF `<camera>` (also the fields of `MjSpec` cameras) seeing `project`'s
    image: {'pos', 'xyaxes', 'fovy', 'projection'}.

    height: the image height the camera shows, in world units at the depth of `centre`
    (default 1.2 * extent). A square render of S pixels maps image coordinates (u, v) to pixel
    column S/2 + u S / height and row S/2 - v S / height (`to_pixels`). An orthographic camera
    is MuJoCo's `projection="orthographic"`, whose fovy is that height in length units;
    a perspective camera's fovy is in degrees.
    """
    R = axes(view)
    c = _as_3d(centre)
    h = 1.2 * float(extent) if height is None else float(height)
    if view.perspective == 0:
        d = 2.0 * float(extent) + 1.0  # any distance outside the scene
        fovy, proj = h, "orthographic"
    else:
        d = distance(view, extent)
        fovy, proj = math.degrees(2.0 * math.atan(0.5 * h / d)), "perspective"
    return {
        "pos": c + d * R[:, 2],
        "xyaxes": np.concatenate([R[:, 0], R[:, 1]]),
        "fovy": fovy,
        "projection": proj,
    }


def to_pixels(image, height: float, size: int) -> np.ndarray:
    """Pixel (column, row) [..., 2] of image coordinates [..., 2] in a square render of `size`
    pixels of a camera from `mujoco_camera(..., height=height)` (row 0 at the top)."""
    image = np.asarray(image, dtype=np.float64)
    s = size / height
    return np.stack([0.5 * size + image[..., 0] * s, 0.5 * size - image[..., 1] * s], axis=-1)
