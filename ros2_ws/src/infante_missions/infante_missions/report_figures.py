"""The mission report's figures, described once and drawn twice: zoomable in the HTML, PNG on disk.

:func:`report_figures` turns the runs' series into :class:`Figure` descriptions (pure data: the
traces, the reference lines with their names, the windows a figure marks, a caption saying what it
shows and why); :func:`figure_html` draws one with plotly.js (embedded once in the page by
:func:`plotly_script`, so the report works offline) and :func:`figure_png` with matplotlib.

One figure per measure of the table that matters: depth and its error, pitch with the MPC's real
limit named, heading and its setpoint (both wrapped to (-180, 180] deg), the cross-track error
against time with its steady window marked, the fins commanded against measured with their limits,
speed and its setpoint, the XY track, and a run flown on the estimate's navigation error against
its 3 sigma. Signals are thinned for drawing by keeping each bucket's first, lowest, highest and
last sample (:func:`thin`): every peak and transient survives, a 60 001-sample series becomes a few
thousand points.
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
from pathlib import Path

import numpy as np

#: Points per drawn signal at most (buckets of 4 kept samples).
MAX_POINTS = 4000

#: One colour per run, the same in every figure (matplotlib's tab10, which plotly's default is too).
RUN_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


@dataclasses.dataclass
class Trace:
    """One signal: ``x`` [s, or m for a track], ``y`` in the panel's unit."""

    x: np.ndarray
    y: np.ndarray
    name: str
    colour: str = "#000000"
    dash: str = "solid"  # solid, dash, dot
    step: bool = False  # a held value (a setpoint, a command): drawn as steps
    width: float = 1.5

    def __post_init__(self) -> None:
        self.x, self.y = thin(self.x, self.y)  # drawn twice (page, PNG): thinned once


@dataclasses.dataclass
class Level:
    """A horizontal reference line with its name (a limit, zero)."""

    y: float
    name: str
    colour: str = "#555555"


@dataclasses.dataclass
class Window:
    """A shaded span of the x axis with its name (the window a table figure is measured over)."""

    x0: float
    x1: float
    name: str


@dataclasses.dataclass
class Panel:
    """One plot of a figure: its traces on one y axis [``ylabel``], the levels and windows it marks."""

    ylabel: str
    traces: list[Trace]
    levels: list[Level] = dataclasses.field(default_factory=list)
    windows: list[Window] = dataclasses.field(default_factory=list)
    invert: bool = False  # depth: down is down
    include_zero: bool = False  # an error's axis shows where zero is


@dataclasses.dataclass
class Figure:
    """A figure of the report: panels stacked on one x axis, a title and a caption saying what it shows."""

    key: str  # the file stem and the HTML id
    title: str
    caption: str  # what it shows, what to look at
    panels: list[Panel]
    xlabel: str = "time [s]"
    equal_aspect: bool = False  # a track: metres are metres both ways
    panel_height_px: int = 260


