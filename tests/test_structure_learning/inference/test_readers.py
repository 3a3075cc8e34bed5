"""Every input format, read back from small files made here, and the unreadable ones."""

import h5py
import numpy as np
import pytest

from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.readers import InputError, detect_format, read_keypoints

NAMES = ["base", "elbow", "wrist", "tip"]


def write_long_csv(path, x, names, individual=None):
    lines = ["frame,keypoint,x,y" + (",individual" if individual else "")]
    for t in range(x.shape[0]):
        for k, name in enumerate(names):
            xs = "" if np.isnan(x[t, k, 0]) else repr(float(x[t, k, 0]))
            row = f"{t},{name},{xs},{float(x[t, k, 1])!r}"
            lines.append(row + (f",{individual}" if individual else ""))
    path.write_text("\n".join(lines) + "\n")


def test_npz_with_names(tmp_path):
    x = chain(3)
    np.savez(tmp_path / "a.npz", keypoints=x, names=np.array(NAMES))
    d = read_keypoints(tmp_path / "a.npz")
    assert d.format == "npz" and d.names == NAMES
    np.testing.assert_array_equal(d.keypoints, x)


def test_npy_without_names(tmp_path):
    x = chain(3).astype(np.float32)
    np.save(tmp_path / "a.npy", x)
    d = read_keypoints(tmp_path / "a.npy")
    assert d.names == ["0", "1", "2", "3"]
    np.testing.assert_allclose(d.keypoints, x)


def test_csv_by_name_keeps_first_use_order_and_missing_values(tmp_path):
    x = chain(3, t=30)
    x[4, 2, 0] = np.nan
    write_long_csv(tmp_path / "a.csv", x, NAMES)
    d = read_keypoints(tmp_path / "a.csv")
    assert d.format == "csv" and d.names == NAMES
    assert np.isnan(d.keypoints[4, 2, 0]) and np.isnan(d.keypoints).sum() == 1
    np.testing.assert_allclose(np.nan_to_num(d.keypoints), np.nan_to_num(x))


def test_csv_by_index_sorts_numerically_and_rows_may_come_in_any_order(tmp_path):
    x = chain(10, t=25)
    names = [str(i) for i in range(11)]
    write_long_csv(tmp_path / "a.csv", x, names)
    lines = (tmp_path / "a.csv").read_text().splitlines()
    rng = np.random.default_rng(0)
    body = [lines[1 + i] for i in rng.permutation(len(lines) - 1)]
    (tmp_path / "b.csv").write_text("\n".join([lines[0], *body]) + "\n")
    d = read_keypoints(tmp_path / "b.csv")
    assert d.names == names  # 10 after 9, not after 1
    np.testing.assert_allclose(d.keypoints, x)


def test_csv_individuals_become_one_scene_or_one_each(tmp_path):
    a, b = chain(2, t=30, seed=1), chain(2, t=30, seed=2, base=(5, 0))
    write_long_csv(tmp_path / "a.csv", a, ["p", "q", "r"], individual="ann")
    write_long_csv(tmp_path / "b.csv", b, ["p", "q", "r"], individual="bob")
    text = (tmp_path / "a.csv").read_text() + "".join(
        (tmp_path / "b.csv").read_text().splitlines(True)[1:]
    )
    (tmp_path / "both.csv").write_text(text)
    d = read_keypoints(tmp_path / "both.csv")
    assert d.names == ["ann/p", "ann/q", "ann/r", "bob/p", "bob/q", "bob/r"]
    assert d.object_id.tolist() == [0, 0, 0, 1, 1, 1]
    bob = read_keypoints(tmp_path / "both.csv", individual="bob")
    assert bob.names == ["p", "q", "r"] and bob.object_id is None
    np.testing.assert_allclose(bob.keypoints, b)
    with pytest.raises(InputError, match="individual 'eve' is not in .*ann, bob"):
        read_keypoints(tmp_path / "both.csv", individual="eve")


