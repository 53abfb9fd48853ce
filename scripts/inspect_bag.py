#!/usr/bin/env python3
"""Inspect an INFANTE bag (a rosbag2 directory or its .mcap file).

  inspect_bag.py info BAG                  topics, types, counts, rates, duration, log time - header stamp
  inspect_bag.py plot BAG [--out DIR]      PNG figures: depth vs setpoint, pitch, fins vs limits, XY track, speed
  inspect_bag.py metrics BAG [--json F]    depth IAE, overshoot, rise/settling time, steady-state error, fins, ...
  inspect_bag.py export BAG --csv DIR      one CSV per signal group (odometry, setpoint, command, actuators, status)
  inspect_bag.py recover FILE|BAG [--out BAG]  salvage an unfinished .mcap into a new sibling bag (never
                                           into the input, never over anything; exit 1 if nothing is salvaged)
  inspect_bag.py diff BAG_A BAG_B          per topic: counts, payloads identical? (exit 0 identical, 1 not);
                                           where they differ, each field's largest |A - B|

A damaged, unfinished, empty or missing input is one line on stderr and exit status 2 (an empty
bag: 1), never a traceback; an unreadable metadata.yaml is a warning and the .mcap is read.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import csv
import sys
from pathlib import Path

from _common import ArgumentParser  # noqa: E402


def cmd_info(args) -> int:
    from infante_bag.bag_reader import stamp_latencies, summary

    s = summary(args.bag)
    print(f"bag: {args.bag}")
    print(f"duration: {s['duration_s']:.3f} s   messages: {s['message_count']}")
    if not s["message_count"]:
        print("the bag holds no messages")
    lags = stamp_latencies(args.bag) if s["message_count"] else {}
    print(f"{'topic':34s} {'type':38s} {'count':>8s} {'rate [Hz]':>10s}  log - stamp [ms] median / max")
    for t in s["topics"]:
        lag = lags.get(t["topic"])
        latency = f"{1e3 * lag['median_s']:8.1f} / {1e3 * lag['max_s']:.1f}" if lag else "   (no stamp)"
        print(f"{t['topic']:34s} {t['type']:38s} {t['count']:8d} {t['rate_hz']:10.2f}  {latency}")
    return 0


def compute_metrics(bag: Path) -> dict:
    """The mission report's metrics of one bag (one definition: infante_missions.report.bag_metrics)."""
    from infante_missions.report import bag_metrics
    from infante_sim.params import load_parameters

    metrics, _ = bag_metrics(bag, load_parameters().fin_limit)
    return metrics


class EmptyBag(Exception):
    """A bag without messages: nothing to compute, plot or export."""


def _require_messages(bag) -> None:
    from infante_bag.bag_reader import summary

    if not summary(bag)["message_count"]:
        raise EmptyBag(f"'{bag}' holds no messages: nothing to do")


