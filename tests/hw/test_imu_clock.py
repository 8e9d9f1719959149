"""Board-time stamps: true spacing despite bursty arrival, wrap-around, resets."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np

from myrmex_hw.imu_clock import BoardClock


def _stream(n: int, t0_ms: int, latency: np.ndarray, rate_error: float = 0.0):
    board_ms = (t0_ms + np.arange(n) * 10) % 65536
    true_host = 100.0 + np.arange(n) * 0.010 * (1.0 + rate_error)
    return board_ms, true_host, true_host + latency


def test_bursty_arrival_gives_the_board_spacing() -> None:
    rng = np.random.default_rng(1)
    latency = 0.002 + rng.exponential(0.004, 500)
    latency[100:130] += np.linspace(0.3, 0.0, 30)  # a busy executor drains a burst late
    board, true_host, arrival = _stream(500, 65000, latency)
    clock = BoardClock()
    stamps = np.array([clock.stamp(int(b), float(a)) for b, a in zip(board, arrival,
                                                                    strict=True)])
    error = np.abs(np.diff(stamps) - 0.010)
    arrival_error = np.abs(np.diff(arrival) - 0.010)
    assert error.mean() < 2e-4
    assert arrival_error.mean() > 5e-3
    assert error[50:].max() < 2e-3
    assert arrival_error.max() > 0.3
    assert np.all(stamps <= arrival + 1e-12)
    assert abs((stamps - true_host)[200:]).max() < 0.004  # 2 ms of it is the latency floor
    assert np.diff(arrival)[100:130].min() < 0.001  # arrival stamps would have bunched
    assert clock.resets == 0


def test_a_slow_board_clock_is_followed() -> None:
    latency = np.full(3000, 0.003)
    board, true_host, arrival = _stream(3000, 0, latency, rate_error=0.005)
    clock = BoardClock()
    stamps = np.array([clock.stamp(int(b), float(a)) for b, a in zip(board, arrival,
                                                                    strict=True)])
    assert abs((stamps - true_host)[-500:]).max() < 0.004


def test_a_board_reset_restarts_the_mapping() -> None:
    clock = BoardClock()
    clock.stamp(5000, 10.0)
    clock.stamp(5010, 10.01)
    assert clock.stamp(12, 10.02) == 10.02
    assert clock.resets == 1
    assert abs(clock.stamp(22, 10.031) - 10.03) < 2e-4


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 65535), st.lists(st.floats(0.0, 0.05), min_size=2, max_size=60))
def test_stamps_never_lie_in_the_future_and_keep_order(t0: int, latencies: list[float]) -> None:
    board, _, arrival = _stream(len(latencies), t0, np.array(latencies))
    arrival = np.maximum.accumulate(arrival)  # frames arrive in the order they were sent
    clock = BoardClock()
    stamps = [clock.stamp(int(b), float(a)) for b, a in zip(board, arrival, strict=True)]
    assert all(s <= a + 1e-9 for s, a in zip(stamps, arrival, strict=True))
    assert all(b >= a for a, b in zip(stamps, stamps[1:], strict=False))
