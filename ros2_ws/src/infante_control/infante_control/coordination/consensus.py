r"""Cooperative path following: a consensus on the vehicles' path parameters over a lossy channel (no rclpy).

Each vehicle i follows its own path and reports its progress as a *coordination parameter*
gamma_i [m]: the distance its path-following progress stands for along the formation's reference
(the virtual target's path parameter s_i with the Lyapunov follower, the along-track distance with
a LOS law; gamma_i = (s_i - offset_i) / scale_i, ``scale_i`` the ratio of its path's length to the
reference's, ``offset_i`` its place in the formation along the path). The formation holds when
every gamma_i is the same. After Ghabcheloo, Aguiar, Pascoal, Silvestre, Kaminer and Hespanha
(SIAM J. Control Optim. 48(1), 2009) and Rego, Hung, Jones, Pascoal and Aguiar (IET, 2019; logic
-based communication), each vehicle's speed reference is

    u_i = scale_i * (v_d - sat_c(k_c sum_j a_ij (gamma_i - gamma_j^)))

with v_d the formation's speed [m/s], a_ij the communication graph (1 when j is i's neighbour),
k_c [1/s] the coordination gain and sat_c the saturation at ``max_correction_mps`` [m/s] (the
vehicle's speed range, and the law's boundedness, whatever the errors). gamma_j^ is what vehicle i
knows of its neighbour j: the last value it received, *predicted* at the formation's speed since
its stamp, gamma_j^(t) = gamma_j(t_k) + v_d (t - t_k) (the estimator of the logic-based schemes: a
neighbour that flies as asked needs no message at all). With an undirected connected graph and
messages that get through often enough, the errors gamma_i - gamma_j converge to a neighbourhood
of zero whose size scales with the delay and the time between messages; with the saturation the
correction never asks more than ``max_correction_mps``.

**Sending.** Periodic: one message in each of the vehicle's TDMA slots (the channel's frame).
Event-triggered: in its slot, a vehicle sends only when its neighbours' estimate of it (its own
last sent value, predicted the same way) has drifted from its gamma by more than
``event_threshold_m``, or when ``max_silence_s`` has passed since its last message (a heartbeat,
so that a neighbour can tell a quiet vehicle from a lost one).

**Neighbours lost.** A neighbour not heard for ``neighbour_timeout_s`` is dropped from the sum (its
estimate would otherwise be flown at v_d for ever); it comes back with its next message.

Units: gamma [m], speeds [m/s], times [s] (sim time).
"""

from __future__ import annotations

import dataclasses
import math

from infante_core.errors import InfanteError


class CoordinationConfigError(InfanteError, ValueError):
    """A coordination setting out of range; the message names the field and the value."""


