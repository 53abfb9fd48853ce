"""A fleet in formation on the pure core (issue 43): the consensus law, the acoustic channel, and three
vehicles that close up on their lawnmower legs over a lossy channel, asserted on where they are."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from infante_control.coordination.consensus import (
    CoordinationConfigError,
    CoordinationMessage,
    CoordinationSettings,
    Coordinator,
    graph_neighbours,
)
from infante_missions.fleet import FleetConfigError, fleet_from_document, formation_vehicles, load_fleet, run_fleet
from infante_sim.acoustic import AcousticChannel, ChannelConfigError, ChannelSettings


def test_the_consensus_slows_the_leader_speeds_the_laggard_and_saturates():
    s = CoordinationSettings(gain_per_s=0.05, max_correction_mps=0.3)
    ahead = Coordinator(0, [1], s, 2.0)
    ahead.receive(CoordinationMessage(1, 90.0, 10.0))  # the neighbour at 90 m at t = 10 s
    # at t = 12 s the neighbour is believed at 94 m (predicted at 2 m/s); this one at 100 m: 6 m ahead
    assert ahead.estimate(1, 12.0) == pytest.approx(94.0)
    assert ahead.speed_reference(100.0, 12.0) == pytest.approx(2.0 - 0.05 * 6.0)
    assert ahead.speed_reference(96.0, 12.0) == pytest.approx(2.0 - 0.05 * 2.0)
    assert ahead.speed_reference(50.0, 12.0) == pytest.approx(2.3)  # far behind: the saturation's 0.3 m/s
    assert ahead.speed_reference(500.0, 12.0) == pytest.approx(1.7)
    assert Coordinator(0, [1], s, 2.0).speed_reference(0.0, 0.0) == 2.0  # nobody heard: the formation's speed


def test_a_coordinator_takes_only_its_neighbours_newer_messages_and_forgets_a_silent_one():
    c = Coordinator(1, [0, 2], CoordinationSettings(neighbour_timeout_s=60.0), 2.0)
    assert c.receive(CoordinationMessage(0, 10.0, 5.0))
    assert not c.receive(CoordinationMessage(3, 10.0, 6.0))  # not a neighbour
    assert not c.receive(CoordinationMessage(0, 99.0, 4.0))  # older than the one held
    assert not c.receive(CoordinationMessage(2, math.nan, 6.0))
    assert c.refused == 3 and c.heard[0].gamma_m == 10.0
    assert c.estimate(0, 65.0) == pytest.approx(130.0) and c.estimate(0, 65.1) is None  # timed out after 60 s


def test_event_triggered_sending_speaks_when_the_neighbours_estimate_has_drifted_or_for_a_heartbeat():
    c = Coordinator(0, [1], CoordinationSettings(event_triggered=True, event_threshold_m=0.5, max_silence_s=30.0), 2.0)
    assert c.to_send(0.0, 0.0) is not None  # the first message always goes
    assert c.to_send(8.2, 4.0) is None  # believed at 8.0: 0.2 m off
    assert c.to_send(8.6, 4.0) is not None  # 0.6 m off: sent
    assert c.to_send(8.6 + 2.0 * 29.0, 33.0) is None  # on the prediction, 29 s of silence
    assert c.to_send(8.6 + 2.0 * 30.0, 34.0) is not None  # a heartbeat after 30 s
    periodic = Coordinator(0, [1], CoordinationSettings(), 2.0)
    assert all(periodic.to_send(2.0 * t, t) is not None for t in range(5))


@pytest.mark.parametrize("kind, n, expected", [
    ("line", 4, [(1,), (0, 2), (1, 3), (2,)]),
    ("ring", 4, [(1, 3), (0, 2), (1, 3), (0, 2)]),
    ("complete", 3, [(1, 2), (0, 2), (0, 1)]),
])
def test_the_communication_graphs(kind, n, expected):
    assert graph_neighbours(kind, n) == expected


def test_the_channel_delays_drops_and_gives_each_vehicle_its_slot():
    ch = AcousticChannel(ChannelSettings(frame_s=4.0, delay_s=2.0, loss=0.3, seed=5), 3, graph_neighbours("line", 3))
    # vehicle 1's slot at 4/3 s of each frame: in the 0.1 s step that begins at 1.3 s
    slots = {k: [t / 10 for t in range(0, 400) if ch.due(k, t / 10, 0.1)] for k in range(3)}
    assert slots[0][:3] == [0.0, 4.0, 8.0] and slots[1][:2] == pytest.approx([1.3, 5.3]) and len(slots[2]) == 10
    for k in range(2000):
        ch.send(1, CoordinationMessage(1, float(k), float(k)), float(k))
    assert ch.deliver(2000.5)[-1][1].stamp_s <= 1998.0  # what left at 1999 s is still under way (2 s)
    delivered = ch.delivered[1] + len(ch.deliver(1e9))
    assert ch.sent[1] == 2000 and delivered + ch.lost[1] == 4000  # broadcast to its two neighbours
    assert ch.lost[1] / 4000 == pytest.approx(0.3, abs=0.03)


def test_burst_losses_come_in_runs_and_a_silenced_modem_says_nothing():
    bursty = AcousticChannel(ChannelSettings(loss=0.05, burst_enter=0.1, burst_leave=0.3, seed=2), 2, [(1,), (0,)])
    lost = []
    for k in range(5000):
        before = bursty.lost[0]
        bursty.send(0, CoordinationMessage(0, 0.0, float(k)), float(k))
        lost.append(bursty.lost[0] > before)
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], np.array(lost, int), [0]]))))[::2]
    assert np.mean(runs) > 2.0  # independent losses at this rate would average about 1.1
    bursty.silenced.add(0)
    bursty.send(0, CoordinationMessage(0, 0.0, 1e5), 1e5)
    assert bursty.sent[0] == 5000


def test_bad_settings_are_refused_naming_the_field():
    with pytest.raises(CoordinationConfigError, match="gain_per_s = -0.1"):
        CoordinationSettings(gain_per_s=-0.1)
    with pytest.raises(CoordinationConfigError, match="max_correction_mps = nan"):
        CoordinationSettings(max_correction_mps=math.nan)
    with pytest.raises(ChannelConfigError, match="loss = 1.5"):
        ChannelSettings(loss=1.5)
    with pytest.raises(ChannelConfigError, match="burst_leave"):
        ChannelSettings(burst_enter=0.2, burst_leave=0.0)
    with pytest.raises(CoordinationConfigError, match="graph = 'star'"):
        graph_neighbours("star", 3)
    doc = {"name": "x", "formation": {"kind": "parallel_lawnmower", "vehicles": 9}}
    with pytest.raises(FleetConfigError, match="vehicles = 9"):
        fleet_from_document(doc)
    with pytest.raises(FleetConfigError, match="unknown field.*formation.speed"):
        fleet_from_document({"formation": {"kind": "in_line_circle", "speed": 3}})
    with pytest.raises(FleetConfigError, match="channel delay_s = -1"):
        fleet_from_document({"formation": {"kind": "in_line_circle"}, "channel": {"delay_s": -1}})


def test_three_vehicles_close_up_on_their_legs_over_a_lossy_channel():
    """30 m apart along-track at the start, 30 % of the messages lost, 2 s delay: after 200 s the three
    are abreast on their legs (their north coordinates within 1.5 m on the first leg) and on their
    paths, every message counted, and nobody lost."""
    fleet = dataclasses.replace(load_fleet("lawnmower_three"), duration_s=220.0)
    out = run_fleet(fleet)
    t, north = out["series"]["t"], out["series"]["north"]
    late = (t >= 200.0) & (t <= 210.0)  # on the first 300 m leg, heading north, abreast if coordinated
    assert np.all(np.ptp(north[late], axis=1) < 1.5), np.ptp(north[late], axis=1).max()
    assert np.ptp(north[0]) == pytest.approx(60.0)  # they started 30 m apart
    assert out["metrics"]["converged_s"] < 160.0 and out["lost"] == {}
    assert np.sqrt(np.nanmean(out["series"]["cross_track"][t > 100.0] ** 2)) < 0.2
    m = out["messages"]
    assert m["sent"] == [55, 55, 55] and m["delivered"][1] + m["lost"][1] == 2 * m["sent"][1]
    again = run_fleet(fleet)  # seeded: the same run
    assert np.array_equal(again["series"]["gamma"], out["series"]["gamma"], equal_nan=True)


def test_a_vehicle_lost_is_reported_and_the_others_keep_their_formation():
    fleet = dataclasses.replace(load_fleet("lawnmower_three"), graph="complete", lose={0: 150.0}, duration_s=300.0)
    out = run_fleet(fleet)
    assert list(out["lost"]) == [0] and out["lost"][0][0] == pytest.approx(150.0)
    t, gamma = out["series"]["t"], out["series"]["gamma"]
    assert np.all(np.isnan(gamma[t > 150.0, 0]))
    after = t > 240.0
    assert np.max(np.abs(gamma[after, 1] - gamma[after, 2])) < 1.0


def test_formations_put_each_vehicle_on_its_own_path_in_its_place():
    circle = formation_vehicles("in_line_circle", 3, spacing_m=40.0)
    assert [v.offset_m for v in circle] == [0.0, -40.0, -80.0]
    # each starts on the circle (radius 100 m about (0, 100))
    assert all(math.hypot(v.north_m, v.east_m - 100.0) == pytest.approx(100.0) for v in circle)
    rings = formation_vehicles("concentric_circles", 3, spacing_m=20.0)
    assert [v.scale for v in rings] == pytest.approx([1.0, 1.2, 1.4])
    legs = formation_vehicles("parallel_lawnmower", 3, spacing_m=50.0, along_spread_m=30.0)
    assert [(v.north_m, v.east_m) for v in legs] == [(0.0, 0.0), (-30.0, 50.0), (-60.0, 100.0)]
    assert {v.guidance["lawnmower_spacing_m"] for v in legs} == {150.0}
