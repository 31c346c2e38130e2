"""The host-quiet check the world's first step waits for (swarm_world.core.quiet)."""

from __future__ import annotations

import pytest

from swarm_world.core.quiet import HostQuiet, cpu_counters

PROC_STAT = """cpu  100 20 30 800 50 5 5 0 0 0
cpu0 50 10 15 400 25 3 2 0 0 0
cpu1 50 10 15 400 25 2 3 0 0 0
intr 12345
"""


def test_the_counters_are_busy_and_total_jiffies_of_the_cpu_line():
    busy, total = cpu_counters(PROC_STAT)
    assert total == 100 + 20 + 30 + 800 + 50 + 5 + 5 + 0
    assert busy == total - 800 - 50


@pytest.mark.parametrize("text", ["", "intr 1 2 3\n", "cpu  a b c d e f g h\n", "cpu 1 2 3\n"])
def test_text_without_a_usable_cpu_line_gives_no_counters(text):
    assert cpu_counters(text) is None


def _feed(host: HostQuiet, busy_cores: float, seconds: float, start: float = 0.0,
          counters: tuple[int, int] = (0, 0), period: float = 0.1) -> tuple[int, int]:
    """Samples of a host with ``busy_cores`` of its cores busy, 100 jiffies a core a second."""
    busy, total = counters
    t = start
    host.sample(t, busy, total)
    while t < start + seconds - 1e-9:
        t += period
        busy += round(100 * busy_cores * period)
        total += round(100 * host.cores * period)
        host.sample(t, busy, total)
    return busy, total


def test_busy_cores_over_the_window():
    host = HostQuiet(cores=2, threshold=0.5, window=1.0)
    _feed(host, 1.5, 3.0)
    assert host.busy_cores() == pytest.approx(1.5)
    assert not host.quiet()


def test_a_storm_that_ends_reads_quiet_once_a_whole_window_is_quiet():
    host = HostQuiet(cores=2, threshold=0.5, window=1.0)
    counters = _feed(host, 2.0, 5.0)
    counters = _feed(host, 0.1, 0.5, start=5.0, counters=counters)
    assert not host.quiet(), "half the window still holds the storm"
    _feed(host, 0.1, 1.0, start=5.5, counters=counters)
    assert host.quiet()
    assert host.busy_cores() == pytest.approx(0.1, abs=0.01)


def test_one_sample_or_a_short_span_is_not_quiet():
    host = HostQuiet(cores=2, threshold=0.5, window=1.0)
    assert host.busy_cores() is None and not host.quiet()
    host.sample(0.0, 0, 0)
    assert not host.quiet()
    host.sample(0.5, 1, 100)
    assert host.busy_cores() == pytest.approx(0.02) and not host.quiet()


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        HostQuiet(cores=0, threshold=0.5)
    with pytest.raises(ValueError):
        HostQuiet(cores=2, threshold=-0.5)
