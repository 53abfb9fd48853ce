#!/usr/bin/env python3
"""Inspect an INFANTE bag (a rosbag2 directory or its .mcap file).

  inspect_bag.py info BAG                  topics, types, counts, rates, duration
  inspect_bag.py plot BAG [--out DIR]      PNG figures: depth vs setpoint, pitch, fins vs limits, XY track, speed
  inspect_bag.py metrics BAG [--json F]    depth IAE, overshoot, rise/settling time, steady-state error, fins, ...
  inspect_bag.py export BAG --csv DIR      one CSV per signal group (odometry, setpoint, command, actuators, status)
  inspect_bag.py recover FILE [--out BAG]  salvage an unfinished .mcap into a valid bag (never overwrites)
  inspect_bag.py diff BAG_A BAG_B          per topic: counts, payloads identical? (exit 0 identical, 1 not)
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def cmd_info(args) -> int:
    from infante_bag.bag_reader import summary

    s = summary(args.bag)
    print(f"bag: {args.bag}")
    print(f"duration: {s['duration_s']:.3f} s   messages: {s['message_count']}")
    print(f"{'topic':34s} {'type':38s} {'count':>8s} {'rate [Hz]':>10s}")
    for t in s["topics"]:
        print(f"{t['topic']:34s} {t['type']:38s} {t['count']:8d} {t['rate_hz']:10.2f}")
    return 0


def compute_metrics(bag: Path) -> dict:
    """The mission report's metrics of one bag (one definition: infante_missions.report.bag_metrics)."""
    from infante_missions.report import bag_metrics
    from infante_sim.params import load_parameters

    metrics, _ = bag_metrics(bag, load_parameters().fin_limit)
    return metrics


def cmd_metrics(args) -> int:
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
    out = Path(args.out) if args.out else Path(args.bag).with_name(Path(args.bag).name + "_plots")
    for path in plot_bag(Path(args.bag), out):
        print(f"wrote {path}")
    return 0


def cmd_export(args) -> int:
    from infante_bag.bag_reader import load_series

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
    from infante_bag.bag_writer import recover

    source = Path(args.file)
    out = Path(args.out) if args.out else source.parent.with_name(source.parent.name + "_recovered")
    result = recover(source, out)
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
        if r.ignored_fields:
            verdict += f" (wall-clock fields left out: {', '.join(r.ignored_fields)})"
        print(f"{r.topic:34s} {r.msgtype:38s} {r.count_a:8d} {r.count_b:8d}  {verdict}")
    same = all(r.identical for r in rows)
    print("the bags are identical" if same else "the bags differ")
    return 0 if same else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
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
    try:
        return args.func(args)
    except (OSError, ValueError) as exc:  # a missing or unreadable bag: one line, no traceback
        print(f"inspect_bag.py {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
