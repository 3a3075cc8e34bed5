"""How sliding links change their length (`slide_law` sine, the thesis, or waves) and how the
hinges move (`drive` track, the thesis, or joints)."""

from __future__ import annotations

from pathlib import Path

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
    for f in np.linspace(0.2, 10.0, 981):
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
    assert max(_one_harmonic_residual(sine[:, k]) for k in range(4)) < 1e-3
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


def _periods(x: np.ndarray) -> float:
    """The strongest frequency of a signal, in periods per episode (a fine grid of sines)."""
    t = np.arange(len(x)) / (len(x) - 1)
    x = x - x.mean()
    grid = np.linspace(0.2, 12.0, 1181)
    power = [np.abs(np.exp(-2j * np.pi * f * t) @ x) for f in grid]
    return float(grid[int(np.argmax(power))])


def test_sine_slides_move_faster_than_the_motion_at_the_periods_drawn():
    """The default sine slides (`slide_cycles` [4, 8] periods per episode) sit above the
    motion's 0.5-1.5 periods and inside the first bins of the trainer's Welch PSD (one bin is
    T / nperseg periods); with [1, 2], the files before, they share the motion's time scale, and
    each LSTM thesis model scored 5.7 to 7.6 points lower on dynamic arms (docs/results.md)."""
    from hydra import compose, initialize_config_dir

    conf = Path(__file__).resolve().parents[2] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        features = compose("train").features
    tasks = [Task(i, (("chain4", "tip"),), 90 + i) for i in range(3)]
    for cycles, (lo, hi) in ((None, (4.0, 8.0)), ((1.0, 2.0), (1.0, 2.0))):
        st = Settings(T=200, dynamic=True, **({} if cycles is None else {"slide_cycles": cycles}))
        for e in generate(tasks, st):
            spine = np.flatnonzero(e.link_type == LINK_TYPES.index("arm"))
            for k in spine:
                assert lo - 0.3 <= _periods(e.link_length[:, k]) <= hi + 0.3
    assert Settings().slide_cycles[0] > 200 / features.nperseg > 1.5  # the PSD's bin, the motion's
    d = content_config(arms_config("dataset=dynamic"))
    assert d["slide_cycles"] == [4.0, 8.0]
    # the files before the key (periods [1, 2]) and files without sine slides keep their config
    assert "slide_cycles" not in content_config(
        arms_config("dataset=dynamic", "slide_cycles=[1,2]")
    )
    assert "slide_cycles" not in content_config(arms_config("dataset=fixed"))
    assert "slide_cycles" not in content_config(arms_config("dataset=dynamic", "slide_law=waves"))
    for bad in ("[3]", "[2,1]", "[0,4]"):
        with pytest.raises(UserError, match="slide_cycles"):
            validate(arms_config("dataset=dynamic", f"slide_cycles={bad}"))


def test_start_yaw_turns_every_base_alike():
    from arms.episodes import _placements

    rng = np.random.default_rng(0)
    for n in (1, 3):
        np.testing.assert_allclose(_placements(rng, [0.8] * n, 0.7)[:, 2], 0.7)
    drawn = np.array([_placements(rng, [0.8])[0, 2] for _ in range(50)])
    assert drawn.std() > 1.0  # uniform in (-pi, pi) without it
    assert "start_yaw" not in content_config(arms_config("dataset=fixed"))
    assert content_config(arms_config("dataset=fixed", "start_yaw=0.5"))["start_yaw"] == 0.5
    for bad in ("up", "true"):
        with pytest.raises(UserError, match="start_yaw"):
            validate(arms_config("dataset=fixed", f"start_yaw={bad}"))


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


def test_joints_drive_moves_each_hinge_by_one_sine_and_keeps_the_arm_whole():
    from arms.motion import joint_sines

    z0 = np.array([0.4, -0.8, 1.0])
    z = joint_sines(np.random.default_rng(3), 200, z0)
    np.testing.assert_allclose(z[0], z0)
    assert max(_one_harmonic_residual(z[:, k]) for k in range(3)) < 1e-3
    tasks = [Task(i, (("parallel4", "fork"),), 70 + i) for i in range(3)]
    eps = generate(tasks, Settings(T=80, drive="joints"))
    tracked = generate(tasks, Settings(T=80))
    for e, t in zip(eps, tracked):
        assert e.ik_error == 0.0 and e.loop_residual <= 1e-9  # the loop stays closed
        assert e.joint_range_min >= 0.3
        ll = e.link_length
        np.testing.assert_allclose(ll, ll[:1].repeat(len(ll), 0), rtol=1e-6)  # links rigid
        assert not np.allclose(e.keypoints, t.keypoints)  # a motion of its own


def test_track_stays_the_default_drive_and_bad_drives_fail():
    assert "drive" not in content_config(arms_config("dataset=fixed"))
    assert content_config(arms_config("dataset=fixed", "drive=joints"))["drive"] == "joints"
    with pytest.raises(UserError, match="drive=wobble"):
        validate(arms_config("dataset=fixed", "drive=wobble"))
