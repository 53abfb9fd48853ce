"""A fleet's simulators stepping as one: one sim time, one /clock, in lockstep (no rclpy).

Each vehicle of a fleet has its own simulator node (in its namespace, waiting for its own
controller's command at every command instant); :class:`FleetLockstep` holds them to one time. A
member may step only while no live member is behind it, so the vehicles never drift apart by
more than one pause (a command period), and the fleet's ``/clock`` is the time of the member
furthest behind: no vehicle's sample is ever older than the clock, nor further ahead of it than a
command period (inside the nodes' stamp gates, :data:`infante_core.stamps.MAX_LEAD_S`). The
clock is published by ``publish_clock`` (the fleet's clock node; the members publish none), and a
vehicle lost does not stop the others' time. In one process, one executor: the barrier is a
plain object the members share.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable


@dataclasses.dataclass(frozen=True)
class ModemMessage:
    """What a member's modem sends: who, its coordination parameter [m], the sim time it held [s]."""

    sender: int
    gamma_m: float
    stamp_s: float


class FleetLockstep:
    """The simulators of one fleet run, held to one time.

    Members are simulator nodes, duck-typed: ``sim.time``, ``finished``, ``wake()``.
    ``publish_clock(t)`` publishes the fleet's /clock at sim time ``t`` [s].
    """

    def __init__(self, publish_clock: Callable[[float], None], channel=None):
        self.members: list = []
        self.publish_clock = publish_clock
        self.clock_s = -1.0  # the last /clock published [s]
        # the acoustic channel between the members' modems (infante_sim.acoustic.AcousticChannel), or None:
        # a member's message goes in at its send time, what has arrived by the fleet's time goes out
        self.channel = channel

    def send(self, member, message) -> None:
        """``member``'s modem sends ``message`` (its ``stamp_s`` the send time [s]) to its listeners."""
        if self.channel is not None and not member.finished:  # a lost vehicle's modem is silent
            self.channel.silenced.update(k for k, m in enumerate(self.members) if m.finished)
            self.channel.send(self.members.index(member), message, message.stamp_s)

    def join(self, member) -> None:
        """Add a member (a simulator node of the fleet, before the run starts)."""
        self.members.append(member)

    def live(self) -> list:
        """The members still flying."""
        return [m for m in self.members if not m.finished]

    def behind(self, member) -> bool:
        """Whether a live member is behind ``member`` in sim time (it must wait for it) [s]."""
        t = member.sim.time
        return any(m.sim.time < t - 1e-9 for m in self.live() if m is not member)

    def moved(self) -> None:
        """A member stepped (or finished): publish the new fleet time and let the others go on."""
        live = self.live()
        times = [m.sim.time for m in (live or self.members)]
        if times and min(times) > self.clock_s + 1e-9:
            self.clock_s = min(times)
            self.publish_clock(self.clock_s)
            if self.channel is not None:  # before any member steps past this instant
                self.channel.silenced.update(k for k, m in enumerate(self.members) if m.finished)
                for receiver, message in self.channel.deliver(self.clock_s):
                    self.members[receiver].deliver_coordination(message, self.clock_s)
        for m in live:
            m.wake()
