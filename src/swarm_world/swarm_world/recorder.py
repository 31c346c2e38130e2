"""Recording off the step path: a :class:`~swarm_world.bag.BagWriter` on its own thread.

The world's step only appends ``(topic, time, bytes)`` to a bounded queue (a deque: no lock, no
wake-up, well under a microsecond); a writer thread frames, indexes, compresses and writes them,
closes a chunk every ``flush_period`` (so a killed world loses at most that much) and refreshes
``metadata.yaml`` every ``metadata_period``.

The thread and the step share one interpreter lock, so the thread works when the step does
not: it waits until nothing was queued for ``quiet`` s (the world is waiting for the robots),
then writes in small batches and yields between them, so a step that starts meanwhile waits
for at most one batch. Only a message that waited 0.2 s, or a backlog of half the queue, makes
it write regardless.

When the queue is full the step waits up to ``block_timeout`` for room (in lockstep a slower
step costs nothing but time), and only then drops the message. Every drop is counted, per
topic, and reported: :attr:`BagRecorder.dropped`, and ``custom_data.dropped_messages`` in
metadata.yaml and in the bag's ``rosbag2`` record. Times are wall seconds unless they say ns.
"""

from __future__ import annotations

import collections
import sys
import threading
import time
from pathlib import Path

from swarm_world.bag import BagWriter, QoSDescription, TopicRecord

_BATCH = 16  # messages per hold of the writer lock: about 0.2 ms of work
_POLL = 0.0005  # s, shortest sleep of the writer thread while the step is busy
_IDLE_POLL = 0.01  # s between looks at an empty queue (latency of the first write)
_LATENCY = 0.2  # s a message may wait for a pause of the step before it is written anyway


