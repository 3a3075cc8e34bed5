"""Input checks and clean-up before a model sees the keypoints."""

import numpy as np
import pytest

from structure_learning.data.synthetic import planar_chain as chain
from structure_learning.inference.predictor import (
    MIN_FRAMES,
    load_predictor,
    normalise,
    prepare_episode,
    prepare_keypoints,
)
from structure_learning.inference.readers import InputError


@pytest.mark.parametrize(
    "shape, words",
    [
        ((50, 4), "[T, K, 2]"),
        ((50, 4, 5), "[T, K, 2] or [T, K, 3]"),
        ((50, 2, 4), "[T, 2, K]"),
        ((3, 50, 4, 2), "several episodes"),
    ],
)
def test_wrong_shape(shape, words):
    with pytest.raises(InputError, match=r"shape \[T, K, 2\]") as e:
        prepare_keypoints(np.zeros(shape))
    assert words in str(e.value)


def test_one_keypoint():
    with pytest.raises(InputError, match="at least 2 keypoints"):
        prepare_keypoints(np.zeros((50, 1, 2)))


def test_too_few_frames():
    with pytest.raises(InputError, match=f"at least {MIN_FRAMES} frames; got {MIN_FRAMES - 1}"):
        prepare_keypoints(chain(2, t=MIN_FRAMES - 1))
    prepare_keypoints(chain(2, t=MIN_FRAMES))


def test_infinite_values():
    x = chain(3)
    x[5, 2, 0] = np.inf
    with pytest.raises(InputError, match="1 infinite values.*'2'"):
        prepare_keypoints(x)


def test_keypoint_missing_everywhere():
    x = chain(3)
    x[:, 1] = np.nan
    with pytest.raises(InputError, match="keypoint 'elbow' is missing .NaN. in every frame"):
        prepare_keypoints(x, names=["a", "elbow", "c", "d"])


def test_missing_values_are_interpolated_with_a_count():
    x = chain(3)
    y = x.copy()
    y[10:13, 2] = np.nan
    y[40, 0, 1] = np.nan  # one coordinate missing counts as the whole position
    clean, warnings = prepare_keypoints(y)
    assert len(warnings) == 1
    assert "interpolated 4 missing keypoint positions in 4 of 120 frames" in warnings[0]
    assert not np.isnan(clean).any()
    np.testing.assert_allclose(clean[10:13, 2], x[10:13, 2], atol=0.05)


def test_empty_leading_frames_are_dropped():
    x = chain(3)
    x[:5] = np.nan
    clean, warnings = prepare_keypoints(x)
    assert clean.shape[0] == 115
    assert "dropped 5 leading/trailing frames" in warnings[0]


def test_still_keypoint_warns():
    x = chain(3)
    x[:, 0] = [1.0, 2.0]
    _, warnings, still = prepare_episode(x, names=list("abcd"))
    assert still.tolist() == [True, False, False, False]
    assert warnings == [
        "keypoint 'a' stands still (it moves no more than its own frame-to-frame jitter): its "
        "links rest on the motion of the keypoints around it"
    ]
    # under noise too: two keypoints that jitter about fixed places
    x[:, 1] = [3.0, 1.0]
    x[:, :2] += np.random.default_rng(0).normal(0, 0.01, (x.shape[0], 2, 2))
    _, warnings, still = prepare_episode(x, names=list("abcd"))
    assert still.tolist() == [True, True, False, False]
    assert warnings[0].startswith("keypoints 'a', 'b' stand still")
    assert "no link between two of them is claimed" in warnings[0]


def test_missing_frames_do_not_make_a_still_keypoint_move():
    # a still keypoint with a gap: the straight line filled in has no jitter, which must not
    # count against the jitter of the frames that were seen
    rng = np.random.default_rng(2)
    x = chain(3, t=200)
    x[:, 0] = [1.0, 2.0] + rng.normal(0, 0.01, (200, 2))
    x[20:150, 0] = np.nan
    _, _, still = prepare_episode(x)
    assert still.tolist() == [True, False, False, False]


def test_units_offset_and_scale_do_not_matter():
    x = chain(4)
    p = load_predictor("rigidity").probabilities([x])[0]
    q = load_predictor("rigidity").probabilities([1000 * x + 37.5])[0]
    np.testing.assert_allclose(p, q, atol=1e-9)
    n = normalise(1000 * x + 37.5)
    assert abs(n.mean()) < 1e-12 and abs(np.sqrt((n**2).mean() * 2) - 1) < 1e-12
