"""Pictures of an episode: keypoints and true links over the scene template, like thesis fig. 3.1-3.3.

MuJoCo's renderer draws the scene (MUJOCO_GL=osmesa on a CPU, egl on a GPU) with a sphere per
keypoint and a capsule per link added to the scene; where no GL context can be made, a
matplotlib drawing of the same keypoints and links stands in. An episode seen by a camera is
drawn through that camera (`arms.camera.mujoco_camera`: the tilted floor shows the view), its
markers at the scene's own coordinates; spatial arms without a camera through `SPATIAL_VIEW`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from arms.camera import CameraView, mujoco_camera, project, scene_frame
from arms.gl import render_problem
from arms.schema import SchemaError, read_episode

#: how spatial arms without a camera are drawn: from above and aside, a little perspective
SPATIAL_VIEW = CameraView(tilt=55.0, azimuth=20.0, perspective=0.2)

COLOURS = np.array(
    [
        [0.85, 0.33, 0.1],
        [0.0, 0.45, 0.74],
        [0.47, 0.67, 0.19],
        [0.49, 0.18, 0.56],
        [0.93, 0.69, 0.13],
    ]
)


#: the arrays of an episode that a picture needs
DRAWN = ("keypoints", "n_keypoints", "links", "object_id", "structure", "substructure")


class RenderError(ValueError):
    """A one-line reason the episode could not be drawn."""


def load_episode(path: str | os.PathLike, index: int) -> dict:
    """keypoints [T, K, 2], links [E, 2], object_id [K] and names of one episode of a file
    (read through `arms.schema.read_episode`, the one reader of dataset files)."""
    try:
        one = read_episode(path, index)
    except SchemaError as err:
        raise RenderError(str(err)) from None
    missing = [n for n in DRAWN if n not in one.arrays]
    if missing:
        raise RenderError(f"{path} has no {', '.join(missing)}; it is not an arms dataset")
    row = {name: a[0] for name, a in one.arrays.items()}
    k = int(row["n_keypoints"])
    links = row["links"]
    kp = row["keypoints"][:, :k].astype(np.float64)
    ep = {
        "keypoints": kp,  # what is drawn in the plane of the picture [T, k, 2]
        "world": kp,  # where the markers go [T, k, 2 or 3]
        "camera": None,  # (view, centre, extent) or None: the frontal top view
        "links": links[links[:, 0] >= 0].astype(int),
        "object_id": row["object_id"][:k].astype(int),
        "title": f"{row['structure']}/{row['substructure']}",
        "fps": float(one.attrs.get("fps", 50.0)),
    }
    if "camera_view" in row:
        ep["world"] = row["keypoints_world"][:, :k].astype(np.float64)
        ep["camera"] = (
            CameraView.from_array(row["camera_view"]),
            row["camera_centre"],
            float(row["camera_extent"]),
        )
    elif kp.shape[-1] == 3:  # spatial, no camera: a fixed oblique view
        centre, extent = scene_frame(kp)
        ep["camera"] = (SPATIAL_VIEW, centre, extent)
        ep["keypoints"] = project(kp, SPATIAL_VIEW, centre, extent)
    return ep


def _camera_model(ep: dict):
    """The scene template with the episode's camera (named 'view') and the floor below it."""
    import mujoco

    from arms.build import TEMPLATE

    view, centre, extent = ep["camera"]
    spec = mujoco.MjSpec.from_file(str(TEMPLATE))
    cam = mujoco_camera(view, centre, extent)
    spec.worldbody.add_camera(
        name="view",
        pos=cam["pos"],
        xyaxes=cam["xyaxes"],
        fovy=cam["fovy"],
        proj=getattr(mujoco.mjtProjection, f"mjPROJ_{cam['projection'].upper()}"),
    )
    world = ep["world"]
    if world.shape[-1] == 3:  # spatial: keep the floor under the lowest keypoint
        floor = next(g for g in spec.geoms if g.name == "floor")
        floor.pos = [0.0, 0.0, float(np.nanmin(world[..., 2])) - 0.05]
    return spec.compile()


