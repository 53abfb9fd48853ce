"""Single-publisher topics held to one publisher from the first message: DDS's matched counts, per message.

A node of the stack reads most of its inputs from topics that have exactly one publisher in a
run (the simulator's sensors and clock, the estimator's odometry, the guidance's setpoint, the
controller's command). A second publisher can steer or blind the vehicle; one that lives a few
milliseconds is gone before any look at the ROS graph (every 0.25 s) sees it. DDS knows better: a
reader takes samples only from writers it has matched, and its *matched status* counts every
writer it has ever matched (``total_count``), including one that has left again. So each guarded
subscription reads that status (rmw's ``take_event`` on its matched event) when it takes a
message, before the message is used: a topic whose reader has matched more publishers than it
has is refused from the intruder's first message on, whichever executor delivers the message
first. (The matched event's own callback, which the executor may deliver after the messages, is
the second look.) Fast DDS updates the status when it adds the writer to the reader, before that
writer's samples are accepted; the one window left is the few microseconds between the two in
its discovery thread, against a message that must also be taken by this node's executor thread.

What a guard does on a refusal: every message of that topic is refused from then on (which of
them came from whom DDS does not say), the node's ``interference`` names the topic, the count and
the publishers the graph still shows, and the node's run is to stop (exit 3; in one process the
stack runner looks at every node's guard). Plain rclpy, used by every stack node.
"""

from __future__ import annotations

import collections
from collections.abc import Callable

from rclpy.event_handler import QoSSubscriptionEventType, SubscriptionEventCallbacks


def _matched_event(subscription):
    """The rclpy event handle of ``subscription``'s matched event (to read its status when a message comes)."""
    for handler in subscription.event_handlers:
        if handler.event_type == QoSSubscriptionEventType.RCL_SUBSCRIPTION_MATCHED:
            return handler._EventHandler__event  # rclpy keeps it private; its take_event is rmw_take_event
    raise RuntimeError(f"subscription to {subscription.topic_name} has no matched event")  # pragma: no cover


class PublisherGuard:
    """One node's guarded subscriptions; ``interference`` ("" while none) says what was refused and why.

    ``on_interference(reason)`` is told once, at the first refusal (the node logs it and ends its run).
    With ``enforce`` False (the simulator's ``refuse_interference:=false``, for upset tests that put a
    foreign publisher on a topic on purpose) the second publisher is noted, counted and told, and its
    messages are taken.
    """

    def __init__(self, node, on_interference: Callable[[str], object] | None = None, enforce: bool = True):
        self._node = node
        self._on_interference = on_interference
        self.enforce = bool(enforce)
        self._interference = ""
        self._unnamed: tuple[str, int, int] | None = None  # (topic, matched, publishers) while a name is unknown
        self.noted = ""  # (enforce False) the second publisher seen, not refused
        self.refused: collections.Counter[str] = collections.Counter()
        self._bad_topics: set[str] = set()

    def subscription(self, msg_type, topic: str, callback: Callable, qos, raw: bool = False, publishers: int = 1):
        """``node.create_subscription`` for a topic that has ``publishers`` publishers in a run, guarded."""
        event_box: list = []

        def on_matched(status) -> None:
            self._check(topic, status.total_count, publishers)

        def guarded(message) -> None:
            if topic in self._bad_topics and self.enforce:
                self.refused[topic] += 1
                return
            try:
                with event_box[0]:
                    matched = event_box[0].take_event().total_count
            except Exception:  # noqa: BLE001 - a handle destroyed under us (shutdown): take nothing then
                self.refused[topic] += 1
                return
            if not self._check(topic, matched, publishers) and self.enforce:
                self.refused[topic] += 1
                return
            callback(message)

        subscription = self._node.create_subscription(msg_type, topic, guarded, qos, raw=raw,
                                                      event_callbacks=SubscriptionEventCallbacks(matched=on_matched))
        event_box.append(_matched_event(subscription))
        return subscription

    def guard_clock(self) -> None:
        """Put the node's /clock subscription (rclpy's time source's, if it has one) behind the guard too."""
        source = getattr(self._node, "_time_source", None)
        old = getattr(source, "_clock_sub", None)
        if old is None:
            return
        qos, topic = old.qos_profile, old.topic_name
        msg_type = old.msg_type
        self._node.destroy_subscription(old)
        source._clock_sub = self.subscription(msg_type, topic, source.clock_callback, qos)

    @property
    def interference(self) -> str:
        """What was refused and why ("" while nothing was); the intruder's node named as soon as the graph knows it.

        DDS matches a writer before its participant's node names reach the graph, so the first
        look may see ``_NODE_NAME_UNKNOWN_``; every later read of this property looks again until
        the names are known.
        """
        if self._unnamed is not None:
            topic, matched, publishers = self._unnamed
            reason, named = self._reason(topic, matched, publishers)
            if named:
                self._interference, self._unnamed = reason, None
        return self._interference

    def _reason(self, topic: str, matched: int, publishers: int) -> tuple[str, bool]:
        """The refusal's sentence, and whether every publisher the graph shows has a known node name."""
        from infante_ros.discovery import publisher_names

        try:
            names = publisher_names(self._node, topic)
        except Exception:  # noqa: BLE001 - the graph may be gone at shutdown; the count still stands
            names = []
        unknown = [n for n in names if "_NODE_NAME_UNKNOWN_" in n]
        known = [n for n in names if n not in unknown]
        if unknown:
            seen = f"the graph now shows {known} and {len(unknown)} publisher(s) whose node is not yet named"
        else:
            seen = f"the graph now shows {names}" if names else "the graph no longer shows it"
        reason = (f"{matched} publishers have matched {topic} (it has {publishers} in a run; {seen}): "
                  f"refused from its first message")
        return reason, not unknown

    def _check(self, topic: str, matched: int, publishers: int) -> bool:
        """True while ``topic``'s reader has matched no more than ``publishers``; else refuse it for good."""
        if matched <= publishers:
            return topic not in self._bad_topics
        if topic not in self._bad_topics:
            self._bad_topics.add(topic)
            reason, named = self._reason(topic, matched, publishers)
            if not self.enforce:
                self._node.get_logger().warning(f"{reason.replace('refused from its first message', 'taken')} "
                                                "(not refused: interference is not refused here)")
                self.noted = reason
            elif not self._interference:
                self._interference = reason
                self._unnamed = None if named else (topic, matched, publishers)
                if self._on_interference is not None:
                    self._on_interference(reason)
        return False


def refresh_sim_clock(node) -> bool:
    """Take the newest /clock message waiting for ``node``'s time source now, out of the executor's turn.

    For a stamp that looks ahead of the clock: before it is refused, the clock is brought up to
    what has already arrived (one take; the executor's own turn for that message then finds it
    taken). True when a message was taken. Through the subscription's own callback, so a guarded
    clock stays guarded.
    """
    source = getattr(node, "_time_source", None)
    sub = getattr(source, "_clock_sub", None)
    if sub is None:
        return False
    try:
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
    except Exception:  # noqa: BLE001 - a subscription destroyed under us: nothing to take
        return False
    if taken is None:
        return False
    sub.callback(taken[0])
    return True
