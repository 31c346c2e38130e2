"""Is the host quiet? The world's first step waits for the discovery traffic to die down.

The world starts stepping once its own links to every robot are matched, but the robots may
still be learning about each other: discovery is a full mesh (``docs/dds.md``) and CPU-bound.
While it lasts, 120 niced robot processes busy with it leave the world a few per cent of a core,
and a step that takes 50 ms took 2.8 s (measured: every robot then missed its deadlines and was
declared failed). Before the first step the robots compute nothing, so a busy host means that
traffic is still going: the world waits until the host has been quiet for a moment.

The counters are the first line of Linux's ``/proc/stat`` (jiffies since boot, summed over the
cores); anything else reads as "no counters", and the world does not wait.
"""

from __future__ import annotations

from collections import deque

# /proc/stat's cpu line: user nice system idle iowait irq softirq steal (guest time is already
# inside user and nice). Idle and iowait are the idle ones.
_IDLE_FIELDS = (3, 4)
_FIELDS = 8


def cpu_counters(proc_stat: str) -> tuple[int, int] | None:
    """(busy, total) jiffies from the text of ``/proc/stat``; None if it has no ``cpu`` line."""
    for line in proc_stat.splitlines():
        fields = line.split()
        if fields and fields[0] == "cpu":
            try:
                values = [int(v) for v in fields[1:1 + _FIELDS]]
            except ValueError:
                return None
            if len(values) < 5:
                return None
            total = sum(values)
            return total - sum(values[i] for i in _IDLE_FIELDS), total
    return None


class HostQuiet:
    """Busy cores of the host over the last ``window`` wall seconds, from counter samples.

    Args:
        cores: how many cores the counters sum over.
        threshold: the host is quiet below this many busy cores (0: never quiet).
        window: wall seconds the busy figure is averaged over.
    """

    def __init__(self, cores: int, threshold: float, window: float = 1.0) -> None:
        if cores < 1:
            raise ValueError(f"cores must be >= 1, got {cores}")
        if threshold < 0 or window <= 0:
            raise ValueError("threshold must be >= 0 and window > 0")
        self.cores = cores
        self.threshold = threshold
        self.window = window
        self._samples: deque[tuple[float, int, int]] = deque()

    def sample(self, now: float, busy: int, total: int) -> None:
        """Counters read at wall time ``now`` (s); older samples than one window are dropped,
        but one at least a window old is kept as the window's start."""
        self._samples.append((now, busy, total))
        while len(self._samples) > 2 and now - self._samples[1][0] >= self.window:
            self._samples.popleft()

    def busy_cores(self) -> float | None:
        """Busy cores over the last window (or less, if the samples span less); None before
        two samples, or if no time counted between them."""
        if len(self._samples) < 2:
            return None
        _, busy0, total0 = self._samples[0]
        _, busy1, total1 = self._samples[-1]
        if total1 <= total0:
            return None
        return self.cores * (busy1 - busy0) / (total1 - total0)

    def quiet(self) -> bool:
        """The samples span a whole window and the host was below the threshold over it."""
        if len(self._samples) < 2 or self._samples[-1][0] - self._samples[0][0] < self.window:
            return False
        busy = self.busy_cores()
        return busy is not None and busy < self.threshold