def _frames_mujoco(ep: dict, times: list[int], size: int) -> list[np.ndarray]:
    import mujoco

    from arms.build import TEMPLATE

    if ep["camera"] is None:
        model = mujoco.MjModel.from_xml_path(str(TEMPLATE))
        kp = ep["keypoints"]
        lo, hi = np.nanmin(kp, axis=(0, 1)), np.nanmax(kp, axis=(0, 1))
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = [*(0.5 * (lo + hi)), 0.0]
        cam.distance = 1.1 * float(np.max(hi - lo)) / (2 * np.tan(np.radians(45) / 2)) + 0.3
        cam.elevation, cam.azimuth = -90.0, 90.0
        scale = max(float(np.max(hi - lo)), 0.5)  # marker sizes follow the scene's extent
    else:
        model = _camera_model(ep)
        cam = "view"
        scale = max(ep["camera"][2], 0.5)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    world = ep["world"]
    if world.shape[-1] == 2:  # planar: markers just above the plane
        world = np.concatenate([world, np.zeros(world.shape[:-1] + (1,))], axis=-1)
    lift = np.array([0.0, 0.0, 0.01])
    frames = []
    with mujoco.Renderer(model, size, size) as r:
        for t in times:
            r.update_scene(data, cam)
            scn = r.scene
            p = world[t] + lift
            for a, b in ep["links"]:
                if scn.ngeom >= scn.maxgeom:
                    break
                g = scn.geoms[scn.ngeom]
                mujoco.mjv_initGeom(
                    g,
                    mujoco.mjtGeom.mjGEOM_CAPSULE,
                    np.zeros(3),
                    np.zeros(3),
                    np.eye(3).ravel(),
                    np.array([0.25, 0.25, 0.3, 1.0], dtype=np.float32),
                )
                mujoco.mjv_connector(
                    g,
                    mujoco.mjtGeom.mjGEOM_CAPSULE,
                    0.005 * scale,
                    p[a],
                    p[b],
                )
                scn.ngeom += 1
            for i, q in enumerate(p):
                if scn.ngeom >= scn.maxgeom:
                    break
                rgba = np.r_[COLOURS[ep["object_id"][i] % len(COLOURS)], 1.0].astype(np.float32)
                mujoco.mjv_initGeom(
                    scn.geoms[scn.ngeom],
                    mujoco.mjtGeom.mjGEOM_SPHERE,
                    np.array([0.012 * scale, 0, 0]),
                    q + lift,
                    np.eye(3).ravel(),
                    rgba,
                )
                scn.ngeom += 1
            frames.append(r.render().copy())
    return frames


def _frames_matplotlib(ep: dict, times: list[int], size: int) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kp = ep["keypoints"]
    lo, hi = np.nanmin(kp, axis=(0, 1)), np.nanmax(kp, axis=(0, 1))
    c, half = 0.5 * (lo + hi), 0.6 * float(np.max(hi - lo)) + 0.05
    frames = []
    for t in times:
        fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
        ax = fig.add_axes([0, 0, 1, 1])
        p = kp[t]
        for a, b in ep["links"]:
            ax.plot(*p[[a, b]].T, color="0.3", lw=2)
        ax.scatter(*p.T, c=COLOURS[ep["object_id"] % len(COLOURS)], s=30, zorder=3)
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_aspect("equal")
        ax.axis("off")
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    return frames


def render_episode(
    path, index: int, out, *, frames: int = 4, size: int = 480, backend: str = "auto"
) -> tuple[Path, str]:
    """Draw episode `index` of `path` into `out` (.png: `frames` panels; .gif, .mp4: all).

    Returns the written path and the backend used ('mujoco' or 'matplotlib').
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".png", ".gif", ".mp4"):
        raise RenderError(f"--out {out}: use a .png, .gif or .mp4 file name")
    ep = load_episode(path, index)
    T = len(ep["keypoints"])
    if suffix == ".png":
        times = np.linspace(0, T - 1, max(1, frames)).round().astype(int).tolist()
    else:
        times = list(range(0, T, 2))
    used = backend
    imgs = None
    problem = render_problem() if backend in ("auto", "mujoco") else None
    if backend == "mujoco" and problem:
        raise RenderError(f"{problem}; try --backend matplotlib")
    if backend in ("auto", "mujoco") and not problem:
        try:
            imgs = _frames_mujoco(ep, times, size)
            used = "mujoco"
        except Exception as err:  # no GL context here: draw with matplotlib instead
            if backend == "mujoco":
                raise RenderError(
                    f"MuJoCo rendering failed ({err}); try --backend matplotlib"
                ) from None
    if imgs is None:
        imgs = _frames_matplotlib(ep, times, size)
        used = "matplotlib"
    out.parent.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    if suffix == ".png":
        gap = np.full((imgs[0].shape[0], 6, 3), 255, dtype=np.uint8)
        row = np.concatenate([x for img in imgs for x in (img, gap)][:-1], axis=1)
        Image.fromarray(row).save(out)
    elif suffix == ".gif":
        pics = [Image.fromarray(x) for x in imgs]
        pics[0].save(
            out, save_all=True, append_images=pics[1:], duration=int(2000 / ep["fps"]), loop=0
        )
    else:
        try:
            import imageio.v2 as imageio
        except ImportError:
            raise RenderError("writing .mp4 needs imageio[ffmpeg]; use .gif instead") from None
        try:
            imageio.mimwrite(out, imgs, fps=ep["fps"] / 2, macro_block_size=8)
        except Exception as err:
            raise RenderError(f"writing {out} failed ({err}); use .gif instead") from None
    return out, used
