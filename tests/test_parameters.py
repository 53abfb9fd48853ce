"""Parameters: read once means read_only (a set is refused, not silently ignored); one range per quantity."""

from __future__ import annotations

from infante_core.ranges import DEPTH_M, SPEED_MPS
from rclpy.parameter import Parameter


def _nodes(ros, tmp_path):
    from infante_bag.recorder_node import RecorderNode
    from infante_control.nodes.gs_node import GsNode
    from infante_control.nodes.guidance_node import GuidanceNode
    from infante_control.nodes.mpc_node import MpcNode
    from infante_sim.sim_node import SimNode

    live = [Parameter("live_parameters", value="depth_m, lookahead_m")]
    return {"sim": ros.add(SimNode(context=ros.context)), "mpc": ros.add(MpcNode(context=ros.context)),
            "gs": ros.add(GsNode(context=ros.context)),
            "guidance": ros.add(GuidanceNode(context=ros.context, parameter_overrides=live)),
            "recorder": ros.add(RecorderNode(bag=str(tmp_path / "b"), context=ros.context))}


def test_parameters_read_once_refuse_a_set_and_guidance_applies_its_own_live(ros, tmp_path):
    nodes = _nodes(ros, tmp_path)
    for name, node in nodes.items():
        for pname in node._parameters:
            if pname in ("use_sim_time", "start_type_description_service"):  # rclpy's own
                continue
            descriptor = node.describe_parameter(pname)
            live = name == "guidance" and pname in ("depth_m", "lookahead_m")
            assert descriptor.read_only is not live, f"{name}.{pname}: read_only={descriptor.read_only}"
    result = nodes["mpc"].set_parameters([Parameter("preset", value="seed")])[0]
    assert not result.successful and "read-only" in result.reason
    for name, node in nodes.items():  # rclpy declares use_sim_time writable: the guard refuses it
        refused = node.set_parameters([Parameter("use_sim_time", value=name == "sim")])[0]
        assert not refused.successful and "read-only while it runs" in refused.reason, name
    guidance = nodes["guidance"]
    assert not guidance.set_parameters([Parameter("speed_mps", value=1.0)])[0].successful  # not listed as live
    assert guidance.set_parameters([Parameter("depth_m", value=25.0)])[0].successful
    assert guidance.core.update(0.0, 0.0, 0.0).depth_m == 25.0
    refused = guidance.set_parameters([Parameter("lookahead_m", value=-3.0)])[0]
    assert not refused.successful and "lookahead" in refused.reason
    nodes["recorder"].close()


def test_one_range_per_quantity(ros, tmp_path):
    nodes = _nodes(ros, tmp_path)

    def bounds(node, name):
        r = node.describe_parameter(name).floating_point_range[0]
        return (r.from_value, r.to_value)

    for key in ("sim", "mpc", "gs"):
        assert bounds(nodes[key], "initial_speed_mps") == tuple(SPEED_MPS), key
    assert bounds(nodes["sim"], "initial_depth_m") == tuple(DEPTH_M)
    assert bounds(nodes["guidance"], "depth_rating_m")[1] == DEPTH_M.high
    nodes["recorder"].close()
