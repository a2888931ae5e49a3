"""The held, delayed frame buffer alone (pure numpy): what it shows at each time for each
latency, how it fills, and what it refuses."""

import math

import numpy as np
import pytest

from drake_srs.frame_buffer import SAME_INSTANT_S, FrameBuffer

EMPTY = [math.nan, -1.0]
"""A row is [frame_time, payload]; the empty row's payload is -1."""
T_C = 0.020


def filled(buffer: FrameBuffer, frame_times) -> np.ndarray:
    frames = buffer.empty()
    for t in frame_times:
        frames = buffer.pushed(frames, [t, 100 * t])
    return frames


@pytest.mark.parametrize("latency_s", [0.0, 0.005, 0.020, 0.050, 0.1])
def test_the_newest_frame_older_than_the_delay_is_shown_and_the_delay_is_exact(latency_s):
    buffer = FrameBuffer.for_latency(EMPTY, latency_s, T_C)
    assert buffer.slots == math.floor(latency_s / T_C + 1e-6) + 2
    for k in range(12):  # the frame of t_k is pushed at t_k; at every time before the next push ...
        frames = filled(buffer, [j * T_C for j in range(k + 1)])
        for now in np.linspace(k * T_C, (k + 1) * T_C, 7, endpoint=False):
            shown = buffer.visible(frames, now, latency_s)
            newest = math.floor((now - latency_s) / T_C + 1e-9)  # ... the newest t_j with t_j + L <= now
            if newest < 0:
                assert math.isnan(shown[0]) and shown[1] == -1.0
            else:
                assert shown[0] == pytest.approx(newest * T_C) and shown[1] == pytest.approx(100 * newest * T_C)


def test_a_frame_shows_from_the_instant_it_is_old_enough_despite_rounding():
    buffer = FrameBuffer.for_latency(EMPTY, 0.03, T_C)
    frames = filled(buffer, [0.1 + 0.2])  # 0.30000000000000004
    assert buffer.visible(frames, 0.33, 0.03)[0] == pytest.approx(0.3)
    assert math.isnan(buffer.visible(frames, 0.33 - 10 * SAME_INSTANT_S, 0.03)[0])


def test_pushing_drops_the_oldest_and_empty_slots_never_show():
    buffer = FrameBuffer(EMPTY, 2)
    frames = filled(buffer, [0.0, 0.02, 0.04])
    assert frames.tolist() == [0.04, 4.0, 0.02, 2.0]
    assert math.isnan(buffer.visible(buffer.empty(), 1e9, 0.0)[0])


def test_bad_layouts_and_rates_are_refused():
    with pytest.raises(ValueError, match="NaN"):
        FrameBuffer([0.0, 1.0], 2)
    with pytest.raises(ValueError, match="at least one slot"):
        FrameBuffer(EMPTY, 0)
    with pytest.raises(ValueError, match="period"):
        FrameBuffer.for_latency(EMPTY, 0.0, 0.0)
    with pytest.raises(ValueError, match="latency"):
        FrameBuffer.for_latency(EMPTY, -0.01, T_C)
    with pytest.raises(ValueError, match="2 entries"):
        FrameBuffer(EMPTY, 2).pushed(FrameBuffer(EMPTY, 2).empty(), [0.0, 1.0, 2.0])
