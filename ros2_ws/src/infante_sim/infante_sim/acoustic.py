"""An acoustic modem network: TDMA slots, propagation and processing delay, loss (independent or in bursts) (no rclpy).

Underwater the coordination messages of a fleet go through acoustic modems: a few hundred bits
per second shared by every vehicle, so each vehicle gets one slot in a TDMA frame (one message
every ``frame_s`` seconds), a message arrives ``delay_s`` seconds after it left (propagation at
about 1500 m/s, the modem's processing and the packet's length: seconds), and 10-50 % of them are
lost. Loss is either independent per message and receiver (probability ``loss``) or in bursts: a
two-state Gilbert-Elliott chain per link, which moves from good to bad with probability
``burst_enter`` and back with ``burst_leave`` at each message, losing ``loss`` of the messages in
the good state and all of them in the bad one. Every random draw comes from the channel's own
generator (``seed``): a run is deterministic.

A message is broadcast: every vehicle that has the sender as a neighbour draws its own loss.
:meth:`AcousticChannel.due` says when a vehicle's slot comes; :meth:`send` queues a message;
:meth:`deliver` hands out what has arrived by a time. Counts per vehicle: sent, delivered, lost.
"""

from __future__ import annotations

import dataclasses
import heapq
import math

import numpy as np
from infante_core.errors import InfanteError


class ChannelConfigError(InfanteError, ValueError):
    """An acoustic channel setting out of range; the message names the field and the value."""


@dataclasses.dataclass(frozen=True)
class ChannelSettings:
    """The channel's figures (see the module docstring).

    ``frame_s`` the TDMA frame [s] (each vehicle's slot once per frame), ``delay_s`` [s], ``loss``
    the loss probability, ``burst_enter`` / ``burst_leave`` the Gilbert-Elliott transitions (0:
    independent losses), ``seed``.
    """

    frame_s: float = 4.0
    delay_s: float = 2.0
    loss: float = 0.3
    burst_enter: float = 0.0
    burst_leave: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        for name, low, high, unit in (("frame_s", 0.1, 600.0, "s"), ("delay_s", 0.0, 120.0, "s"),
                                      ("loss", 0.0, 1.0, "-"), ("burst_enter", 0.0, 1.0, "-"),
                                      ("burst_leave", 0.0, 1.0, "-")):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not low <= value <= high:
                raise ChannelConfigError(f"channel {name} = {value!r} {unit} is outside [{low:g}, {high:g}] {unit}")
        if self.burst_enter > 0 and self.burst_leave <= 0:
            raise ChannelConfigError(f"channel burst_leave = {self.burst_leave!r} must be > 0 when burst_enter > 0 "
                                     "(a burst would never end)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ChannelConfigError(f"channel seed = {self.seed!r} must be a whole number >= 0")


class AcousticChannel:
    """The network of ``n`` vehicles' modems (see the module docstring); ``neighbours[i]`` hear vehicle i."""

    def __init__(self, settings: ChannelSettings, n: int, listeners: list[tuple[int, ...]]):
        self.settings, self.n = settings, int(n)
        self.listeners = [tuple(x) for x in listeners]  # listeners[i]: who receives what vehicle i sends
        self._rng = np.random.default_rng(settings.seed)
        self._bad: dict[tuple[int, int], bool] = {}
        self._queue: list[tuple[float, int, int, object]] = []  # (arrival, order, receiver, message)
        self._order = 0
        self.sent = [0] * self.n
        self.delivered = [0] * self.n  # per sender
        self.lost = [0] * self.n  # per sender (one per receiver that missed it)
        self.silenced: set[int] = set()  # vehicles whose modem is gone (a vehicle lost)

    def slot_offset(self, vehicle: int) -> float:
        """Where vehicle's slot falls in the frame [s]: the frame shared out in order."""
        return self.settings.frame_s * vehicle / self.n

    def due(self, vehicle: int, t: float, dt: float) -> bool:
        """Whether vehicle's slot starts within [t, t + dt) [s]."""
        frame, offset = self.settings.frame_s, self.slot_offset(vehicle)
        k = math.ceil((t - offset) / frame - 1e-9)
        return offset + k * frame < t + dt - 1e-9

    def _lost(self, sender: int, receiver: int) -> bool:
        s = self.settings
        if s.burst_enter <= 0:
            return bool(self._rng.random() < s.loss)
        link = (sender, receiver)
        bad = self._bad.get(link, False)
        bad = (self._rng.random() >= s.burst_leave) if bad else (self._rng.random() < s.burst_enter)
        self._bad[link] = bad
        return True if bad else bool(self._rng.random() < s.loss)

    def send(self, sender: int, message, t: float) -> None:
        """Broadcast ``message`` from ``sender`` at ``t`` [s]: each listener gets it after the delay, or not."""
        if sender in self.silenced:
            return
        self.sent[sender] += 1
        for receiver in self.listeners[sender]:
            if receiver in self.silenced or self._lost(sender, receiver):
                self.lost[sender] += 1
                continue
            self._order += 1
            heapq.heappush(self._queue, (t + self.settings.delay_s, self._order, receiver, message))

    def deliver(self, t: float) -> list[tuple[int, object]]:
        """Every (receiver, message) that has arrived by ``t`` [s], in arrival order."""
        out = []
        while self._queue and self._queue[0][0] <= t + 1e-9:
            _, _, receiver, message = heapq.heappop(self._queue)
            if receiver in self.silenced:
                continue
            out.append((receiver, message))
            self.delivered[message.sender] += 1
        return out
