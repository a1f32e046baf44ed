"""Evaluation outputs: one JSON of every figure, a Markdown report with the tables, PNG plots."""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from dwqpp.evaluation.scenarios import LINE_STARTS, describe_starts, flight_of


def write_json(results: dict, path: Path) -> None:
    path.write_text(json.dumps(results, indent=2))


def _fmt(ms: list[float] | tuple[float, float]) -> str:
    return f"{ms[0]:.2f} ± {ms[1]:.2f}"


def markdown(results: dict, command: str) -> str:
    """Tables per checkpoint and scenario set; the best value of each column is in bold."""
    title = "# dwqpp evaluation report" + (f": {results['physics']} physics" if "physics" in results else "")
    lines = [title, "", f"Command: `{command}`", "",
             f"{results['robots']} robots per scenario, seed {results['seed']}. Success: the base crossed the goal "
             "line (stairs: on the last stair) within the goal time before any fall; scenarios without a goal line "
             "(flat, rough, discrete): no fall. Falls: trunk or head touched the terrain, or the body tilted past "
             "1 rad. Distance: from the spawn point at the end or at the fall. Calf collisions: contact onsets of "
             "the 4 calves. Tracking error: mean ||v_cmd - v||_xy while alive. Goal time: median over all robots "
             "of the seconds to the goal line (inf when fewer than half reach it). Stalled: the share of the steps "
             "on the course (first riser to goal line) spent below 0.1 m/s forward; with a foot at a riser: the mean "
             "over robots of the share of those steps with a foot touching the terrain whose height 4 cm ahead of "
             "the foot's centre, along the heading, is above the centre (in brackets the foot there most, FL, FR, "
             "RL or RR, and its share). Bold: best per column.", ""]
    if "physics" in results:
        lines += [f"Physics: **{results['physics']}**" + (
            " (the training's randomization ranges, drawn per robot: payload, PD gains, motor strength, CoM shift, "
            "friction 0.2-1.25; no pushes)." if results["physics"] == "randomized" else
            " (the model's own values: no payload, nominal gains and motor strength, no CoM shift, friction 1)."), ""]
    lines += [describe_starts(results.get("starts", LINE_STARTS)), ""]
    if "weights" in results:
        lines += ["Weights: " + "; ".join(f"{n}: {w}" for n, w in results["weights"].items()) + ".", ""]
    names = list(results["checkpoints"])
    sets = results["sets"]
    for set_name, scenarios in sets.items():
        lines += [f"## {set_name}", ""]
        header = "| checkpoint | " + " | ".join(
            f"{s} success [%] | {s} falls [%] | {s} distance [m] | {s} calf collisions" for s in scenarios) + " |"
        lines += [header, "|" + "---|" * (1 + 4 * len(scenarios))]
        best: dict[tuple[str, int], float] = {}
        for s in scenarios:
            rows = [results["checkpoints"][n][s] for n in names]
            best[(s, 0)] = max(r["success_rate"] for r in rows)
            best[(s, 1)] = min(r["fall_rate"] for r in rows)
            best[(s, 2)] = max(r["distance_mean_std"][0] for r in rows)
            best[(s, 3)] = min(r["calf_collisions_mean_std"][0] for r in rows)
        for n in names:
            cells = []
            for s in scenarios:
                r = results["checkpoints"][n][s]
                vals = [r["success_rate"], r["fall_rate"], r["distance_mean_std"][0], r["calf_collisions_mean_std"][0]]
                txt = [f"{100 * vals[0]:.1f}", f"{100 * vals[1]:.1f}", _fmt(r["distance_mean_std"]),
                       _fmt(r["calf_collisions_mean_std"])]
                for i in range(4):
                    if len(names) > 1 and abs(vals[i] - best[(s, i)]) < 1e-12:
                        txt[i] = f"**{txt[i]}**"
                cells += txt
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
        if any("est_err_xyz" in results["checkpoints"][n][s] for n in names for s in scenarios):
            lines += ["| checkpoint | scenario | tracking err [m/s] | estimator err v_x | v_y | v_z | recon err [m] "
                      "| box-slot overflow [%] | goal time, median [s] | stalled on the course [%] "
                      "| stalled with a foot at a riser [%] |",
                      "|---|---|---|---|---|---|---|---|---|---|---|"]
            for n in names:
                for s in scenarios:
                    r = results["checkpoints"][n][s]
                    e = r["est_err_xyz"]
                    over = 100 * r.get("box_overflow_rate", float("nan"))      # absent in results of older versions
                    goal = f"{r['goal_time_median']:.2f}" if "goal_time_median" in r else "–"   # inf: < half arrive
                    stall = f"{100 * r['stall_share_mean']:.1f}" if "stall_share_mean" in r else "–"
                    riser = _riser_cell(r.get("stalled_at_riser_mean"), r.get("stalled_at_riser_feet"), r.get("feet"))
                    lines.append(f"| {n} | {s} | {r['track_err_mean']:.3f} | {e[0]:.3f} | {e[1]:.3f} | {e[2]:.3f} | "
                                 f"{r['recon_err_mean']:.3f} | {over:.1f} | {goal} | {stall} | {riser} |")
            lines.append("")
    return "\n".join(lines)


