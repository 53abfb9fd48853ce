#!/usr/bin/env python3
"""Write the Foxglove layout of the INFANTE stack (foxglove/infante.json) with Foxglove's own SDK.

  foxglove_layout.py            # (re)write foxglove/infante.json
  foxglove_layout.py --stdout   # print it

The layout: a 3-D view following the vehicle (base_link) in odom, with the path, the hull, the
line-of-sight aim point and the MPC's predicted path; plots of depth, pitch, heading (measured
and asked) and cross-track, the fins against their commands and, on a run flown on the estimate,
the estimate beside the truth (/infante/ground_truth/odometry), one unit per plot, the pitch
and fin axes set to their limits.

It is built with ``foxglove.layouts`` (the SDK's programmatic layouts) and written in the form
the Foxglove app exports and imports (Layouts -> Import from file): ``configById`` (each panel's
config under ``<type>!<id>``, its title as ``foxglovePanelTitle``), ``layout`` (a tree of
``first``/``second``/``direction``/``splitPercentage``), ``globalVariables``, ``userNodes``,
``playbackConfig`` (:func:`app_layout`). It works on a bag and on the live view.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import sys
from pathlib import Path

from _common import ArgumentParser, number  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "foxglove" / "infante.json"
#: A fleet's layout (--fleet N; the committed one is for lawnmower_three's three vehicles).
FLEET_OUT = REPO / "foxglove" / "fleet.json"


#: FoxQL modifiers that wrap an angle [rad] to (-pi, pi]: 2 atan(tan(x / 2)).
WRAP = ".@div(2).@tan.@atan.@mul(2)"

def build_layout(fin_limit_rad: float, pitch_limit_rad: float = 0.35):
    """The layout (a ``foxglove.layouts.Layout``)."""
    import foxglove.layouts as fl

    def series(path: str, label: str, color: str, dashed: bool = False):
        return fl.PlotSeries(value=path, label=label, color=color, enabled=True, timestamp_method="headerStamp",
                             line_style="dashed" if dashed else "solid")

    def plot(title: str, paths: list, low=None, high=None, unit: str = ""):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=paths, min_y_value=low, max_y_value=high, y_axis_label=unit, show_legend=True,
            legend_display="top", is_synced=True, x_axis_val="timestamp"))

    scene = fl.ThreeDeePanel(title="INFANTE 3D", config=fl.ThreeDeeConfig(
        follow_tf="base_link", fixed_frame="odom", follow_mode="follow-position",
        camera_state=fl.ThreeDeeCameraState(distance=40.0, perspective=True, phi=60.0, theta_offset=45.0),
        topics={
            "/infante/path": fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.3),
            "/infante/vehicle_marker": fl.BaseRendererRosMarkerTopicSettings(visible=True),
            "/infante/los_target": fl.BaseRendererRosMarkerTopicSettings(visible=True),
            # on the estimate, the truth as an arrow beside the estimated pose (base_link follows the estimate)
            "/infante/ground_truth/odometry": fl.BaseRendererPosesTopicSettings(visible=True, type="arrow"),
            "/infante/mpc_prediction": fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.2,
                                                                        gradient=("#00d1ffff", "#ff00ffff")),
        }))
    # odometry is ENU/FLU: depth is -z, NED pitch is minus the FLU pitch, compass heading is pi/2 - yaw
    depth = plot("depth [m] (down)", [
        series("/infante/depth.depth_m", "depth", "#1f77b4"),
        series("/infante/ground_truth/odometry.pose.pose.position.z.@negative", "depth (truth, on the estimate)",
               "#17becf", dashed=True),
        series("/infante/setpoint.depth_m", "setpoint", "#ff7f0e", dashed=True)], unit="m")
    pitch = plot(f"pitch [rad] (axis: +/-{pitch_limit_rad} rad, the campaigns' bound)", [
        series("/infante/odometry.pose.pose.orientation.@rpy.pitch.@negative", "pitch (NED, nose up +)", "#2ca02c"),
        series("/infante/setpoint.pitch_rad", "setpoint", "#ff7f0e", dashed=True)],
        -pitch_limit_rad, pitch_limit_rad, "rad")
    # compass heading (NED yaw) = pi/2 - the ENU yaw of the odometry's quaternion, which lands in
    # [-pi/2, 3pi/2]; the setpoint is in [-pi, pi]. Both are drawn wrapped the same way, to (-pi, pi]:
    # FoxQL has no wrap nor atan2, but 2 atan(tan(x / 2)) is x wrapped (tan(x/2) has period 2 pi).
    heading = plot("heading [rad] (compass, NED, wrapped to (-pi, pi])", [
        series(f"/infante/odometry.pose.pose.orientation.@rpy.yaw.@negative.@add(1.5707963267948966){WRAP}",
               "heading (measured)", "#9467bd"),
        series(f"/infante/ground_truth/odometry.pose.pose.orientation.@rpy.yaw.@negative.@add(1.5707963267948966)"
               f"{WRAP}", "heading (truth, on the estimate)", "#17becf", dashed=True),
        series(f"/infante/setpoint.heading_rad{WRAP}", "setpoint", "#ff7f0e", dashed=True)], unit="rad")
    # a run flown on the estimate: the estimate (/infante/odometry) and the truth side by side, ENU x = east
    navigation = plot("navigation: east and north, estimate and truth [m]", [
        series("/infante/odometry.pose.pose.position.x", "east (estimate)", "#1f77b4"),
        series("/infante/ground_truth/odometry.pose.pose.position.x", "east (truth)", "#1f77b4", dashed=True),
        series("/infante/odometry.pose.pose.position.y", "north (estimate)", "#2ca02c"),
        series("/infante/ground_truth/odometry.pose.pose.position.y", "north (truth)", "#2ca02c", dashed=True)],
        unit="m")
    # the Lyapunov follower (guidance_law 'lyapunov'): its virtual target is /infante/los_target in the 3D
    # panel, and the vehicle's errors in the target's frame here (NaN, so not drawn, with a LOS law)
    cross_track = plot("cross-track error [m]; the virtual target's along/cross errors", [
        series("/infante/setpoint.cross_track_error_m", "cross-track", "#d62728"),
        series("/infante/setpoint.along_track_error_m", "along-track to the virtual target", "#8c564b", dashed=True),
        series("/infante/setpoint.target_cross_track_m", "cross-track to the virtual target", "#e377c2",
               dashed=True)], unit="m")
    fins = plot(f"fins [rad] (axis: the deflection limit +/-{fin_limit_rad:.3f} rad)", [
        series("/infante/actuator_state.bow_plane_rad", "bow", "#1f77b4"),
        series("/infante/actuator_state.stern_plane_rad", "stern", "#2ca02c"),
        series("/infante/actuator_state.rudder_rad", "rudder", "#9467bd"),
        series("/infante/actuator_command.bow_plane_rad", "bow command", "#1f77b4", dashed=True),
        series("/infante/actuator_command.stern_plane_rad", "stern command", "#2ca02c", dashed=True),
        series("/infante/actuator_command.rudder_rad", "rudder command", "#9467bd", dashed=True)],
        -fin_limit_rad, fin_limit_rad, "rad")
    plots = fl.SplitContainer(direction="column",
                              items=[fl.SplitItem(content=p) for p in (depth, pitch, heading, cross_track, fins,
                                                                       navigation)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.3, content=scene), fl.SplitItem(proportion=1.0, content=plots)]))


def build_fleet_layout(vehicles: int):
    """A fleet's layout: every vehicle in one 3-D view from ``map``, and their depths, speeds and consensus."""
    import foxglove.layouts as fl

    colours = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")
    names = [f"/infante_{k + 1}" for k in range(vehicles)]

    def series(path: str, label: str, color: str, dashed: bool = False):
        return fl.PlotSeries(value=path, label=label, color=color, enabled=True, timestamp_method="headerStamp",
                             line_style="dashed" if dashed else "solid")

    def plot(title: str, paths: list, unit: str):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=paths, y_axis_label=unit, show_legend=True, legend_display="top", is_synced=True,
            x_axis_val="timestamp"))

    topics = {}
    for n in names:
        topics[f"{n}/path"] = fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.3)
        topics[f"{n}/vehicle_marker"] = fl.BaseRendererRosMarkerTopicSettings(visible=True)
        topics[f"{n}/los_target"] = fl.BaseRendererRosMarkerTopicSettings(visible=True)
    scene = fl.ThreeDeePanel(title="INFANTE fleet 3D", config=fl.ThreeDeeConfig(
        follow_tf="map", fixed_frame="map", follow_mode="follow-none",
        camera_state=fl.ThreeDeeCameraState(distance=400.0, perspective=True, phi=30.0, theta_offset=45.0),
        topics=topics))
    depth = plot("depth [m] (down), every vehicle",
                 [series(f"{n}/depth.depth_m", n, c) for n, c in zip(names, colours)], "m")
    speed = plot("speed the consensus asks [m/s]",
                 [series(f"{n}/formation_speed.speed_mps", n, c) for n, c in zip(names, colours)], "m/s")
    disagreement = plot("disagreement with the neighbours heard [m]",
                        [series(f"{n}/formation_speed.disagreement_m", n, c) for n, c in zip(names, colours)], "m")
    target = plot("virtual target's progress along its path [m]",
                  [series(f"{n}/setpoint.target_s_m", n, c) for n, c in zip(names, colours)], "m")
    plots = fl.SplitContainer(direction="column",
                              items=[fl.SplitItem(content=p) for p in (depth, speed, disagreement, target)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.3, content=scene), fl.SplitItem(proportion=1.0, content=plots)]))


