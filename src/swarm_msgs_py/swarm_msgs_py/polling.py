"""Subscriptions that no executor waits on: their owner takes from them when it chooses.

Every message on a subscription in an executor's wait set wakes the executor, and each wake-up
is Python (rclpy's wait-set walk, the take, the callback): about 0.3 ms on this machine. A topic
the world needs only once per step (a robot's ``cmd_vel``: one command, when the robot's
stamped report answers the step) can then be flooded into costing the world its step rate. A
subscription in :class:`PolledGroup` is left out of the wait set (rclpy's executors gather only
entities whose callback group ``can_execute``; ``CallbackGroup`` is documented as the class to
extend), so its messages cost only DDS's own reception, in C++, into the subscription's history;
with a short KEEP_LAST history (``qos.COMMAND_QOS``) that history holds the newest few messages
only, whatever the rate. :func:`take` takes them, oldest first, as rclpy's executor and
``wait_for_message`` do (``Subscription.handle.take_message``).
"""

from __future__ import annotations

from typing import NamedTuple

from rclpy.callback_groups import CallbackGroup
from rclpy.subscription import Subscription


class PolledGroup(CallbackGroup):
    """A callback group whose entities never execute: executors leave them out of the wait set.

    The subscriptions' callbacks are therefore never called; take with :func:`take` instead.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def never_called(_message) -> None:
    """The callback of a polled subscription (rclpy requires one; it is never run)."""
    raise RuntimeError("a polled subscription's callback ran: it was put in a wait set")


class Taken(NamedTuple):
    """A message taken from a polled subscription, and its two times (ns of the system clock,
    ``time.time_ns()``): when its writer wrote it (the publisher's clock) and when this
    process's DDS received it."""

    message: object
    received_ns: int
    source_ns: int


def take(subscription: Subscription) -> Taken | None:
    """The oldest message in ``subscription``'s history, removed from it, with its times; None
    if the history is empty. Serialized bytes for a raw subscription."""
    with subscription.handle:
        taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    if taken is None:
        return None
    message, info = taken
    return Taken(message, int(info["received_timestamp"]), int(info["source_timestamp"]))
