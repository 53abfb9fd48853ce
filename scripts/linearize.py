#!/usr/bin/env python3
"""Print INFANTE's reduced vertical-plane linear model at a forward speed.

States [w, q, z, theta] (heave velocity m/s, pitch rate rad/s, depth m positive down, pitch rad),
inputs [delta_b, delta_s] (bow and stern plane, rad); linearized numerically from the 6-DOF
model about level trimmed flight. At 2.0 m/s this is the seed paper's A and B.

  linearize.py --speed 2.0            # A, B, eigenvalues
  linearize.py --speed 2.0 --json f   # also write {A, B, states, inputs, speed} to f
  linearize.py --table                # 1.0 .. 2.5 m/s with eigenvalues (for the gain schedule)
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem  # noqa: E402
from infante_core.errors import InfanteError  # noqa: E402


def _format_matrix(name: str, m: np.ndarray) -> str:
    rows = ["[" + ", ".join(f"{v:9.4f}" for v in row) + "]" for row in m]
    return f"{name} = [" + ("\n" + " " * (len(name) + 4)).join(rows) + "]"


def _eig_text(eigs: np.ndarray) -> str:
    return ", ".join(f"{e.real:.4f}{e.imag:+.4f}j" if abs(e.imag) > 1e-9 else f"{e.real:.4f}"
                     for e in sorted(eigs, key=lambda e: (e.real, e.imag)))


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--speed", type=number(0.05, 5.0, unit="m/s"), default=2.0,
                        help="forward speed [m/s] (default 2.0)")
    parser.add_argument("--json", metavar="FILE", help="write the model as JSON")
    parser.add_argument("--table", action="store_true", help="linearizations from 1.0 to 2.5 m/s")
    parser.add_argument("--params", metavar="YAML", help="plant parameter file (default: the package's)")
    args = parser.parse_args(argv)
    problem = output_file_problem(args.json, "--json")
    if problem:  # before any work
        print(f"linearize.py: {problem}", file=sys.stderr)
        return 2

    from infante_sim.linearize import vertical_plane
    from infante_sim.params import load_parameters

    try:
        params = load_parameters(args.params)
        if not args.table:
            vertical_plane(params, args.speed)  # a bad speed: the one-line error below, before any output
    except (InfanteError, OSError) as exc:  # a bad parameter file or speed (a bug keeps its traceback)
        print(f"linearize.py: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if args.table:
        print(f"{'u [m/s]':>8}  {'A[0,0]':>8} {'A[0,1]':>8} {'A[1,0]':>8} {'A[1,1]':>8} {'A[1,3]':>8} "
              f"{'B[0,1]':>8} {'B[1,1]':>8}  eigenvalues")
        table = []
        for speed in np.round(np.arange(1.0, 2.5001, 0.25), 4):
            lm = vertical_plane(params, float(speed))
            a, b = lm.A, lm.B
            print(f"{speed:8.2f}  {a[0,0]:8.4f} {a[0,1]:8.4f} {a[1,0]:8.4f} {a[1,1]:8.4f} {a[1,3]:8.4f} "
                  f"{b[0,1]:8.4f} {b[1,1]:8.4f}  {_eig_text(lm.eigenvalues())}")
            table.append(lm.as_dict())
        if args.json:
            with open(args.json, "w", encoding="utf-8") as stream:
                json.dump({"plant_hash": params.hash(), "models": table}, stream, indent=2)
        return 0
    if not np.isfinite(args.speed) or not 0.05 <= args.speed <= 5.0:
        parser.error(f"--speed must be within [0.05, 5.0] m/s, got {args.speed}")
    lm = vertical_plane(params, args.speed)
    print(f"INFANTE vertical plane at u0 = {args.speed} m/s (plant hash {params.hash()})")
    print(f"states {list(lm.states)}, inputs {list(lm.inputs)}")
    print(_format_matrix("A", lm.A))
    print(_format_matrix("B", lm.B))
    print(f"eigenvalues: {_eig_text(lm.eigenvalues())}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump(lm.as_dict(), stream, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    exit_with(main)
