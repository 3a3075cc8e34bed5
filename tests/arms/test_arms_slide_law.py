"""How sliding links change their length: `slide_law` sine (the thesis) and waves."""

from __future__ import annotations

import numpy as np
import pytest
from helpers.arms import arms_config

from arms.dataset import UserError, content_config, validate
from arms.episodes import Settings, Task, generate
from arms.families import LINK_TYPES
from arms.motion import WAVE_SLIDE_MAX, slide_schedule


def _one_harmonic_residual(x: np.ndarray) -> float:
    """Share of a signal's variance left after the best single sine (any frequency on a fine
    grid, any phase): about 0 for one harmonic, large for a sum of several."""
    t = np.arange(len(x)) / (len(x) - 1)
    x = x - x.mean()
    best = np.inf
    for f in np.linspace(0.2, 4.0, 381):
        basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)], 1)
        coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
        best = min(best, float(((x - basis @ coef) ** 2).sum()))
    return best / float((x**2).sum())


def test_sine_law_is_one_harmonic_and_waves_are_not():
    lengths = np.array([0.3, 0.25, 0.35, 0.2])
    sine = slide_schedule(np.random.default_rng(0), 200, lengths, (0.13, 0.18))
    waves = slide_schedule(np.random.default_rng(0), 200, lengths, (0.13, 0.18), "waves")
    for ds in (sine, waves):
        np.testing.assert_allclose(ds.sum(axis=1), 0.0, atol=1e-12)  # total length constant
    assert max(_one_harmonic_residual(sine[:, k]) for k in range(4)) < 1e-6
    assert min(_one_harmonic_residual(waves[:, k]) for k in range(4)) > 0.02
    # every link swings by at least the smallest amplitude the draw allows (unless the cap that
    # keeps each link away from zero length scaled the draw down), none comes near zero length
    swing = 0.5 * np.ptp(waves, axis=0)
    capped = np.isclose(np.abs(waves).max(), WAVE_SLIDE_MAX * lengths.min())
    assert capped or (swing >= 0.13 * lengths.max() - 1e-12).all()
    assert np.abs(waves).max() <= WAVE_SLIDE_MAX * lengths.min() + 1e-12
    # different draws give different signals; the same draw the same
    again = slide_schedule(np.random.default_rng(0), 200, lengths, (0.13, 0.18), "waves")
    np.testing.assert_array_equal(waves, again)
    with pytest.raises(ValueError, match="slide law"):
        slide_schedule(np.random.default_rng(0), 200, lengths, (0.13, 0.18), "square")


def test_waves_episodes_keep_the_dynamic_contract():
    tasks = [Task(i, (("chain4", "tip"),), 30 + i) for i in range(3)]
    for e in generate(tasks, Settings(T=80, dynamic=True, slide_law="waves")):
        ll = e.link_length
        spine = np.flatnonzero(e.link_type == LINK_TYPES.index("arm"))
        assert len(spine) == 4
        # each sliding link swings by at least +-10 % of its mean, the arm's length is constant
        assert (0.5 * np.ptp(ll[:, spine], axis=0) >= 0.1 * ll[:, spine].mean(axis=0)).all()
        total = ll[:, spine].sum(axis=1)
        np.testing.assert_allclose(total, total[0], rtol=1e-5)
        assert min(_one_harmonic_residual(ll[:, k]) for k in spine) > 0.02


def test_sine_stays_the_default_and_bad_laws_fail():
    d = content_config(arms_config("dataset=dynamic"))
    assert "slide_law" not in d  # files made before the option keep their config
    assert content_config(arms_config("dataset=dynamic", "slide_law=waves"))["slide_law"] == "waves"
    with pytest.raises(UserError, match="slide_law=square"):
        validate(arms_config("dataset=dynamic", "slide_law=square"))
