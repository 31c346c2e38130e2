"""QoS profiles, named once; publisher and subscriber import the same constant."""

from __future__ import annotations

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# Detections, border, cmd_vel and neighbours. In lockstep the world waits for every robot's answer
# to every step, so a lost sample costs a whole deadline: reliable, and deep enough that a robot
# that falls behind by a few steps still gets each one.
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# The world's reader of a robot's cmd_vel (the robots publish with LOCKSTEP_QOS: history depth is
# not part of QoS matching). The world takes a robot's command once per step, when the robot's
# stamped report answers the step, and never on every message (``swarm_msgs_py.polling``): a
# short history keeps the newest few, so a publisher flooding the topic costs DDS's reception
# and nothing else, and memory stays four samples. Four, not one: the answer is the newest
# command its robot wrote before the report, and a watchdog stop the robot writes after the
# report (a world slow to finish the step) must not push it out before the world takes it.
# Reliable, as LOCKSTEP_QOS: a lost command costs a whole deadline.
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=4,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /clock, as rclpy's TimeSource subscribes to it: only the newest time matters.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

# Ground truth: analysis tools want every step, but nothing in the swarm depends on it.
GROUND_TRUTH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# State snapshots (roster, markers): a late subscriber (RViz, `ros2 topic echo`) gets the latest.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Failures, spawns and requests: rare, all of them matter, and a late joiner wants the history.
EVENTS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Kill/spawn requests from `scripts/swarm kill|spawn`: reliable, not latched (a request is acted on
# once, by whoever is running now).
REQUEST_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /diagnostics: the world's progress, a few times a second.
STATUS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def from_recorded(profile: dict) -> QoSProfile:
    """The QoS a recorded publisher offered, from one profile of a bag's ``offered_qos_profiles``.

    Jazzy bags (metadata version 9, as ``swarm_world.bag`` writes them) name the policies
    ("reliable", "transient_local", "keep_last"); older bags store integer enums, which are
    accepted too. Deadline, lifespan and liveliness are left at their defaults, as
    ``ros2 bag play`` does for an infinite duration.

    Raises:
        ValueError: a policy that is neither a known name nor a known enum value.
    """
    def policy(kind, key: str, default):
        value = profile.get(key, default)
        try:
            if isinstance(value, int):
                return kind(value)
            return kind[str(value).upper()]
        except (KeyError, ValueError):
            raise ValueError(f"recorded QoS: unknown {key} {value!r}") from None

    history = policy(HistoryPolicy, "history", "keep_last")
    depth = int(profile.get("depth", 10) or 10)
    return QoSProfile(history=history, depth=max(depth, 1),
                      reliability=policy(ReliabilityPolicy, "reliability", "reliable"),
                      durability=policy(DurabilityPolicy, "durability", "volatile"))


# The per-step endpoints (a world with N robots has 4 N of them) go without rclpy's default
# event handlers (incompatible QoS or type, a log line each): every handler is one more
# waitable that the executor walks in Python on every wake-up, and on the world with 120 robots
# those walks were a fifth of its time (py-spy, docs/benchmarks.md). Both sides take their QoS
# from this module, so an incompatible pair cannot arise among our own nodes.
def quiet_publisher_events() -> PublisherEventCallbacks:
    return PublisherEventCallbacks(use_default_callbacks=False)


def quiet_subscription_events() -> SubscriptionEventCallbacks:
    return SubscriptionEventCallbacks(use_default_callbacks=False)
