"""Recovery from fin upsets (off-nominal integrity): a foreign command holds one fin for a while.

Goal (both controllers): after every bow or stern upset of 0.1-0.3 rad lasting 0.5-2 s, depth
back within 0.1 m of the setpoint and pitch within 0.02 rad of trim in at most 60 s, and pitch
never beyond 0.5 rad. Pure core: the simulator, the autopilot, and the upset overriding one fin at
every simulator step (as a foreign publisher at 1 kHz would).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_control.mpc.autopilot import MpcAutopilot, load_preset
from infante_control.scheduled.autopilot import GsAutopilot
from infante_missions.closed_loop import FinUpset, run
from infante_sim.params import load_parameters
from infante_sim.simulator import Simulator

PARAMS = load_parameters()
UPSETS = [(fin, value, duration) for fin, value, duration in
          itertools.product(("bow", "stern"), (0.1, 0.2, 0.3, -0.3), (0.5, 2.0))]
START_S, DEPTH_M, RECOVERY_S = 30.0, 10.0, 60.0


def recovery(controller: str, fin: str, value: float, duration: float) -> dict:
    """One upset at 10 m and 2 m/s; when the vehicle is back (depth 0.1 m, pitch 0.02 rad) for good."""
    sim = Simulator(PARAMS, dt=0.01, initial_depth=DEPTH_M)
    autopilot = MpcAutopilot(PARAMS, load_preset("tuned")) if controller == "mpc" else GsAutopilot(PARAMS)
    guidance = Guidance(DepthProfile("constant", depth_m=DEPTH_M), SpeedProfile(2.0))
    end = START_S + duration
    out = run(sim, autopilot, guidance, end + RECOVERY_S, FinUpset(fin, value, START_S, duration))
    o = out["odometry"]
    t, z, theta = o["t"], o["z"], o["theta"]
    trim = theta[np.searchsorted(t, START_S) - 1]
    off = (np.abs(z - DEPTH_M) > 0.1) | (np.abs(theta - trim) > 0.02)
    late = np.nonzero(off & (t >= START_S))[0]
    back_after = float(t[late[-1]] - end) if len(late) else 0.0
    return {"back_after_s": back_after, "recovered": not off[-1] and back_after < RECOVERY_S - 1.0,
            "pitch_max_rad": float(np.max(np.abs(theta))), "fallback_steps": out["metrics"]["fallback_steps"]}


def sweep(controller: str) -> list[tuple]:
    return [(upset, recovery(controller, *upset)) for upset in UPSETS]


def test_mpc_recovers_from_every_upset():
    """Measured: the worst case is a 2 s bow upset of 0.3 rad, back after 4.8 s, pitch 0.075 rad.

    Before the escalation (shifted plan, cold start, safe) and the measured fins as the applied
    input, a 0.3 rad bow upset of 0.5-1 s drove the pitch past 1.1 rad and the depth to 23 m."""
    results = sweep("mpc")
    failed = [(u, r) for u, r in results if not r["recovered"] or r["pitch_max_rad"] > 0.5]
    assert not failed, failed
    assert max(r["back_after_s"] for _, r in results) <= 15.0  # measured 4.8 s: far within the 60 s goal


def test_gs_recovers_from_every_upset():
    """Measured: the worst case is a 2 s bow upset of 0.3 rad, back after 4.4 s (pitch 0.061 rad); the
    largest pitch 0.124 rad (stern 0.3 rad for 2 s). With one integrator for two fins (the neutral mode)
    bow upsets of 0.2-0.3 rad left pitch offsets of 0.03-0.08 rad for good."""
    results = sweep("gs")
    failed = [(u, r) for u, r in results if not r["recovered"] or r["pitch_max_rad"] > 0.5]
    assert not failed, failed
    assert max(r["back_after_s"] for _, r in results) <= 15.0


def test_the_mpc_estimator_takes_the_measured_fins_as_the_applied_input():
    """During an override the input disturbance estimate stays small: the estimator knows the input.

    With the MPC's own command assumed applied instead, the same 0.3 rad bow override shows up as
    a large heave/pitch acceleration disturbance."""

    def disturbance_peak(feed_fins: bool) -> float:
        sim = Simulator(PARAMS, dt=0.01, initial_depth=DEPTH_M)
        ap = MpcAutopilot(PARAMS, load_preset("tuned"))
        guidance = Guidance(DepthProfile("constant", depth_m=DEPTH_M), SpeedProfile(2.0))
        inner = ap.step
        ap.step = lambda meas, sp, fins=None: inner(meas, sp, fins if feed_fins else None)
        peak = [0.0]
        original = ap.vertical.step

        def spy(*args, **kwargs):
            result = original(*args, **kwargs)
            peak[0] = max(peak[0], float(np.max(np.abs(ap.vertical.x_hat[ap.vertical.n:]))))
            return result

        ap.vertical.step = spy
        run(sim, ap, guidance, 36.0, FinUpset("bow", 0.3, 30.0, 2.0))
        return peak[0]

    with_fins, without = disturbance_peak(True), disturbance_peak(False)
    assert with_fins < 0.25 * without, (with_fins, without)


@pytest.mark.slow  # > 10 s; still part of make test
def test_mpc_recovers_from_a_foreign_publisher_through_ros(ros, tmp_path):
    """Paced at 10x: a foreign node commands bow +0.2 rad at up to 1 kHz (wall) for 2 s of sim time
    (however long that takes in wall time); the MPC node, fed the measured fins, brings depth and pitch back."""
    import time

    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from infante_bag.bag_reader import load_series
    from infante_bag.recorder_node import RecorderNode
    from infante_control.nodes.guidance_node import GuidanceNode
    from infante_control.nodes.mpc_node import MpcNode
    from infante_missions.scenario import load_scenario, stack_parameters
    from infante_msgs.msg import ActuatorCommand
    from infante_ros import topics
    from infante_ros.conversions import time_to_ros
    from infante_ros.qos import qos_from_spec
    from infante_sim.sim_node import SimNode

    scenario = load_scenario("seed_mpc_pulse")
    plan = stack_parameters(scenario, "mpc", str(tmp_path / "bag"))
    plan["guidance"].update(depth_profile="constant", depth_m=10.0)
    plan["sim"].update(mode="paced", real_time_factor=10.0, duration_s=0.0, refuse_interference=False)
    sim_time = [Parameter("use_sim_time", value=True)]
    rec = ros.add(RecorderNode(context=ros.context, parameter_overrides=sim_time + [
        Parameter("bag", value=str(tmp_path / "bag"))]))
    ros.add(GuidanceNode(context=ros.context, parameter_overrides=sim_time + [
        Parameter(k, value=v) for k, v in plan["guidance"].items()]))
    ros.add(MpcNode(context=ros.context, parameter_overrides=sim_time + [
        Parameter(k, value=v) for k, v in plan["mpc"].items()]))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter(k, value=v)
                                                                    for k, v in plan["sim"].items()]))
    foe = ros.add(Node("foe", context=ros.context))
    pub = foe.create_publisher(ActuatorCommand, topics.ACTUATOR_COMMAND.name, qos_from_spec(topics.ACTUATOR_COMMAND))
    # generous wall timeouts (conditions, not rates): paced at 10x is 2 s of wall for 20 s of sim on a quiet
    # machine, 20 s or more at a load of 8
    assert ros.spin_until(lambda: sim.started, 120)
    assert ros.spin_until(lambda: sim.sim.time >= 20.0, 600)
    start = sim.sim.time
    wall_end = time.monotonic() + 120.0  # generous: the attack lasts 2 s of sim time, however slow the machine
    while sim.sim.time < start + 2.0 and time.monotonic() < wall_end:
        msg = ActuatorCommand(bow_plane_rad=0.2, stern_plane_rad=0.0, rudder_rad=0.0, thrust_n=150.0, source="foe")
        msg.header.stamp = time_to_ros(sim.sim.time)
        pub.publish(msg)
        ros.executor.spin_once(timeout_sec=0.001)
    end = sim.sim.time
    assert ros.spin_until(lambda: sim.sim.time >= end + 60.0, 600)
    rec.close()
    s = load_series(tmp_path / "bag")
    o = s.odometry
    foreign = s.command["source"] == "foe"
    assert foreign.sum() > 50  # the upset is in the bag, told apart by its source
    assert end - start >= 2.0
    assert np.max(np.abs(o["theta"])) < 0.5
    late = o["t"] > end + 55.0
    assert np.max(np.abs(o["z"][late] - 10.0)) < 0.1 and np.max(np.abs(o["theta"][late])) < 0.02
