"""Frame sampling: the latest state at or before each frame time, frame
counts, trails of the last seconds (no GL needed)."""

from __future__ import annotations

import numpy as np
import pytest

from mjcbf.viz.render import FrameSampler, FrameState, expected_frames


def _states(times, n=1):
    return [FrameState(t, np.zeros(2 * n), np.full((n, 2), float(i)), np.zeros((n, 2)),
                       np.zeros(n, dtype=bool)) for i, t in enumerate(times)]


@pytest.mark.parametrize("dt,fps", [(0.05, 30.0), (0.01, 30.0), (0.1, 10.0), (0.03, 24.0)])
def test_sampler_shows_latest_state_at_or_before_each_frame(dt, fps):
    times = np.round(np.arange(0, 61) * dt, 12)
    shown: list[tuple[int, float]] = []
    sampler = FrameSampler(fps, 1.0, lambda k, s, trail, rep: shown.append((k, s.t, rep)))
    for s in _states(times):
        sampler.push(s)
    count = sampler.finish()
    assert count == len(shown) == expected_frames(times[-1], fps)
    assert [k for k, _, _ in shown] == list(range(count))
    for k, t, _ in shown[:-1]:
        i = np.searchsorted(times, k / fps + 1e-9, side="right") - 1
        assert t == times[i]  # never a later state, never skips the latest
    assert shown[-1][1] == times[-1]  # the last frame shows the final state
    # "repeat" is set exactly when the previous frame showed the same state
    assert [rep for _, _, rep in shown] == [k > 0 and shown[k - 1][1] == t
                                            for k, t, _ in shown]


def test_sampler_trail_holds_the_last_seconds_of_states():
    trails = []
    sampler = FrameSampler(10.0, 0.5, lambda k, s, trail, rep: trails.append(trail))
    for s in _states(np.arange(0, 21) * 0.1):
        sampler.push(s)
    sampler.finish()
    assert trails[0].shape == (1, 1, 2)
    assert trails[-1].shape == (6, 1, 2)  # states of the last 0.5 s + the current one
    assert trails[-1][-1, 0, 0] == 20.0 and trails[-1][0, 0, 0] == 15.0


def test_sampler_thins_the_trail_of_short_time_steps():
    trails = []
    sampler = FrameSampler(30.0, 1.0, lambda k, s, trail, rep: trails.append(trail),
                           trail_rate=10.0)
    for s in _states(np.round(np.arange(0, 301) * 0.01, 12)):  # 3 s at dt = 0.01
        sampler.push(s)
    sampler.finish()
    last = trails[-1][:, 0, 0]
    assert 10 <= len(last) <= 12  # ~10 points per second of the last 1 s, + the current
    assert last[-1] == 300.0 and np.all(np.diff(last) > 0)


def test_expected_frames():
    assert expected_frames(30.0, 30.0) == 901
    assert expected_frames(21.85, 30.0) == 657
    assert expected_frames(0.0, 30.0) == 1