def cmd_metrics(args) -> int:
    _require_messages(args.bag)
    metrics = compute_metrics(Path(args.bag))
    for key, value in metrics.items():
        if isinstance(value, float):
            print(f"{key:32s} {value:12.4f}")
        elif not isinstance(value, dict):
            print(f"{key:32s} {value!s:>12s}")
    if args.json:
        from infante_missions.report import metrics_json

        Path(args.json).write_text(metrics_json(metrics) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


def plot_bag(bag: Path, out_dir: Path, label: str = "") -> list[Path]:
    """The mission report's figures of one bag (with its commands and setpoints); returns the PNG paths."""
    from infante_bag.bag_reader import load_series
    from infante_missions.report import comparison_figures
    from infante_sim.params import load_parameters

    name = label or Path(bag).name
    return comparison_figures({name: load_series(bag)}, out_dir, load_parameters().fin_limit, name,
                              prefix=f"{label}_" if label else "")


def cmd_plot(args) -> int:
    _require_messages(args.bag)
    # default: ./<bag>_plots in the working directory (never inside or beside the input)
    out = Path(args.out) if args.out else Path.cwd() / (Path(args.bag).resolve().name + "_plots")
    for path in plot_bag(Path(args.bag), out):
        print(f"wrote {path}")
    return 0


def cmd_export(args) -> int:
    from infante_bag.bag_reader import load_series

    _require_messages(args.bag)
    series = load_series(args.bag)
    out = Path(args.csv)
    out.mkdir(parents=True, exist_ok=True)
    for group in ("odometry", "setpoint", "command", "actuators", "status"):
        table = getattr(series, group)
        if not table or not len(table.get("t", [])):
            continue
        path = out / f"{group}.csv"
        with open(path, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(list(table))
            writer.writerows(zip(*table.values()))
        print(f"wrote {path} ({len(table['t'])} rows)")
    return 0


def cmd_recover(args) -> int:
    import shutil

    from infante_bag.bag_reader import mcap_path
    from infante_bag.bag_writer import recover

    given = Path(args.file).resolve()
    source = mcap_path(given, warn=lambda message: print(f"warning: {message}", file=sys.stderr))
    # the bag the file belongs to (a directory with its metadata.yaml, or named <dir>_0.mcap), if any
    in_bag = (source.parent / "metadata.yaml").exists() or source.name == f"{source.parent.name}_0.mcap"
    bag_dir = given if given.is_dir() else (source.parent if in_bag else None)
    if args.out:
        out = Path(args.out)
    else:  # a new sibling: beside the bag directory, or beside a loose file
        base = bag_dir if bag_dir is not None else source.with_suffix("")
        out = base.with_name(base.name + "_recovered")
    if bag_dir is not None and (out.resolve() == bag_dir or bag_dir in out.resolve().parents):
        raise ValueError(f"--out {out} is inside the input bag {bag_dir}; recover writes a new bag beside it")
    result = recover(source, out)
    if not result["messages"]:
        shutil.rmtree(out, ignore_errors=True)  # nothing salvaged: leave nothing behind
        print(f"inspect_bag.py recover: nothing salvaged from {source}"
              + (f" ({result['error']})" if result["error"] else ""), file=sys.stderr)
        return 1
    print(f"recovered {result['messages']} messages into {result['bag']}")
    for topic, count in sorted(result["topics"].items()):
        print(f"  {topic:34s} {count:8d}")
    if result["error"]:
        print(f"stopped at a damaged record: {result['error']}")
    return 0


def cmd_diff(args) -> int:
    from infante_bag.bag_diff import diff_bags

    rows = diff_bags(args.bag_a, args.bag_b)
    print(f"{'topic':34s} {'type':38s} {'A':>8s} {'B':>8s}  payloads")
    for r in rows:
        verdict = "identical" if r.identical else f"differ from message {r.first_difference}"
        if r.identical and not r.bytes_identical:
            verdict += " (every field; the CDR alignment padding differs)"
        if r.ignored_fields:
            verdict += f" (wall-clock fields left out: {', '.join(r.ignored_fields)})"
        print(f"{r.topic:34s} {r.msgtype:38s} {r.count_a:8d} {r.count_b:8d}  {verdict}")
        for name, size in list(r.largest_differences.items())[:8]:
            print(f"{'':34s}   {name}: max |A - B| = {size:.3g}")
    same = all(r.identical for r in rows)
    print("the bags are identical" if same else "the bags differ")
    return 0 if same else 1


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info")
    p.add_argument("bag")
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("plot")
    p.add_argument("bag")
    p.add_argument("--out")
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("metrics")
    p.add_argument("bag")
    p.add_argument("--json")
    p.set_defaults(func=cmd_metrics)
    p = sub.add_parser("export")
    p.add_argument("bag")
    p.add_argument("--csv", required=True)
    p.set_defaults(func=cmd_export)
    p = sub.add_parser("recover")
    p.add_argument("file")
    p.add_argument("--out")
    p.set_defaults(func=cmd_recover)
    p = sub.add_parser("diff", help="compare two bags topic by topic (exit 0 identical, 1 not)")
    p.add_argument("bag_a")
    p.add_argument("bag_b")
    p.set_defaults(func=cmd_diff)
    args = parser.parse_args(argv)
    from infante_bag.bag_reader import BagReadError
    from infante_bag.bag_writer import BagError

    try:
        return args.func(args)
    except EmptyBag as exc:
        print(f"inspect_bag.py {args.command}: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        raise  # the reader went away (`| head`): exit_with ends it quietly
    except (BagReadError, BagError, OSError, ValueError) as exc:  # a missing or damaged bag: one line
        print(f"inspect_bag.py {args.command}: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # the last guard: whatever a damaged file raises, no traceback reaches a user
        print(f"inspect_bag.py {args.command}: cannot read the input ({type(exc).__name__}: {exc})", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import exit_with

    exit_with(main)