_GO1_FEET = ["FL", "FR", "RL", "RR"]       # the feet of results written before they named theirs


def _riser_cell(share: float | None, feet: list[float] | None, names: list[str] | None) -> str:
    """Mean share of the stalled steps with a foot at a riser, and the foot that is there most (by the run's foot
    names; results written before they were recorded are the Go1's, in its order FL, FR, RL, RR)."""
    if share is None or math.isnan(share) or feet is None:       # absent (no goal, older results) or nan (no stall)
        return "–"
    names = names or _GO1_FEET
    most = max(range(len(feet)), key=lambda f: feet[f])
    return f"{100 * share:.1f}" + (f" ({names[most].removesuffix('_foot')} {100 * feet[most]:.0f})" if feet[most] > 0
                                   else "")


def plot_success_vs_rise(results: dict, sweep: str, path: Path) -> None:
    """Success rate against step rise, one line per checkpoint and stair run (paper: success-rate figure)."""
    fig, ax = plt.subplots(figsize=(6, 4))
    for n, res in results["checkpoints"].items():
        by_run: dict[float, list[tuple[float, float]]] = {}
        for s in results["sets"][sweep]:
            if (flight := flight_of(s)) is not None:
                by_run.setdefault(flight[1], []).append((flight[0], 100 * res[s]["success_rate"]))
        for run, pts in by_run.items():
            pts.sort()
            ax.plot([p[0] * 100 for p in pts], [p[1] for p in pts], marker="o", label=f"{n} (run {run:g} m)")
    ax.set_xlabel("step rise [cm]")
    ax.set_ylabel("success [%]")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_physics(results: dict, where: Path, command: str, extra: str = "") -> str:
    """One physics' ``results.json``, ``report.md`` (with ``extra`` Markdown appended, e.g. video links) and, with a
    stair sweep, ``stair_success.png`` in ``where``; returns the report's text."""
    where.mkdir(parents=True, exist_ok=True)
    write_json(results, where / "results.json")
    report = markdown(results, command) + extra
    (where / "report.md").write_text(report)
    if "stair_sweep" in results["sets"]:
        plot_success_vs_rise(results, "stair_sweep", where / "stair_success.png")
    return report


def write_combined(by_physics: dict[str, dict], reports: list[str], out: Path, meta: dict | None = None) -> None:
    """``out/report.md`` holding every physics' report (each labelled by its own title) and ``out/results.json`` with
    ``{"robots", "seed", "starts", "physics": {physics: results}}`` plus ``meta``."""
    (out / "report.md").write_text("\n\n".join(reports))
    first = next(iter(by_physics.values()))
    write_json({"robots": first["robots"], "seed": first["seed"], "starts": first.get("starts", LINE_STARTS),
                "physics": by_physics, **(meta or {})},
               out / "results.json")


def write_outputs(by_physics: dict[str, dict], out: Path, command: str, meta: dict | None = None) -> None:
    """Each physics' files in ``out/<physics>/`` (:func:`write_physics`) and the combined ones in ``out``
    (:func:`write_combined`)."""
    reports = [write_physics(results, out / ph, command) for ph, results in by_physics.items()]
    write_combined(by_physics, reports, out, meta)