def _check(name: str, value, low: float, high: float, unit: str, positive: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low <= value <= high or (positive and value <= 0):
        bound = f"(0, {high:g}]" if positive else f"[{low:g}, {high:g}]"
        raise CoordinationConfigError(f"coordination {name} = {value!r} {unit} is outside {bound} {unit}")


@dataclasses.dataclass(frozen=True)
class CoordinationSettings:
    """The consensus law's gains and the sending logic (see the module docstring)."""

    gain_per_s: float = 0.05
    max_correction_mps: float = 0.3
    event_triggered: bool = False
    event_threshold_m: float = 0.5
    max_silence_s: float = 30.0
    neighbour_timeout_s: float = 60.0

    def __post_init__(self) -> None:
        _check("gain_per_s", self.gain_per_s, 0.0, 10.0, "1/s", positive=True)
        _check("max_correction_mps", self.max_correction_mps, 0.0, 2.0, "m/s", positive=True)
        if not isinstance(self.event_triggered, bool):
            raise CoordinationConfigError(f"coordination event_triggered must be true or false, "
                                          f"got {self.event_triggered!r}")
        _check("event_threshold_m", self.event_threshold_m, 0.0, 1e3, "m", positive=True)
        _check("max_silence_s", self.max_silence_s, 1.0, 1e4, "s")
        _check("neighbour_timeout_s", self.neighbour_timeout_s, self.max_silence_s, 1e5, "s")


@dataclasses.dataclass(frozen=True)
class CoordinationMessage:
    """What a vehicle sends: who, its gamma [m] and the sim time it held [s]."""

    sender: int
    gamma_m: float
    stamp_s: float


class Coordinator:
    """One vehicle's side of the consensus: its neighbours' estimates, the speed correction, when to send.

    Parameters
    ----------
    vehicle : int
        This vehicle's index in the fleet.
    neighbours : iterable of int
        The vehicles it hears (the communication graph's row a_i).
    settings : CoordinationSettings
    formation_speed_mps : float
        v_d, the formation's speed along the reference [m/s].
    """

    def __init__(self, vehicle: int, neighbours, settings: CoordinationSettings, formation_speed_mps: float):
        self.vehicle = int(vehicle)
        self.neighbours = tuple(sorted(set(int(j) for j in neighbours) - {self.vehicle}))
        self.settings = settings
        _check("formation_speed_mps", formation_speed_mps, 0.0, 5.0, "m/s")
        self.speed = float(formation_speed_mps)
        self.heard: dict[int, CoordinationMessage] = {}  # the newest message of each neighbour
        self.last_sent: CoordinationMessage | None = None
        self.sent = 0
        self.refused = 0  # messages from a vehicle that is not a neighbour, or older than one already heard

    # ------------------------------------------------------------------ the law
    def estimate(self, j: int, t: float) -> float | None:
        """gamma_j^ at ``t`` [s]: neighbour j's last value predicted at v_d; None when unheard or timed out."""
        m = self.heard.get(j)
        if m is None or t - m.stamp_s > self.settings.neighbour_timeout_s:
            return None
        return m.gamma_m + self.speed * (t - m.stamp_s)

    def disagreement(self, gamma_m: float, t: float) -> float:
        """sum_j a_ij (gamma_i - gamma_j^) over the neighbours heard [m]."""
        total = 0.0
        for j in self.neighbours:
            other = self.estimate(j, t)
            if other is not None:
                total += gamma_m - other
        return total

    def speed_reference(self, gamma_m: float, t: float) -> float:
        """v_d - sat(k_c sum_j a_ij (gamma_i - gamma_j^)) [m/s along the reference] for this vehicle at ``t``."""
        s = self.settings
        correction = s.gain_per_s * self.disagreement(gamma_m, t)
        return self.speed - min(max(correction, -s.max_correction_mps), s.max_correction_mps)

    # ------------------------------------------------------------------ messages
    def receive(self, message: CoordinationMessage) -> bool:
        """Take a neighbour's message (True); one from elsewhere, or older than the one held, is refused."""
        if message.sender not in self.neighbours or not (math.isfinite(message.gamma_m)
                                                        and math.isfinite(message.stamp_s)):
            self.refused += 1
            return False
        held = self.heard.get(message.sender)
        if held is not None and message.stamp_s <= held.stamp_s:
            self.refused += 1
            return False
        self.heard[message.sender] = message
        return True

    def to_send(self, gamma_m: float, t: float) -> CoordinationMessage | None:
        """The message for this vehicle's slot at ``t`` [s], or None (event-triggered, nothing new to say)."""
        s = self.settings
        last = self.last_sent
        if s.event_triggered and last is not None:
            believed = last.gamma_m + self.speed * (t - last.stamp_s)  # what the neighbours predict of us
            if abs(gamma_m - believed) <= s.event_threshold_m and t - last.stamp_s < s.max_silence_s:
                return None
        self.last_sent = CoordinationMessage(self.vehicle, float(gamma_m), float(t))
        self.sent += 1
        return self.last_sent


def graph_neighbours(kind: str, n: int) -> list[tuple[int, ...]]:
    """The communication graph's neighbours of each of ``n`` vehicles: 'line', 'ring' or 'complete' (undirected)."""
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 64:
        raise CoordinationConfigError(f"a fleet has 2..64 vehicles, got {n!r}")
    if kind == "line":
        return [tuple(j for j in (i - 1, i + 1) if 0 <= j < n) for i in range(n)]
    if kind == "ring":
        return [tuple(sorted({(i - 1) % n, (i + 1) % n} - {i})) for i in range(n)]
    if kind == "complete":
        return [tuple(j for j in range(n) if j != i) for i in range(n)]
    raise CoordinationConfigError(f"coordination graph = {kind!r} is not one of ('line', 'ring', 'complete')")
