"""`dimensions`: sizes drawn for every episode (the default) or once per sub-structure."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.arms import arms_config

from arms.dataset import UserError, content_config, settings, validate
from arms.episodes import Settings, Task, generate


def _lengths(episodes):
    return [np.sort(e.link_length[0]) for e in episodes]


def test_substructure_dimensions_are_shared_by_its_episodes_and_only_by_them():
    tasks = [Task(i, (("chain3", "fork"),), 40 + i) for i in range(3)]
    tasks.append(Task(3, (("chain3", "tbar"),), 43))
    own = _lengths(generate(tasks, Settings(T=40)))
    shared = _lengths(generate(tasks, Settings(T=40, dimensions_seed=5)))
    assert not np.allclose(own[0], own[1])  # the default: every episode its own sizes
    np.testing.assert_allclose(shared[0], shared[1])
    np.testing.assert_allclose(shared[0], shared[2])
    # the spine lengths of another sub-structure come from its own draw
    assert not np.allclose(shared[0][:3], shared[3][:3])
    # another dataset seed draws other sizes for the same sub-structure
    other = _lengths(generate(tasks[:1], Settings(T=40, dimensions_seed=6)))
    assert not np.allclose(shared[0], other[0])


def test_dimensions_key_is_read_checked_and_left_out_of_the_default_content():
    assert settings(arms_config("dataset=fixed")).dimensions_seed is None
    assert (
        settings(arms_config("dataset=fixed", "dimensions=substructure", "seed=4")).dimensions_seed
        == 4
    )
    assert "dimensions" not in content_config(arms_config("dataset=fixed"))
    assert (
        content_config(arms_config("dataset=fixed", "dimensions=substructure"))["dimensions"]
        == "substructure"
    )
    with pytest.raises(UserError, match="dimensions=per_arm"):
        validate(arms_config("dataset=fixed", "dimensions=per_arm"))
