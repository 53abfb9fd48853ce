"""The HTML report of a campaign, with PNGs (pure; matplotlib's Agg backend).

What it shows: the success rate per controller and scenario with Wilson 95 % intervals; the
worst runs with their parameters; which parameters drive the failures (Spearman rank
correlation of every drawn parameter with the run's margin, the largest metric/bound ratio,
and with failing when there are failures); histograms of the bounded metrics with their bounds.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pyarrow as pa

from infante_missions.campaign import DRAWN, Campaign
from infante_missions.monte_carlo import wilson_interval


def parameter_columns(table: pa.Table) -> list[str]:
    """The drawn parameters that vary in ``table`` (hydrodynamic factors, mass, current, ...)."""
    names = [n for n in table.column_names if n.startswith("f_")] + [n for n in DRAWN if n in table.column_names]
    return [n for n in names if len(set(table.column(n).to_pylist())) > 1]


def failure_drivers(table: pa.Table, top: int = 10) -> list[dict]:
    """Each varying parameter's Spearman rank correlation with the margin and with failing, strongest first.

    ``rho_margin`` is over every run (a diverged run's margin counts as the largest);
    ``rho_fail`` only when some runs fail and some pass (NaN otherwise).
    """
    from scipy.stats import spearmanr

    if table.num_rows < 3:
        return []
    margin = np.array(table.column("margin").to_pylist(), dtype=float)
    margin[~np.isfinite(margin)] = np.nanmax(np.where(np.isfinite(margin), margin, np.nan), initial=1.0) * 10
    fail = ~np.array(table.column("success").to_pylist(), dtype=bool)
    out = []
    for name in parameter_columns(table):
        x = np.array(table.column(name).to_pylist(), dtype=float)
        rho_m, p_m = spearmanr(x, margin)
        rho_f, p_f = spearmanr(x, fail) if 0 < fail.sum() < len(fail) else (math.nan, math.nan)
        out.append({"parameter": name, "rho_margin": float(rho_m), "p_margin": float(p_m), "rho_fail": float(rho_f),
                    "p_fail": float(p_f)})
    key = (lambda d: -abs(d["rho_fail"])) if fail.any() and not fail.all() else (lambda d: -abs(d["rho_margin"]))
    return sorted(out, key=lambda d: (math.isnan(key(d)), key(d)))[:top]


def write_report(table: pa.Table, campaign: Campaign, out: Path, summary: dict) -> Path:
    """Write ``out/report.html`` and its PNGs; returns the HTML's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = table.to_pylist()
    pairs = [(s.name, c) for s in campaign.scenarios for c in campaign.controllers]
    # success rates with intervals
    fig, ax = plt.subplots(figsize=(max(5, 1.6 * len(pairs)), 3.6))
    labels, rates, lows, highs, table_rows = [], [], [], [], []
    for s, c in pairs:
        mine = [r for r in rows if r["scenario"] == s and r["controller"] == c]
        if not mine:
            continue
        ok = sum(r["success"] for r in mine)
        low, high = wilson_interval(ok, len(mine))
        labels.append(f"{s}\n{c}")
        rates.append(ok / len(mine))
        lows.append(max(0.0, ok / len(mine) - low))  # (at 100 % the upper bound rounds below 1)
        highs.append(max(0.0, high - ok / len(mine)))
        table_rows.append((s, c, ok, len(mine), low, high))
    if labels:
        ax.bar(range(len(labels)), rates, yerr=[lows, highs], capsize=6, color="tab:blue", alpha=0.75)
        ax.set_xticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(min([0.8, *[r - lo - 0.02 for r, lo in zip(rates, lows)]]), 1.005)
    ax.set_ylabel("success (Wilson 95 %)")
    ax.set_title(f"campaign '{campaign.name}': success per scenario and controller")
    fig.tight_layout()
    fig.savefig(out / "success.png", dpi=90)
    plt.close(fig)
    # histograms of the bounded metrics
    metrics = list(campaign.criteria)
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 3.4), squeeze=False)
    for ax, metric in zip(axes[0], metrics):
        for c in campaign.controllers:
            values = np.array([r[metric] for r in rows if r["controller"] == c], dtype=float)
            values = values[np.isfinite(values)]
            if len(values):
                ax.hist(values, bins=30, alpha=0.55, label=c)
        for side, bound in campaign.criteria[metric].items():
            ax.axvline(bound, color="k", linestyle="--", linewidth=1, label=f"{side} {bound:g}")
        ax.set_xlabel(metric)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=90)
    plt.close(fig)
    drivers = failure_drivers(table)
    worst = sorted(rows, key=lambda r: -(r["margin"] if math.isfinite(r["margin"]) else 1e300))[:10]
    shown = ["scenario", "controller", "index", "margin", "failed", *metrics, "mass_factor", "buoyancy_factor",
             "fin_lag_factor", "speed_factor", "current_speed_mps"]

    def cell(v) -> str:
        return f"{v:.4g}" if isinstance(v, float) else html.escape(str(v))

    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>campaign {html.escape(campaign.name)}</title>"
             "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px;text-align:right}</style></head><body>",
             f"<h1>Campaign '{html.escape(campaign.name)}'</h1><p>{html.escape(campaign.description)}</p>",
             f"<p>{table.num_rows} runs ({campaign.runs} per scenario and controller), master seed {campaign.seed}, "
             f"fingerprint <code>{campaign.fingerprint}</code>. Criteria: "
             + ", ".join(f"{m} {k} {v:g}" for m, b in campaign.criteria.items() for k, v in b.items()) + "</p>",
             "<h2>Success</h2><img src='success.png'><table><tr><th>scenario</th><th>controller</th><th>pass</th>"
             "<th>runs</th><th>success</th><th>Wilson 95 %</th></tr>"]
    parts += [f"<tr><td>{s}</td><td>{c}</td><td>{ok}</td><td>{n}</td><td>{100 * ok / n:.2f} %</td>"
              f"<td>{100 * lo:.2f}-{100 * hi:.2f} %</td></tr>" for s, c, ok, n, lo, hi in table_rows]
    parts.append("</table><h2>Worst runs</h2><p>Largest margin (metric / bound; above 1 fails).</p><table><tr>"
                 + "".join(f"<th>{html.escape(k)}</th>" for k in shown) + "</tr>")
    parts += ["<tr>" + "".join(f"<td>{cell(r[k])}</td>" for k in shown) + "</tr>" for r in worst]
    parts.append("</table><h2>What drives the failures</h2><p>Spearman rank correlation of each drawn parameter "
                 "with the margin (all runs) and with failing (when some fail); the strongest first.</p><table><tr>"
                 "<th>parameter</th><th>rho (margin)</th><th>p</th><th>rho (fail)</th><th>p</th></tr>")
    parts += [f"<tr><td>{d['parameter']}</td><td>{d['rho_margin']:+.3f}</td><td>{d['p_margin']:.2g}</td>"
              f"<td>{d['rho_fail']:+.3f}</td><td>{d['p_fail']:.2g}</td></tr>" for d in drivers]
    parts.append("</table><h2>Metrics</h2><img src='histograms.png'>")
    timing = summary.get("timing")
    if timing:
        parts.append("<h2>Timing</h2><p>" + html.escape(", ".join(f"{k}: {v}" for k, v in timing.items())) + "</p>")
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
