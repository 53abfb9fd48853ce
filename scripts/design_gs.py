#!/usr/bin/env python3
"""Design the gain-scheduled H-infinity controller bank (depth and heading loops).

For each speed of the grid: linearize the 6-DOF plant, build the generalized plant
(integrator + shaping filters appended, see infante_control.design.bank_design), synthesize a
static output feedback on it with LMIs (CCL + V-K, infante_control.design.hinf; every point
on its own, with the weights of its speed), certify it (closed-loop eigenvalues, H-infinity
norm by Hamiltonian bisection and frequency sweep, full-order optimum beside it), then check
the interpolated controller every --check-step m/s. scripts/review_design.py reviews the result.

  design_gs.py                          # each loop's own speeds (depth every 0.25 m/s, heading 0.5): the package's bank
  design_gs.py --speeds 1.0 2.0 2.5 --out /tmp/bank.json
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem  # noqa: E402
from infante_core.errors import InfanteError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--speeds", type=number(0.5, 3.0, unit="m/s"), nargs="+", default=None,
                        help="design speeds [m/s], within the plant family's 0.5-3.0")
    parser.add_argument("--out", help="bank file (default: the package's config/gs_bank.json)")
    parser.add_argument("--check-step", type=number(0.001, 1.0, unit="m/s"), default=0.05,
                        help="fine-grid check step [m/s]")
    parser.add_argument("--params", help="plant parameter file (default: the package's)")
    args = parser.parse_args(argv)
    problem = output_file_problem(args.out, "--out")
    if problem:  # before the 20 s of design, not after
        print(f"design_gs.py: {problem}", file=sys.stderr)
        return 2
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")

    from infante_control.design.bank_design import HEADING, VERTICAL, design_bank, save_bank
    from infante_sim.params import load_parameters

    speeds = args.speeds
    try:
        params = load_parameters(args.params)
    except (OSError, InfanteError) as exc:
        print(f"design_gs.py: --params: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    where = f"{speeds} m/s" if speeds else f"{list(VERTICAL.speeds)} m/s (depth), {list(HEADING.speeds)} m/s (heading)"
    print(f"designing the gain-scheduled bank at {where} for plant hash {params.hash()}")
    bank = design_bank(params, speeds, check_step=args.check_step)
    path = save_bank(bank, Path(args.out) if args.out else None)
    print(f"{'loop':9s} {'u [m/s]':>8s} {'gamma SOF':>10s} {'Hamiltonian':>12s} {'sweep':>10s} {'full order':>11s}")
    for name, loop in bank["loops"].items():
        for p in loop["points"]:
            print(f"{name:9s} {p['speed']:8.2f} {p['gamma_lmi']:10.5f} {p['gamma_hamiltonian']:12.5f} "
                  f"{p['gamma_sweep']:10.5f} {p['gamma_full_order']:11.5f}")
        fg = loop["fine_grid"]
        print(f"{name:9s} interpolated, every {fg['step']} m/s: all stable = {fg['all_stable']}, "
              f"worst gamma {fg['worst_gamma']:.5f}; largest relative change of a gain entry "
              f"{loop['points'][0]['speed']:g} -> {loop['points'][-1]['speed']:g} m/s: "
              f"{loop['gain_variation_rel']:.3f}")
    print(f"design time {time.perf_counter() - start:.1f} s; wrote {path} (content hash {bank['content_hash']})")
    return 0


if __name__ == "__main__":
    exit_with(main)
