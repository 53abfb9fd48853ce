#!/usr/bin/env python3
"""Write the Foxglove layout of the INFANTE stack (foxglove/infante.json) with Foxglove's own SDK.

  foxglove_layout.py            # (re)write foxglove/infante.json
  foxglove_layout.py --stdout   # print it

The layout: a 3-D view following the vehicle (base_link) in odom, with the path, the hull, the
line-of-sight aim point and the MPC's predicted path; plots of depth, pitch, heading and the
fins against their setpoints, the fins' axes set to their deflection limit. It is built with
``foxglove.layouts`` (the SDK's programmatic layouts), so its format is the one Foxglove reads;
import it in Foxglove with Layouts -> Import from file. It works on a bag and on the live view.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "foxglove" / "infante.json"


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
            "/infante/mpc_prediction": fl.BaseRendererPosesTopicSettings(visible=True, type="line", line_width=0.2,
                                                                        gradient=("#00d1ffff", "#ff00ffff")),
        }))
    # odometry is ENU/FLU: depth is -z, NED pitch is minus the FLU pitch, compass heading is pi/2 - yaw
    depth = plot("depth [m] (down)", [
        series("/infante/depth.depth_m", "depth", "#1f77b4"),
        series("/infante/setpoint.depth_m", "setpoint", "#ff7f0e", dashed=True)], unit="m")
    pitch = plot(f"pitch [rad] (axis: +/-{pitch_limit_rad} rad, the campaigns' bound)", [
        series("/infante/odometry.pose.pose.orientation.@rpy.pitch.@negative", "pitch (NED, nose up +)", "#2ca02c"),
        series("/infante/setpoint.pitch_rad", "setpoint", "#ff7f0e", dashed=True)],
        -pitch_limit_rad, pitch_limit_rad, "rad")
    heading = plot("heading / cross-track", [
        series("/infante/setpoint.heading_rad", "heading setpoint (compass)", "#ff7f0e", dashed=True),
        series("/infante/setpoint.cross_track_error_m", "cross-track [m]", "#d62728")])
    fins = plot(f"fins [rad] (axis: the deflection limit +/-{fin_limit_rad:.3f} rad)", [
        series("/infante/actuator_state.bow_plane_rad", "bow", "#1f77b4"),
        series("/infante/actuator_state.stern_plane_rad", "stern", "#2ca02c"),
        series("/infante/actuator_state.rudder_rad", "rudder", "#9467bd"),
        series("/infante/actuator_command.bow_plane_rad", "bow command", "#1f77b4", dashed=True),
        series("/infante/actuator_command.stern_plane_rad", "stern command", "#2ca02c", dashed=True),
        series("/infante/actuator_command.rudder_rad", "rudder command", "#9467bd", dashed=True)],
        -fin_limit_rad, fin_limit_rad, "rad")
    plots = fl.SplitContainer(direction="column",
                              items=[fl.SplitItem(content=p) for p in (depth, pitch, heading, fins)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.3, content=scene), fl.SplitItem(proportion=1.0, content=plots)]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stdout", action="store_true", help="print the layout instead of writing it")
    args = parser.parse_args(argv)
    import json

    from infante_sim.params import load_parameters

    text = json.dumps(json.loads(build_layout(load_parameters().fin_limit).to_json()), indent=2) + "\n"
    if args.stdout:
        sys.stdout.write(text)
        return 0
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