#: The app's panel type ids for the SDK's panel types.
APP_PANEL_TYPES = {"ThreeDee": "3D", "Plot": "Plot"}


def app_layout(sdk_layout: dict) -> dict:
    """The SDK's layout document (``Layout.to_json()``, parsed) in the form the Foxglove app imports.

    Panels become ``configById`` entries named ``<app type>!<n>``; an SDK split of N items becomes
    the app's binary tree, each level giving its first item its share of the proportions.
    """
    config_by_id: dict[str, dict] = {}

    def node(content: dict):
        kind = content["type"]
        if kind == "panel":
            panel_type = APP_PANEL_TYPES.get(content["panelType"], content["panelType"])
            panel_id = f"{panel_type}!infante{len(config_by_id)}"
            config = dict(content.get("config", {}))
            if content.get("title"):
                config["foxglovePanelTitle"] = content["title"]
            config_by_id[panel_id] = config
            return panel_id
        if kind != "split":
            raise ValueError(f"layout content type {kind!r} has no app form here")
        items = content["items"]
        if len(items) == 1:
            return node(items[0]["content"])
        shares = [float(item.get("proportion", 1.0)) for item in items]
        return {"first": node(items[0]["content"]),
                "second": node({"type": "split", "direction": content["direction"], "items": items[1:]}),
                "direction": content["direction"], "splitPercentage": round(100.0 * shares[0] / sum(shares), 3)}

    tree = node(sdk_layout["content"])
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": tree}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stdout", action="store_true", help="print the layout instead of writing it")
    parser.add_argument("--fleet", type=number(2, 8, integer=True), default=None, metavar="N",
                        help=f"the layout of a fleet of N vehicles (/infante_1 ..), written to {FLEET_OUT.name}")
    args = parser.parse_args(argv)
    import json

    from infante_sim.params import load_parameters

    if args.fleet is not None:
        sdk, out = json.loads(build_fleet_layout(args.fleet).to_json()), FLEET_OUT
    else:
        sdk, out = json.loads(build_layout(load_parameters().fin_limit).to_json()), OUT
    text = json.dumps(app_layout(sdk), indent=2) + "\n"
    if args.stdout:
        sys.stdout.write(text)
        return 0
    out.parent.mkdir(exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
