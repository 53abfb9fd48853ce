#!/usr/bin/env python3
"""The turning circle (seed Fig. 7) and its sensitivity to the horizontal plane's assumed coefficients.

  turning_circle.py                     # the table: as modelled, each assumed coefficient x0.5 / x1.5,
                                        # and N_uv with the yaw Munk term from the sway added mass
  turning_circle.py --rudder 0.3 --json t.json
  turning_circle.py --write-munk-params out/munk_yaw.yaml   # that plant as a parameter file

See infante_sim.turning for what Table 2 gives, what is assumed, and what the model couples.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem  # noqa: E402
from infante_core.errors import InfanteError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rudder", type=number(-0.6, 0.6, unit="rad"), default=0.2,
                        help="held rudder [rad] (default 0.2, the seed's)")
    parser.add_argument("--params", help="plant parameter file (default: the package's)")
    parser.add_argument("--json", help="write the table as JSON")
    parser.add_argument("--write-munk-params", metavar="FILE", help="write the Munk-rescaled plant's parameters")
    args = parser.parse_args(argv)
    problem = output_file_problem(args.json, "--json") or output_file_problem(args.write_munk_params,
                                                                              "--write-munk-params")
    if problem:  # before any work
        print(f"turning_circle.py: {problem}", file=sys.stderr)
        return 2
    from infante_sim.params import load_parameters, write_parameters
    from infante_sim.turning import munk_rescaled, pitch_munk_kg, sensitivity, yaw_munk_kg

    try:
        params = load_parameters(args.params)
    except (OSError, InfanteError) as exc:
        print(f"turning_circle.py: --params: {exc}", file=sys.stderr)
        return 2
    if not 0.01 <= abs(args.rudder) <= params.fin_limit:
        print(f"turning_circle.py: --rudder {args.rudder} rad is outside [0.01, {params.fin_limit:.3f}] "
              "(the fin limit)", file=sys.stderr)
        return 2
    print(f"Munk moment coefficients from Table 2's added masses: pitch -(Z_wdot - X_udot) = "
          f"{pitch_munk_kg(params):.1f} kg, yaw -(Y_vdot - X_udot) = {yaw_munk_kg(params):.1f} kg; the model's "
          f"N_uv = {params.N_uv:.1f} kg (copied: -M_uw), with the yaw Munk term {munk_rescaled(params).N_uv:.1f} kg")
    rows = sensitivity(params, args.rudder)
    print(f"\nsteady turning diameter at rudder {args.rudder} rad, 2 m/s:")
    print(f"{'case':34s} {'value':>12s} {'diameter [m]':>13s}")
    for r in rows:
        value = "" if math.isnan(r.value) else f"{r.value:.1f}"
        diameter = "no steady turn" if math.isinf(r.diameter_m) else f"{r.diameter_m:.1f}"
        print(f"{r.case:34s} {value:>12s} {diameter:>13s}")
    if args.json:
        Path(args.json).write_text(json.dumps([r.__dict__ for r in rows], indent=2, default=str) + "\n")
        print(f"wrote {args.json}")
    if args.write_munk_params:
        path = write_parameters(munk_rescaled(params), Path(args.write_munk_params),
                                note="N_uv with the yaw Munk term -(Y_vdot - X_udot) (scripts/turning_circle.py)")
        print(f"wrote {path} (a gain-scheduled bank for it: design_gs.py --params {path} --out <bank.json>)")
    return 0


if __name__ == "__main__":
    exit_with(main)
