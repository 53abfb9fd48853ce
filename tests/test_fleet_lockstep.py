"""FleetLockstep (infante_sim.fleet_lockstep): the barrier, the fleet's clock, the channel's deliveries."""

from __future__ import annotations

import types

from infante_sim.acoustic import AcousticChannel, ChannelSettings
from infante_sim.fleet_lockstep import FleetLockstep, ModemMessage


def _member(t: float = 0.0):
    m = types.SimpleNamespace(sim=types.SimpleNamespace(time=t), finished=False, woken=0, got=[])
    m.wake = lambda: setattr(m, "woken", m.woken + 1)
    m.deliver_coordination = lambda message, at: m.got.append((message, at))
    return m


def test_a_member_ahead_waits_for_the_one_behind_and_the_clock_is_the_furthest_behind():
    clock = []
    fleet = FleetLockstep(clock.append)
    a, b, c = _member(0.2), _member(0.1), _member(0.2)
    for m in (a, b, c):
        fleet.join(m)
    assert fleet.behind(a) and fleet.behind(c) and not fleet.behind(b)  # b may step, a and c wait
    fleet.moved()
    assert clock == [0.1] and a.woken == b.woken == c.woken == 1
    b.sim.time = 0.2
    fleet.moved()
    assert clock == [0.1, 0.2] and not any(fleet.behind(m) for m in (a, b, c))
    fleet.moved()
    assert clock == [0.1, 0.2]  # no new time: nothing published
    b.finished = True  # a vehicle lost: the others' time goes on without it
    b.sim.time = 0.2
    a.sim.time = c.sim.time = 0.3
    fleet.moved()
    assert clock[-1] == 0.3 and not fleet.behind(a) and b.woken == 3  # b not woken once finished


def test_what_the_channel_delivers_goes_out_when_the_fleet_reaches_its_arrival():
    settings = ChannelSettings(frame_s=4.0, delay_s=2.0, loss=0.0, seed=1)
    channel = AcousticChannel(settings, 2, [(1,), (0,)])
    fleet = FleetLockstep(lambda t: None, channel)
    a, b = _member(0.0), _member(0.0)
    fleet.join(a)
    fleet.join(b)
    fleet.send(a, ModemMessage(0, 5.0, 0.0))
    for t in (0.1, 1.0, 1.9):
        a.sim.time = b.sim.time = t
        fleet.moved()
    assert not b.got
    a.sim.time, b.sim.time = 2.1, 2.0
    fleet.moved()  # the fleet's time is 2.0: the message sent at 0 arrives
    assert [(m.sender, m.gamma_m, at) for m, at in b.got] == [(0, 5.0, 2.0)] and not a.got
    b.finished = True  # a lost vehicle's modem is silent: nothing more goes to it, nothing comes from it
    fleet.send(b, ModemMessage(1, 7.0, 2.0))
    fleet.send(a, ModemMessage(0, 6.0, 2.1))
    a.sim.time = 4.2
    fleet.moved()
    assert len(b.got) == 1 and not a.got
