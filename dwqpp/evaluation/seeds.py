"""Several seeds of one config: the protocol's figures as mean, min and max over the seeds.

A training change counts when it moves the mean beyond the seeds' spread (docs/experiments.md); this module reduces
one ``results.json`` per seed (the format of :func:`dwqpp.evaluation.protocol.evaluate`) to that table, and writes
it as markdown and as a plot. ``recipes/seeds.py`` trains and evaluates the seeds.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from dwqpp.evaluation.scenarios import flight_of

# (results.json summary field, label, scale to the table's unit)
METRICS = (("success_rate", "success [%]", 100.0), ("fall_rate", "falls [%]", 100.0),
           ("track_err_mean", "tracking error [m/s]", 1.0))


def seed_table(per_seed: dict[int, dict]) -> dict[str, dict[str, dict]]:
    """scenario -> metric -> {"mean", "min", "max", "seeds"} over the seeds, in the table's units.

    ``per_seed``: seed -> the results dict of one physics for that seed's checkpoint (its only checkpoint). A
    scenario missing from some seed's results is reduced over the seeds that have it (``seeds`` says which).
    """
    table: dict[str, dict[str, dict]] = {}
    for seed, results in sorted(per_seed.items()):
        (scores,) = results["checkpoints"].values()
        for scenario, summary in scores.items():
            for key, _, scale in METRICS:
                if key in summary:
                    cell = table.setdefault(scenario, {}).setdefault(key, {"values": [], "seeds": []})
                    cell["values"].append(scale * float(summary[key]))
                    cell["seeds"].append(seed)
    for metrics in table.values():
        for cell in metrics.values():
            v = cell.pop("values")
            cell.update(mean=sum(v) / len(v), min=min(v), max=max(v))
    return table


def seeds_markdown(tables: dict[str, dict], title: str, command: str, starts: str = "") -> str:
    """One table per physics: a row per scenario, mean (min-max) over the seeds per metric; ``starts``: the
    sentence on the robots' starts (:func:`~dwqpp.evaluation.scenarios.describe_starts`)."""
    lines = [f"# {title}", "", f"Command: `{command}`", "", *([starts, ""] if starts else []),
             "Mean (min-max) over the seeds of each scenario's figure; each seed's own report is in its run folder "
             "(`seed*/eval/`).", ""]
    for physics, table in tables.items():
        seeds = sorted({s for m in table.values() for c in m.values() for s in c["seeds"]})
        lines += [f"## {physics} physics (seeds {', '.join(map(str, seeds))})", "",
                  "| scenario | " + " | ".join(label for _, label, _ in METRICS) + " |",
                  "|---|" + "---|" * len(METRICS)]
        for scenario, metrics in table.items():
            cells = [f"{c['mean']:.1f} ({c['min']:.1f}-{c['max']:.1f})" if scale > 1 else
                     f"{c['mean']:.3f} ({c['min']:.3f}-{c['max']:.3f})"
                     for key, _, scale in METRICS if (c := metrics.get(key)) is not None]
            lines.append(f"| {scenario} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def gap_markdown(tables: dict[str, dict], baseline: dict[str, dict], name: str, baseline_name: str) -> str:
    """Success of two seed groups side by side, per physics and scenario both have, and the gap of their means.

    ``tables`` and ``baseline``: physics -> :func:`seed_table` of each group. "apart" says whether the two groups'
    min-max ranges do not overlap (``ahead`` / ``behind``), the project's bar for a difference that counts; with one
    seed in a group its range is that seed's value.
    """
    lines = [f"## {name} against {baseline_name}", "",
             f"Success [%], mean (min-max) over each group's seeds; gap: {name}'s mean minus {baseline_name}'s, in "
             "points; apart: whether the two min-max ranges do not overlap.", ""]
    for physics, table in tables.items():
        other = baseline.get(physics, {})
        rows = [(sc, table[sc]["success_rate"], other[sc]["success_rate"]) for sc in table
                if "success_rate" in table[sc] and "success_rate" in other.get(sc, {})]
        if not rows:
            continue
        lines += [f"### {physics} physics", "", f"| scenario | {name} | {baseline_name} | gap [points] | apart |",
                  "|---|---|---|---|---|"]
        for sc, a, b in rows:
            apart = "ahead" if a["min"] > b["max"] else "behind" if a["max"] < b["min"] else "no"
            lines.append(f"| {sc} | {a['mean']:.1f} ({a['min']:.1f}-{a['max']:.1f}) | {b['mean']:.1f} "
                         f"({b['min']:.1f}-{b['max']:.1f}) | {a['mean'] - b['mean']:+.1f} | {apart} |")
        lines.append("")
    return "\n".join(lines)


# The release bar (docs/training.md, "The release bar"): mean success [%] over the seeds at each rise on both stair
# runs and both physics; flat and rough falls [%] and tracking error [m/s]; the lead [points] over the blind baseline.
STAIR_BAR = {0.10: 90.0, 0.15: 80.0, 0.20: 50.0}
LOCOMOTION_BAR = {"fall_rate": ("falls < 5 %", 5.0, "{:.1f}"),                   # key: (label, limit, format)
                  "track_err_mean": ("tracking < 0.15 m/s", 0.15, "{:.3f}")}
LEAD_BAR = {0.15: 20.0, 0.20: 20.0}


def bar_markdown(tables: dict[str, dict], baseline: dict[str, dict] | None = None) -> str:
    """Each figure of the release bar that the tables hold (mean over the seeds) and whether it is met; the lead
    over ``baseline`` (the blind seeds' tables) where given. Empty when the tables hold none of the bar's scenarios."""
    rows = []
    for physics, table in tables.items():
        for scenario, metrics in table.items():
            if (flight := flight_of(scenario)) and (c := metrics.get("success_rate")) is not None:
                rise = round(flight[0], 2)
                if rise in STAIR_BAR:
                    rows.append((f"success >= {STAIR_BAR[rise]:.0f} %", physics, scenario, f"{c['mean']:.1f}",
                                 c["mean"] >= STAIR_BAR[rise]))
                other = (baseline or {}).get(physics, {}).get(scenario, {}).get("success_rate")
                if rise in LEAD_BAR and other is not None:
                    lead = c["mean"] - other["mean"]
                    rows.append((f"lead >= {LEAD_BAR[rise]:.0f} points", physics, scenario, f"{lead:+.1f}",
                                 lead >= LEAD_BAR[rise]))
            if scenario in ("flat", "rough"):
                for key, (label, limit, fmt) in LOCOMOTION_BAR.items():
                    if (c := metrics.get(key)) is not None:
                        rows.append((label, physics, scenario, fmt.format(c["mean"]), c["mean"] < limit))
    if not rows:
        return ""
    seeds = sorted({s for t in tables.values() for m in t.values() for c in m.values() for s in c["seeds"]})
    lines = [f"## Against the release bar ({len(seeds)} seeds; the bar asks for 3)", "",
             "The bar of a DreamWaQ++ release (docs/training.md); for a baseline it says where the baseline stands. "
             f"{sum(r[4] for r in rows)} of {len(rows)} figures meet it.", "",
             "| bar | physics | scenario | mean over the seeds | met |", "|---|---|---|---|---|"]
    lines += [f"| {bar} | {ph} | {sc} | {v} | {'yes' if met else '**no**'} |" for bar, ph, sc, v, met in rows]
    return "\n".join([*lines, ""])


def run_health(metrics_csv: Path) -> dict[str, float] | None:
    """What one seed's run spent and what went wrong in it, from its ``metrics.csv`` (one row per iteration).

    Returns the last row's iteration, frames and wall time [h] (summed over resumes by the trainer), the number of
    minibatch steps skipped on a non-finite loss, the iterations the trust-region guard stopped, and the robots reset
    for non-finite physics; None when the file is missing or has no rows. ``nonfinite_resets`` is logged as a
    running total of the env since it was built, so it restarts at a resume: each drop starts a new segment, and
    the total is the sum of each segment's growth. Cells that are empty or not finite (columns an older version did
    not log) count as 0.
    """
    path = Path(metrics_csv)
    if not path.exists():
        return None
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None

    def values(key: str) -> list[float]:
        out = []
        for r in rows:
            try:
                v = float(r.get(key) or "nan")
            except ValueError:
                v = float("nan")
            out.append(v if math.isfinite(v) else 0.0)
        return out

    resets, prev = 0.0, 0.0
    for v in values("nonfinite_resets"):
        resets += v - prev if v >= prev else v          # a drop: the env was rebuilt by a resume
        prev = v
    last = rows[-1]
    return {"iteration": int(last["iteration"]), "frames": int(float(last["frames"])),
            "wall_h": float(last["wall_s"]) / 3600.0, "skipped_steps": sum(values("skipped_updates")),
            "guard_stops": sum(values("kl_stop")), "nonfinite_resets": resets}


def health_markdown(health: dict[int, dict[str, float] | None]) -> str:
    """A row per seed: the run's budget, its totals of skipped steps, guard stops and non-finite resets, and (where
    ``health`` has it, see :func:`dwqpp.training.levels.stairs_up_level`) the stairs-up robots' mean level."""
    lines = ["## Runs", "", "Wall time is the run's own clock (slower per iteration when runs share the machine).", "",
             "| seed | iterations | frames | wall time [h] | skipped minibatch steps | trust-region stops | "
             "non-finite resets | stairs-up level (rise) |", "|---|---|---|---|---|---|---|---|"]
    for seed, h in sorted(health.items()):
        if h is None:
            lines.append(f"| {seed} | no metrics.csv | | | | | | |")
            continue
        level = (f"{h['stairs_up_level']:.2f} ({h['stairs_up_rise_cm']:.1f} cm)"
                 if math.isfinite(h.get("stairs_up_level", float("nan"))) else "–")
        lines.append(f"| {seed} | {h['iteration']:,} | {h['frames']:,} | {h['wall_h']:.2f} "
                     f"| {h['skipped_steps']:.0f} | {h['guard_stops']:.0f} | {h['nonfinite_resets']:.0f} | {level} |")
    return "\n".join([*lines, ""])


def plot_seeds(tables: dict[str, dict], path: Path) -> None:
    """Success per scenario: the mean over seeds as a bar, min to max as its error bar, one group per physics."""
    scenarios = sorted({s for t in tables.values() for s in t})
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(scenarios) + 2), 4))
    width = 0.8 / max(len(tables), 1)
    for i, (physics, table) in enumerate(tables.items()):
        xs, means, lo, hi = [], [], [], []
        for j, s in enumerate(scenarios):
            c = table.get(s, {}).get("success_rate")
            if c is not None:
                xs.append(j + (i - (len(tables) - 1) / 2) * width)
                means.append(c["mean"])
                lo.append(c["mean"] - c["min"])
                hi.append(c["max"] - c["mean"])
        ax.bar(xs, means, width=width, yerr=[lo, hi], capsize=3, label=f"{physics} physics")
    ax.set_xticks(range(len(scenarios)), scenarios, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("success [%] (mean, min-max over seeds)")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
