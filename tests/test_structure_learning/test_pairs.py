import numpy as np
import torch

from structure_learning.pairs import (
    ordered_pair_mask,
    pairs_within,
    unordered_pair_mask,
    valid_keypoints,
)


def test_masks_mean_one_thing_each_in_numpy_and_torch():
    n = np.array([3, 0, 5])
    valid = valid_keypoints(n, 5)
    assert valid.tolist() == [[1, 1, 1, 0, 0], [0] * 5, [1] * 5]
    i, j = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    both = valid[:, :, None] & valid[:, None, :]
    np.testing.assert_array_equal(unordered_pair_mask(valid), both & (i < j))
    np.testing.assert_array_equal(ordered_pair_mask(valid), both & (i != j))
    assert unordered_pair_mask(valid).sum(axis=(1, 2)).tolist() == [3, 0, 10]
    tv = valid_keypoints(torch.from_numpy(n), 5)
    assert isinstance(tv, torch.Tensor) and tv.numpy().tolist() == valid.tolist()
    assert torch.equal(unordered_pair_mask(tv), torch.from_numpy(unordered_pair_mask(valid)))
    assert torch.equal(ordered_pair_mask(tv), torch.from_numpy(ordered_pair_mask(valid)))
    iu, ju = np.triu_indices(5, 1)
    np.testing.assert_array_equal(pairs_within(n, iu, ju), unordered_pair_mask(valid)[:, iu, ju])
    ti, tj = torch.triu_indices(5, 5, offset=1)
    assert pairs_within(torch.from_numpy(n), ti, tj).numpy().tolist() == (
        pairs_within(n, iu, ju).tolist()
    )