def thin(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most about ``max_points`` samples of (x, y), each bucket's first, lowest, highest and last kept.

    The extremes of every bucket survive (an overshoot, a saturation, a spike), in time order.

    Examples
    --------
    >>> x = np.arange(100_000.0); y = np.sin(x / 1000.0); y[54_321] = 5.0
    >>> tx, ty = thin(x, y, 400)
    >>> len(tx) <= 400, float(ty.max()), bool(np.all(np.diff(tx) >= 0))
    (True, 5.0, True)
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = len(x)
    if n <= max_points:
        return x, y
    buckets = max(1, max_points // 4 - 1)
    k = n // buckets  # samples per bucket; the last (n - buckets k) samples form one more bucket
    m = buckets * k
    rows = y[:m].reshape(buckets, k)
    base = np.arange(buckets) * k
    lowest = base + np.argmin(np.where(np.isnan(rows), np.inf, rows), axis=1)
    highest = base + np.argmax(np.where(np.isnan(rows), -np.inf, rows), axis=1)
    keep = [base, base + k - 1, lowest, highest, np.flatnonzero(np.isnan(y))]  # a NaN is a gap: kept
    if m < n:
        tail = y[m:]
        keep += [np.array([m + int(np.argmin(np.where(np.isnan(tail), np.inf, tail))),
                           m + int(np.argmax(np.where(np.isnan(tail), -np.inf, tail))), n - 1])]
    index = np.unique(np.concatenate(keep))
    return x[index], y[index]


def wrapped_deg(t, angle_rad) -> tuple[np.ndarray, np.ndarray]:
    """(times, degrees in (-180, 180]) of angles [rad], with a gap where the wrap jumps.

    The gap is a NaN (so no line crosses the plot) at the next sample's time.

    >>> t, deg = wrapped_deg([0.0, 1.0, 2.0, 3.0], np.radians([170.0, 179.0, -179.0, -170.0]))
    >>> t.tolist(), deg.round(1).tolist()
    ([0.0, 1.0, 2.0, 2.0, 3.0], [170.0, 179.0, nan, -179.0, -170.0])
    """
    t = np.asarray(t, dtype=float)
    deg = np.degrees(np.angle(np.exp(1j * np.asarray(angle_rad, dtype=float))))
    if len(deg) < 2:
        return t, deg
    jumps = np.flatnonzero(np.abs(np.diff(deg)) > 180.0) + 1
    return np.insert(t, jumps, t[jumps]), np.insert(deg, jumps, np.nan)


def _vehicle(s):
    """What the vehicle did: the ground truth of a run flown on the estimate, else its odometry."""
    return s.ground_truth if len(s.ground_truth.get("t", [])) else s.odometry


def _hold(t_query, t, values):
    """The held (zero-order) value of a setpoint at ``t_query`` (NaN before its first sample)."""
    t, values = np.asarray(t, dtype=float), np.asarray(values, dtype=float)
    if not len(t):
        return np.full(len(t_query), np.nan)
    i = np.searchsorted(t, t_query, side="right") - 1
    out = values[np.clip(i, 0, len(values) - 1)]
    return np.where(i >= 0, out, np.nan)


def _max_abs(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.nanmax(np.abs(values))) if len(values) and np.isfinite(values).any() else math.nan


def report_figures(series: dict, fin_limit: float, context: dict | None = None) -> list[Figure]:
    """The report's figures for runs ``{name: Series}`` (see the module docstring).

    ``context`` (all optional): ``pitch_limit_rad`` and ``mpc_preset`` (the MPC's soft pitch limit
    and its preset, drawn and named on the pitch panel), ``steady_from_s`` {run: s} (where the
    cross-track error's steady window begins: after the first lap or leg), ``cross_track``
    {run: (t, e)} (the cross-track error to draw; a run flown on the estimate's true one).
    """
    context = context or {}
    names = list(series)
    colour = {n: RUN_COLOURS[i % len(RUN_COLOURS)] for i, n in enumerate(names)}
    first = series[names[0]]
    sp = first.setpoint
    figures = []

    # --- depth and its error
    depth = Panel("depth [m] (down)", [], invert=True)
    error = Panel("depth - setpoint [m]", [], levels=[Level(0.0, "zero")], include_zero=True)
    if len(sp.get("t", [])):
        depth.traces.append(Trace(sp["t"], sp["depth_m"], "setpoint", "#000000", "dash", step=True))
    for n, s in series.items():
        v = _vehicle(s)
        depth.traces.append(Trace(v["t"], v["z"], n, colour[n]))
        if len(s.setpoint.get("t", [])):
            error.traces.append(Trace(v["t"], v["z"] - _hold(v["t"], s.setpoint["t"], s.setpoint["depth_m"]), n,
                                      colour[n]))
    figures.append(Figure(
        "depth", "Depth and its error",
        "The depth (positive down) against its setpoint, and the error below it: the overshoot, the rise "
        "and settling times and the steady-state error of the table are read off these. The two "
        "controllers' depths lie close together at this scale: the error panel separates them, and a "
        "drag on either panel zooms into a step (double-click to reset).", [depth, error]))

    # --- pitch with its real limit
    pitch = Panel("pitch [rad]", [Trace(_vehicle(s)["t"], _vehicle(s)["theta"], n, colour[n])
                                  for n, s in series.items()])
    limit = context.get("pitch_limit_rad")
    words = []
    if limit is not None and "mpc" in names:
        preset = context.get("mpc_preset", "")
        pitch.levels += [Level(limit, f"MPC soft pitch limit +{limit:g} rad (preset '{preset}')", "#d62728"),
                         Level(-limit, f"MPC soft pitch limit -{limit:g} rad", "#d62728")]
        words.append(f"The red lines are the MPC's soft pitch limit, +/-{limit:g} rad (preset '{preset}'): soft, "
                     f"so a crossing is paid for in its cost, not forbidden.")
        peak = _max_abs(_vehicle(series["mpc"])["theta"])
        if math.isfinite(peak):
            words.append(f"The MPC's largest |pitch| is {peak:.3f} rad.")
    if "gs" in names:
        peak = _max_abs(_vehicle(series["gs"])["theta"])
        largest = f": its largest |pitch| is {peak:.3f} rad" if math.isfinite(peak) else ""
        past = ", past the MPC limit" if limit is not None and math.isfinite(peak) and peak > limit else ""
        words.append(f"The gain-scheduled controller has no pitch constraint (its H-infinity design bounds the "
                     f"depth loop's gain, not the pitch){largest}{past}.")
    figures.append(Figure("pitch", "Pitch", "The pitch angle (positive nose up). " + " ".join(words), [pitch]))

    # --- heading and its setpoint, wrapped the same way
    if len(sp.get("t", [])) and np.isfinite(np.asarray(sp["heading_rad"], dtype=float)).any():
        head = Panel("heading [deg], (-180, 180]", [])
        herr = Panel("heading - setpoint [deg]", [], levels=[Level(0.0, "zero")], include_zero=True)
        head.traces.append(Trace(*wrapped_deg(sp["t"], sp["heading_rad"]), "setpoint", "#000000", "dash", step=True))
        for n, s in series.items():
            v = _vehicle(s)
            head.traces.append(Trace(*wrapped_deg(v["t"], v["psi"]), n, colour[n]))
            if len(s.setpoint.get("t", [])):
                e = np.angle(np.exp(1j * (v["psi"] - _hold(v["t"], s.setpoint["t"], s.setpoint["heading_rad"]))))
                herr.traces.append(Trace(v["t"], np.degrees(e), n, colour[n]))
        figures.append(Figure(
            "heading", "Heading and its setpoint",
            "The heading (from north, clockwise) and the guidance's heading setpoint, both wrapped to "
            "(-180, 180] deg (a gap where a curve wraps), and their difference wrapped: on a path this is "
            "the guidance's commanded course correction as the autopilot flies it.", [head, herr]))

    # --- cross-track against time, the steady window marked
    cross = context.get("cross_track") or {}
    if cross:
        panel = Panel("cross-track error [m]", [], levels=[Level(0.0, "on the path")], include_zero=True)
        starts = {}
        for n, (t, e) in cross.items():
            panel.traces.append(Trace(t, e, n, colour.get(n, "#000000")))
            start = (context.get("steady_from_s") or {}).get(n)
            if start is not None and math.isfinite(start) and len(t):
                starts[n] = (float(start), float(t[-1]))
        if starts and max(a for a, _ in starts.values()) - min(a for a, _ in starts.values()) < 1.0:
            panel.windows.append(Window(min(a for a, _ in starts.values()), max(b for _, b in starts.values()),
                                        "steady window (after the first lap/leg)"))
        else:
            panel.windows += [Window(a, b, f"{n}: steady window (after the first lap/leg)")
                              for n, (a, b) in starts.items()]
        figures.append(Figure(
            "cross_track", "Cross-track error against time",
            "The signed distance from the path (positive right of it, facing along it) against time. The shaded "
            "span is the steady window of the table's 'cross-track RMS after the first lap/leg': the XY track "
            "cannot show centimetres, this can (zoom into the window).", [panel]))

    # --- fins, commanded against measured, with their limits
    fins = []
    for fin in ("bow", "stern", "rudder"):
        panel = Panel(f"{fin} [rad]", [], levels=[
            Level(fin_limit, f"fin limit +{fin_limit:.3f} rad ({math.degrees(fin_limit):.0f} deg)", "#555555"),
            Level(-fin_limit, f"fin limit -{fin_limit:.3f} rad", "#555555")])
        for n, s in series.items():
            if len(s.command.get("t", [])):
                panel.traces.append(Trace(s.command["t"], s.command[fin], f"{n} commanded", colour[n], "dot",
                                          step=True, width=1.0))
            if len(s.actuators.get("t", [])):
                panel.traces.append(Trace(s.actuators["t"], s.actuators[fin], f"{n} measured", colour[n]))
        fins.append(panel)
    figures.append(Figure(
        "fins", "Fins: commanded and measured",
        f"Each fin's command (dotted, held between controller steps) and its measured deflection (solid, after "
        f"the actuator's rate limit and lag), against the mechanical limit +/-{fin_limit:.3f} rad. The table's "
        f"fin RMS and saturated time are measured on the solid curves.", fins, panel_height_px=200))

    # --- speed and its setpoint
    speed = Panel("surge speed u [m/s]", [])
    if len(sp.get("t", [])):
        speed.traces.append(Trace(sp["t"], sp["surge_speed_mps"], "setpoint", "#000000", "dash", step=True))
    for n, s in series.items():
        speed.traces.append(Trace(_vehicle(s)["t"], _vehicle(s)["u"], n, colour[n]))
    figures.append(Figure("speed", "Surge speed and its setpoint",
                          "The surge speed through the water against the guidance's speed setpoint (the path "
                          "follower's surge control moves it; the LOS laws hold it).", [speed]))

    # --- the track
    track = Panel("north [m]", [])
    path = next((s.path_xy_ned for s in series.values() if s.path_xy_ned is not None and len(s.path_xy_ned)), None)
    if path is not None:
        track.traces.append(Trace(path[:, 1], path[:, 0], "path", "#000000", "dash"))
    for n, s in series.items():
        track.traces.append(Trace(_vehicle(s)["y"], _vehicle(s)["x"], n, colour[n]))
        if len(s.ground_truth.get("t", [])):
            track.traces.append(Trace(s.odometry["y"], s.odometry["x"], f"{n} (estimate)", colour[n], "dot"))
    figures.append(Figure("track", "Track (north-east, from above)",
                          "Where the vehicle went, north up, east right, metres both ways; a run flown on the "
                          "estimate is drawn as it truly went, its estimate dotted.", [track], xlabel="east [m]",
                          equal_aspect=True, panel_height_px=560))

    # --- navigation error against its 3 sigma
    if any(len(s.ground_truth.get("t", [])) for s in series.values()):
        panels = [Panel("horizontal error [m]", [], include_zero=True),
                  Panel("depth error [m]", [], levels=[Level(0.0, "zero")], include_zero=True),
                  Panel("heading error [deg]", [], levels=[Level(0.0, "zero")], include_zero=True)]
        for n, s in series.items():
            truth, est, cov = s.ground_truth, s.odometry, s.estimate_covariance
            if not len(truth.get("t", [])):
                continue
            t = est["t"]
            north, east = (np.interp(t, truth["t"], truth[k]) for k in ("x", "y"))
            panels[0].traces.append(Trace(t, np.hypot(est["x"] - north, est["y"] - east), f"{n} error", colour[n]))
            panels[1].traces.append(Trace(t, est["z"] - np.interp(t, truth["t"], truth["z"]), f"{n} error", colour[n]))
            heading = np.angle(np.exp(1j * (est["psi"] - np.interp(t, truth["t"], np.unwrap(truth["psi"])))))
            panels[2].traces.append(Trace(t, np.degrees(heading), f"{n} error", colour[n]))
            if len(cov.get("t", [])):
                horizontal = 3.0 * np.sqrt(cov["pose"][:, 0, 0] + cov["pose"][:, 1, 1])
                panels[0].traces.append(Trace(cov["t"], horizontal, f"{n} 3 sigma", colour[n], "dash"))
                for panel, k, scale in ((panels[1], 2, 1.0), (panels[2], 3, math.degrees(1.0))):
                    sigma3 = 3.0 * scale * np.sqrt(cov["pose"][:, k, k])
                    panel.traces.append(Trace(cov["t"], sigma3, f"{n} 3 sigma", colour[n], "dash", width=1.0))
                    panel.traces.append(Trace(cov["t"], -sigma3, f"{n} 3 sigma", colour[n], "dash", width=1.0))
        figures.append(Figure(
            "navigation", "Navigation: the estimate's error against its 3 sigma",
            "The estimate minus the truth, with the filter's own 3-sigma bound (dashed) from the covariance the "
            "odometry carries: a consistent filter keeps the error inside it nearly always. Every axis shows zero.",
            panels))
    return figures


# ------------------------------------------------------------------------------------------ drawing

_DASH = {"solid": "solid", "dash": "dash", "dot": "dot"}


def plotly_script() -> str:
    """plotly.js, to embed once in a page (a ``<script>`` element; the report then works offline)."""
    from plotly.offline import get_plotlyjs

    return f'<script type="text/javascript">{get_plotlyjs()}</script>'


def _figure_dict(fig: Figure) -> dict:
    """The plotly figure (data and layout) of a :class:`Figure`, its panels stacked on one x axis."""
    n = len(fig.panels)
    gap = 0.06 if n > 1 else 0.0
    height = (1.0 - gap * (n - 1)) / n
    data, shapes, annotations = [], [], []
    layout: dict = {"height": fig.panel_height_px * n + 120, "margin": {"l": 70, "r": 20, "t": 90, "b": 50},
                    "legend": {"orientation": "h", "x": 0.0, "y": 1.01, "yanchor": "bottom", "font": {"size": 12}},
                    "font": {"size": 13}, "hovermode": "x unified" if not fig.equal_aspect else "closest",
                    "title": {"text": fig.title, "y": 0.995, "yref": "container", "yanchor": "top"}}
    for i, panel in enumerate(fig.panels):
        axis = "" if i == 0 else str(i + 1)
        top = 1.0 - i * (height + gap)
        yaxis = {"domain": [top - height, top], "title": {"text": panel.ylabel}, "zeroline": panel.include_zero,
                 "zerolinecolor": "#888", "anchor": f"x{axis}"}
        if panel.invert:
            yaxis["autorange"] = "reversed"
        if panel.include_zero:
            yaxis["rangemode"] = "tozero"  # the axis reaches zero whatever the data's sign
        xaxis = {"anchor": f"y{axis}", "showticklabels": i == n - 1}
        if i > 0:
            xaxis["matches"] = "x"
        if i == n - 1:
            xaxis["title"] = {"text": fig.xlabel}
        if fig.equal_aspect:
            yaxis["scaleanchor"] = f"x{axis}"
            yaxis["scaleratio"] = 1.0
        layout[f"yaxis{axis}"] = yaxis
        layout[f"xaxis{axis}"] = xaxis
        for trace in panel.traces:
            x, y = trace.x, trace.y
            data.append({"type": "scatter", "mode": "lines", "name": trace.name,
                         "x": x.astype(np.float32), "y": y.astype(np.float32),
                         "xaxis": f"x{axis}", "yaxis": f"y{axis}", "legendgroup": trace.name,
                         "showlegend": trace.name not in {d["name"] for d in data},
                         "line": {"color": trace.colour, "dash": _DASH[trace.dash], "width": trace.width,
                                  "shape": "hv" if trace.step else "linear"}})
        for level in panel.levels:
            shapes.append({"type": "line", "xref": f"x{axis} domain", "yref": f"y{axis}", "x0": 0, "x1": 1,
                           "y0": level.y, "y1": level.y, "line": {"color": level.colour, "dash": "dot", "width": 1}})
            if level.name != "zero":
                annotations.append({"xref": f"x{axis} domain", "yref": f"y{axis}", "x": 1.0, "y": level.y,
                                    "xanchor": "right", "yanchor": "bottom", "showarrow": False,
                                    "text": html.escape(level.name), "font": {"size": 11, "color": level.colour}})
        for window in panel.windows:
            shapes.append({"type": "rect", "xref": f"x{axis}", "yref": f"y{axis} domain", "x0": window.x0,
                           "x1": window.x1, "y0": 0, "y1": 1, "fillcolor": "#2ca02c", "opacity": 0.08,
                           "line": {"width": 0}})
            annotations.append({"xref": f"x{axis}", "yref": f"y{axis} domain", "x": window.x0, "y": 1.0,
                                "xanchor": "left", "yanchor": "top", "showarrow": False,
                                "text": html.escape(window.name), "font": {"size": 11, "color": "#2ca02c"}})
    layout["shapes"], layout["annotations"] = shapes, annotations
    return {"data": data, "layout": layout}


def figure_html(fig: Figure) -> str:
    """One figure as an HTML fragment (a div and the script that draws it; plotly.js must be on the page)."""
    import plotly.io as pio

    div = pio.to_html(_figure_dict(fig), include_plotlyjs=False, full_html=False, div_id=f"figure-{fig.key}",
                      config={"displaylogo": False, "responsive": True}, validate=False)
    return div


def figure_png(fig: Figure, file: Path, dpi: int = 150) -> Path:
    """One figure as a PNG (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(fig.panels)
    size = (9, 9) if fig.equal_aspect else (11, 2.4 * n + 1.0)
    mfig, axes = plt.subplots(n, 1, figsize=size, sharex=not fig.equal_aspect, squeeze=False)
    for ax, panel in zip(axes[:, 0], fig.panels):
        for trace in panel.traces:
            x, y = trace.x, trace.y
            style = {"solid": "-", "dash": "--", "dot": ":"}[trace.dash]
            if trace.step:
                ax.step(x, y, where="post", linestyle=style, color=trace.colour, linewidth=trace.width,
                        label=trace.name)
            else:
                ax.plot(x, y, linestyle=style, color=trace.colour, linewidth=trace.width, label=trace.name)
        for level in panel.levels:
            ax.axhline(level.y, color=level.colour, linestyle=":", linewidth=1,
                       label=None if level.name == "zero" else level.name)
        for window in panel.windows:
            ax.axvspan(window.x0, window.x1, color="#2ca02c", alpha=0.08, label=window.name)
        if panel.include_zero:
            lo, hi = ax.get_ylim()
            ax.set_ylim(min(lo, 0.0), max(hi, 0.0))
        if panel.invert:
            ax.invert_yaxis()
        ax.set_ylabel(panel.ylabel)
        ax.grid(alpha=0.3)
        handles, labels = ax.get_legend_handles_labels()
        unique = dict(zip(labels, handles))
        if unique:
            ax.legend(unique.values(), unique.keys(), loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0.0, fontsize="medium")
        if fig.equal_aspect:
            ax.set_aspect("equal", adjustable="datalim")
    axes[-1, 0].set_xlabel(fig.xlabel)
    mfig.suptitle(fig.title)
    mfig.tight_layout()
    file.parent.mkdir(parents=True, exist_ok=True)
    mfig.savefig(file, dpi=dpi)
    plt.close(mfig)
    return file


def figures_json(figures: list[Figure]) -> str:
    """The figures' keys, titles and captions (what a test or a reader checks the page against)."""
    return json.dumps([{"key": f.key, "title": f.title, "caption": f.caption} for f in figures], indent=2)