def test_h5_and_dataset_episodes(tmp_path):
    x = chain(3)
    with h5py.File(tmp_path / "a.h5", "w") as f:
        f["keypoints"] = x
        f["names"] = np.array(NAMES, dtype="S")
    d = read_keypoints(tmp_path / "a.h5")
    assert d.format == "h5" and d.names == NAMES
    # a dataset file of the generator: [N, T, K_max, 2], NaN padding, n_keypoints
    kp = np.full((2, 120, 6, 2), np.nan)
    kp[0, :, :4], kp[1, :, :5] = x, chain(4)
    with h5py.File(tmp_path / "set.h5", "w") as f:
        f["keypoints"] = kp
        f["n_keypoints"] = np.array([4, 5], np.int16)
        f["object_id"] = np.zeros((2, 6), np.int16)
    d = read_keypoints(tmp_path / "set.h5", episode=1)
    assert d.keypoints.shape == (120, 5, 2) and not np.isnan(d.keypoints).any()
    with pytest.raises(InputError, match="holds 2 episodes.*--episode"):
        read_keypoints(tmp_path / "set.h5")
    with pytest.raises(InputError, match="episode 7 is out of range"):
        read_keypoints(tmp_path / "set.h5", episode=7)


@pytest.mark.parametrize(
    "name, content, words",
    [
        ("a.npz", b"PK\x03\x04 truncated", "cannot read .* as NPZ"),
        ("a.npy", b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'sha", "NPY"),
        ("a.h5", b"\x89HDF\r\n\x1a\n\x00\x00\x00", "cannot read .* as HDF5"),
        ("a.csv", b"time,name,u,v\n0,a,1,2\n", "missing: frame, keypoint, x, y"),
        ("b.csv", b"frame,keypoint,x,y\n0,a,1,oops\n", "line 2: y 'oops' is not a number"),
        ("a.txt", b"1 2 3", "cannot tell the format .*'.txt'"),
    ],
)
def test_unreadable_files(tmp_path, name, content, words):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(InputError, match=words) as e:
        read_keypoints(tmp_path / name)
    assert "\n" not in str(e.value)


def test_truncated_real_npz(tmp_path):
    np.savez(tmp_path / "a.npz", keypoints=chain(3, t=500))
    data = (tmp_path / "a.npz").read_bytes()
    (tmp_path / "a.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="unreadable or truncated"):
        read_keypoints(tmp_path / "a.npz")


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_keypoints(tmp_path / "nope.npz")
    (tmp_path / "a.npz").write_bytes(b"")
    with pytest.raises(InputError, match="unknown format 'xls'"):
        read_keypoints(tmp_path / "a.npz", format="xls")


def test_detect_format_by_content(tmp_path):
    (tmp_path / "a.csv").write_text("scorer,dlc,dlc\nbodyparts,a,a\ncoords,x,y\n0,1,2\n")
    assert detect_format(tmp_path / "a.csv") == "dlc"
    with h5py.File(tmp_path / "s.h5", "w") as f:
        f["tracks"] = np.zeros((1, 2, 3, 10))
        f["node_names"] = np.array(["a", "b", "c"], dtype="S")
        f["track_names"] = np.array(["m"], dtype="S")
    assert detect_format(tmp_path / "s.h5") == "sleap"
    with open(tmp_path / "named.npz", "wb") as f:  # an NPY file under another name
        np.save(f, chain(3))
    assert detect_format(tmp_path / "named.npz") == "npy"
    with h5py.File(tmp_path / "o.h5", "w") as f:
        f["other"] = np.zeros(3)
    with pytest.raises(InputError, match="no dataset 'keypoints'.*other"):
        detect_format(tmp_path / "o.h5")


# -- pose-tracker outputs, read through the optional extra `pose` (movement) -----------------


def _movement_dataset(n_individuals=2, t=40):
    from movement.io import load_poses

    x = np.stack([chain(2, t=t, seed=s, base=(4 * s, 0)) for s in range(n_individuals)], -1)
    position = x.transpose(0, 2, 1, 3)  # [T, space, keypoints, individuals]
    return x, load_poses.from_numpy(
        position,
        np.ones((t, 3, n_individuals)),
        individual_names=[f"mouse{s}" for s in range(n_individuals)],
        keypoint_names=["nose", "neck", "tail"],
        source_software="DeepLabCut",
    )


@pytest.mark.parametrize("ext", ["csv", "h5"])
def test_deeplabcut(tmp_path, ext):
    pytest.importorskip("movement")
    from movement.io import save_poses

    x, ds = _movement_dataset()
    path = tmp_path / f"pred.{ext}"
    save_poses.to_dlc_file(ds, path, split_individuals=False)
    d = read_keypoints(path)
    assert d.format == "dlc" and d.individuals == ["mouse0", "mouse1"]
    assert d.names[:3] == ["mouse0/nose", "mouse0/neck", "mouse0/tail"]
    np.testing.assert_allclose(d.keypoints[:, 3:], x[..., 1])
    one = read_keypoints(path, individual="mouse1")
    assert one.names == ["nose", "neck", "tail"]


def test_sleap_analysis_h5(tmp_path):
    pytest.importorskip("movement")
    from movement.io import save_poses

    x, ds = _movement_dataset(n_individuals=1)
    save_poses.to_sleap_analysis_file(ds, tmp_path / "a.analysis.h5")
    d = read_keypoints(tmp_path / "a.analysis.h5")
    assert d.format == "sleap" and d.names == ["nose", "neck", "tail"]
    np.testing.assert_allclose(d.keypoints, x[..., 0])


def test_sleap_project_slp(tmp_path):
    pytest.importorskip("movement")
    sio = pytest.importorskip("sleap_io")
    x = chain(2, t=30)
    skeleton = sio.Skeleton(["nose", "neck", "tail"])
    track = sio.Track("mouse0")
    video = sio.Video(filename="video.mp4", open_backend=False)
    frames = [
        sio.LabeledFrame(
            video=video,
            frame_idx=t,
            instances=[sio.Instance.from_numpy(x[t], skeleton=skeleton, track=track)],
        )
        for t in range(x.shape[0])
    ]
    sio.save_slp(sio.Labels(labeled_frames=frames), tmp_path / "a.slp")
    d = read_keypoints(tmp_path / "a.slp")
    assert d.format == "sleap" and d.names == ["nose", "neck", "tail"]
    np.testing.assert_allclose(d.keypoints, x, rtol=1e-6)


def test_pose_formats_say_how_to_install_the_extra(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_movement(name, *args, **kwargs):
        if name.startswith("movement"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_movement)
    (tmp_path / "a.csv").write_text("scorer,dlc,dlc\nbodyparts,a,a\ncoords,x,y\n0,1,2\n")
    with pytest.raises(InputError, match=r"structure-learning\[pose\]"):
        read_keypoints(tmp_path / "a.csv")


def test_a_text_file_named_npz_is_no_archive_and_no_pickle_is_loaded(tmp_path):
    (tmp_path / "x.npz").write_text("frame,keypoint,x,y\n0,a,1,2\n")
    (tmp_path / "y.npy").write_bytes(b"")
    for name, fmt in (("x.npz", "auto"), ("x.npz", "npz"), ("x.npz", "npy"), ("y.npy", "auto")):
        with pytest.raises(InputError, match="is not an NPZ/NPY archive") as e:
            read_keypoints(tmp_path / name, format=fmt)
        assert "allow_pickle" not in str(e.value) and "\n" not in str(e.value)


class _Payload:
    """Unpickling this would run code: it must never be loaded."""

    def __reduce__(self):
        return (print, ("this must never run",))


def test_arrays_of_python_objects_are_refused_unread(tmp_path, capsys):
    np.save(tmp_path / "o.npy", np.array([_Payload()], dtype=object), allow_pickle=True)
    np.savez(tmp_path / "o.npz", keypoints=chain(3), names=np.array([_Payload()] * 4, object))
    for name in ("o.npy", "o.npz"):
        with pytest.raises(InputError, match="array of Python objects .* never loaded") as e:
            read_keypoints(tmp_path / name)
        assert "allow_pickle" not in str(e.value)
    assert "this must never run" not in capsys.readouterr().out


def test_a_file_whose_one_dataset_is_tracks_is_no_sleap_file(tmp_path):
    with h5py.File(tmp_path / "t.h5", "w") as f:
        f["tracks"] = np.zeros((3, 4))
    for fmt in ("auto", "sleap"):
        with pytest.raises(InputError, match="is not a SLEAP analysis file") as e:
            read_keypoints(tmp_path / "t.h5", format=fmt)
        assert "no 'node_names' or 'track_names' (it holds: tracks)" in str(e.value)
    with h5py.File(tmp_path / "u.h5", "w") as f:  # the names, but tracks of another shape
        f["tracks"] = np.zeros((3, 4))
        f["node_names"] = np.array(["a"], dtype="S")
        f["track_names"] = np.array([], dtype="S")
    with pytest.raises(InputError, match="its 'tracks' has shape \\[3, 4\\]"):
        read_keypoints(tmp_path / "u.h5")