class BagRecorder:
    """A bag written by a background thread from a bounded queue of serialized messages."""

    def __init__(self, folder: Path, queue_size: int = 20_000, block_timeout: float = 0.5,
                 flush_period: float = 1.0, metadata_period: float = 5.0, quiet: float = 0.002,
                 switch_interval: float | None = 0.05, **writer_options: object) -> None:
        """Open the bag (``BagWriter(folder, **writer_options)``) and start the writer thread.

        Args:
            folder: the new bag folder.
            queue_size: messages the queue holds (about 50 steps of 100 robots).
            block_timeout: longest wait of ``write`` for room in a full queue, s.
            flush_period: close the open chunk this often, s (what a crash can lose).
            metadata_period: rewrite metadata.yaml this often, s.
            quiet: write once nothing was queued for this long, s.
            switch_interval: set the interpreter's switch interval (process-wide) to this, s,
                so that the writer thread, waking up while the step runs, waits for the step to
                block instead of preempting it after the default 5 ms (which on a loaded
                machine can cost the step its CPU slot). The writer itself yields after every
                batch. ``close`` restores the previous interval. None leaves it alone.

        Raises:
            ValueError: as ``BagWriter``, or a non-positive size or period.
        """
        if queue_size < 1 or block_timeout < 0 or flush_period <= 0 or metadata_period <= 0:
            raise ValueError("queue_size, flush_period and metadata_period must be > 0 and "
                             "block_timeout >= 0")
        self._writer = BagWriter(Path(folder), **writer_options)
        self._previous_interval = sys.getswitchinterval()
        self._switch_interval = switch_interval
        if switch_interval is not None:
            sys.setswitchinterval(switch_interval)
        self._queue: collections.deque = collections.deque()
        self._capacity = queue_size
        self._quiet = quiet
        self._last_put = 0.0
        self._stop = threading.Event()
        self._wake = threading.Event()  # set by close; the writer polls an empty queue
        self._block_timeout = block_timeout
        self._flush_period = flush_period
        self._metadata_period = metadata_period
        self._lock = threading.Lock()  # the writer: the thread's writes against add_topic
        self._topics: set[str] = set()
        self._dropped: collections.Counter[str] = collections.Counter()
        self._drop_lock = threading.Lock()
        self._error: BaseException | None = None
        self._closed = False
        self._writer.custom_data["dropped_messages"] = "0"
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    @property
    def folder(self) -> Path:
        """The bag folder."""
        return self._writer.folder

    @property
    def path(self) -> Path:
        """The .mcap file."""
        return self._writer.path

    @property
    def message_count(self) -> int:
        """Messages written to the file so far (not those still queued)."""
        return self._writer.message_count

    @property
    def dropped(self) -> int:
        """Messages dropped so far because the queue stayed full (or the writer failed)."""
        with self._drop_lock:
            return sum(self._dropped.values())

    @property
    def dropped_by_topic(self) -> dict[str, int]:
        with self._drop_lock:
            return dict(self._dropped)

    @property
    def queued(self) -> int:
        """Messages waiting for the writer thread."""
        return len(self._queue)

    @property
    def error(self) -> BaseException | None:
        """What stopped the writer thread, if anything did (its messages are then dropped)."""
        return self._error

    def add_topic(self, topic: str, type_name: str, qos: QoSDescription | None = None) -> None:
        """Register a topic now (errors are raised here, not on the thread); see BagWriter."""
        with self._lock:
            self._writer.add_topic(topic, type_name, qos)
        self._topics.add(topic)

    def write(self, topic: str, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> bool:
        """Queue one serialized message; what the step path calls. Returns False if dropped.

        Args:
            topic: a topic registered with ``add_topic``.
            log_time_ns: record time, ns.
            data: CDR bytes (with the encapsulation header).
            publish_time_ns: send time, ns; defaults to ``log_time_ns``.

        Raises:
            ValueError: closed recorder or unregistered topic (a bug, not a load problem).
        """
        if self._closed:
            raise ValueError(f"bag {self.folder} is already closed")
        if topic not in self._topics:
            raise ValueError(f"topic {topic} was not added to the bag (call add_topic first)")
        pending = self._queue
        if len(pending) >= self._capacity and self._error is None:
            deadline = time.monotonic() + self._block_timeout
            while len(pending) >= self._capacity and time.monotonic() < deadline:
                time.sleep(_POLL)  # releases the interpreter to the writer thread
        if len(pending) < self._capacity and self._error is None:
            # deque.append is atomic: the writer thread pops from the other end, no lock.
            pending.append((topic, log_time_ns, data, publish_time_ns))
            self._last_put = time.perf_counter()
            return True
        self._count_drop(topic)
        return False

    def close(self) -> None:
        """Write what is queued, finish the bag (summary, metadata.yaml). Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._wake.set()
        self._thread.join()
        if self._switch_interval is not None:
            sys.setswitchinterval(self._previous_interval)
        with self._lock:
            self._writer.custom_data["dropped_messages"] = str(self.dropped)
            self._writer.close()

    @property
    def topics(self) -> list[TopicRecord]:
        """The registered topics with the counts written so far (copies)."""
        with self._lock:
            return self._writer.topics

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _count_drop(self, topic: str) -> None:
        with self._drop_lock:
            self._dropped[topic] += 1

    def _run(self) -> None:
        pending = self._queue
        last_flush = last_metadata = last_empty = time.monotonic()
        while True:
            now = time.monotonic()
            if not pending:
                last_empty = now
            stopping = self._stop.is_set()
            since_put = time.perf_counter() - self._last_put
            # Never idle (a producer that never pauses): write anyway once the oldest message
            # has waited _LATENCY, or the queue is half full.
            overdue = now - last_empty >= _LATENCY or len(pending) >= self._capacity // 2
            if pending and (since_put >= self._quiet or stopping or overdue):
                batch = [pending.popleft() for _ in range(min(_BATCH, len(pending)))]
                if self._error is None:
                    self._write(batch)
                else:
                    for topic, *_ in batch:
                        self._count_drop(topic)
                time.sleep(0)  # yield: a step that wants the interpreter gets it now
            elif pending:
                time.sleep(max(self._quiet - since_put, _POLL))  # the step is busy
            elif stopping:
                return
            else:
                # Nothing queued: look again in _IDLE_POLL. Not woken by a put: waking the
                # writer as a burst of the step begins measurably slowed the step.
                if not self._stop.is_set():
                    self._wake.wait(min(_IDLE_POLL, max(_POLL, last_flush + self._flush_period
                                                        - now)))
            if self._error is None and now - last_flush >= self._flush_period:
                last_flush = now
                metadata = now - last_metadata >= self._metadata_period
                last_metadata = now if metadata else last_metadata
                self._flush(metadata)

    def _write(self, batch: list) -> None:
        done = 0
        try:
            with self._lock:
                for topic, log_time_ns, data, publish_time_ns in batch:
                    self._writer.write(topic, log_time_ns, data, publish_time_ns)
                    done += 1
        except Exception as error:  # noqa: BLE001 - kept and reported; the step must go on
            self._error = error
            for topic, *_ in batch[done:]:
                self._count_drop(topic)

    def _flush(self, metadata: bool) -> None:
        try:
            with self._lock:
                self._writer.flush()
                if metadata:
                    self._writer.custom_data["dropped_messages"] = str(self.dropped)
                    self._writer.flush_metadata()
        except Exception as error:  # noqa: BLE001 - kept and reported
            self._error = error
