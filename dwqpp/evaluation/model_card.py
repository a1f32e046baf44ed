"""A released checkpoint's model card: what trained it, what the run spent, and what the protocol measured.

Every figure comes from a file: the checkpoint (config, iteration, frames, wall time), its ``metrics.csv`` (the run's
health, :func:`dwqpp.evaluation.seeds.run_health`), the protocol's results per physics
(:func:`dwqpp.evaluation.protocol.evaluate`) and, where the run is one of several seeds, their
:func:`dwqpp.evaluation.seeds.seed_table`, so the card says where this seed stands among them. ``recipes/release.py``
writes it.
"""

from __future__ import annotations

import math

from dwqpp.evaluation.scenarios import LINE_STARTS, describe_starts, flight_of


def _sweep(results: dict) -> dict[tuple[float, float], float]:
    """(rise, run) [m] -> success [%] of the one checkpoint in ``results``' stair sweep."""
    (scores,) = results["checkpoints"].values()
    flights = {sc: flight_of(sc) for sc in results["sets"].get("stair_sweep", [])}
    return {f: 100.0 * scores[sc]["success_rate"] for sc, f in flights.items() if f is not None}


def stair_sweep_table(by_physics: dict[str, dict]) -> list[str]:
    """A row per rise, a column per physics and run: success [%] (the paper's success-rate figure as a table)."""
    sweeps = {ph: _sweep(r) for ph, r in by_physics.items()}
    cols = [(ph, run) for ph, sw in sweeps.items() for run in sorted({run for _, run in sw})]
    if not cols:
        return []
    rises = sorted({rise for sw in sweeps.values() for rise, _ in sw})
    lines = ["| rise | " + " | ".join(f"{ph}, run {run:g} m" for ph, run in cols) + " |", "|---|" + "---|" * len(cols)]
    for rise in rises:
        cells = [f"{sweeps[ph][(rise, run)]:.1f}" if (rise, run) in sweeps[ph] else "–" for ph, run in cols]
        lines.append(f"| {100 * rise:.0f} cm | " + " | ".join(cells) + " |")
    return lines


def scenario_table(by_physics: dict[str, dict], set_name: str) -> list[str]:
    """A row per scenario of ``set_name`` and physics: success, falls [%] and tracking error [m/s]."""
    lines = ["| scenario | physics | success [%] | falls [%] | tracking error [m/s] |", "|---|---|---|---|---|"]
    for ph, results in by_physics.items():
        (scores,) = results["checkpoints"].values()
        for sc in results["sets"].get(set_name, []):
            r = scores[sc]
            lines.append(f"| {sc} | {ph} | {100 * r['success_rate']:.1f} | {100 * r['fall_rate']:.1f} "
                         f"| {r['track_err_mean']:.3f} |")
    return lines if len(lines) > 2 else []


def seed_standing(by_physics: dict[str, dict], tables: dict[str, dict], seed: int) -> list[str]:
    """This seed's success beside the mean (min-max) over all the seeds, per physics and scenario."""
    lines = ["| scenario | physics | this seed [%] | seeds' mean (min-max) [%] | seeds |", "|---|---|---|---|---|"]
    for ph, results in by_physics.items():
        (scores,) = results["checkpoints"].values()
        for sc in scores:
            c = tables.get(ph, {}).get(sc, {}).get("success_rate")
            if c is not None:
                lines.append(f"| {sc} | {ph} | {100 * scores[sc]['success_rate']:.1f} | {c['mean']:.1f} "
                             f"({c['min']:.1f}-{c['max']:.1f}) | {', '.join(map(str, c['seeds']))} |")
    return [f"This run is seed {seed}.", "", *lines] if len(lines) > 2 else []


def model_card(name: str, *, policy: str, command: str, config: dict, state: dict, health: dict | None,
               by_physics: dict[str, dict], seeds: dict[str, dict] | None = None, pair: str | None = None) -> str:
    """The card's Markdown. ``config``: the checkpoint's config dict; ``state``: its ``iteration``, ``frames`` and
    ``wall_s``; ``seeds``: physics -> seed table of the run's seed group (None: a single run); ``pair``: the name
    of the release it is compared with (e.g. the blind baseline)."""
    first = next(iter(by_physics.values()))
    lines = [f"# `checkpoints/{name}/`: {policy}", "",
             f"Trained with `{command}`: {state['iteration']:,} iterations, {state['frames']:,} frames, "
             f"{state['wall_s'] / 3600:.2f} h of the run's own clock (slower per iteration where runs shared the "
             f"machine). Seed {config['seed']}." + (f" Its pair is `checkpoints/{pair}/`." if pair else ""), "",
             "| file | what |", "|---|---|",
             "| `checkpoint.pt` | networks, optimizer, schedules, config and generator states; `--resume` continues "
             "it |",
             "| `metrics.csv` | one row per iteration of the run |",
             "| `learning_curve.png` | reward per step, tracking error, episode length and terrain level against wall "
             "time |",
             f"| `eval/` | the protocol's `results.json` and `report.md` ({' and '.join(by_physics)} physics, "
             "labelled), each physics also alone in `eval/<physics>/` with its `stair_success.png` |", ""]
    schedule = config.get("schedule") or ()
    if schedule:
        lines += ["## Training schedule", "", "| phase | until iteration | flags |", "|---|---|---|"]
        lines += [f"| {p['name']} | {p['until']:,} | `{' '.join(p['flags']) or '(the preset)'}` |" for p in schedule]
        lines.append("")
    if health is not None:
        lines += ["## Run health", "",
                  f"{health['skipped_steps']:.0f} minibatch steps skipped on a non-finite loss, "
                  f"{health['guard_stops']:.0f} updates stopped by the trust-region guard, "
                  f"{health['nonfinite_resets']:.0f} robots reset for non-finite physics."
                  + (f" At the end the terrain curriculum held the stairs-up robots at mean level "
                     f"{health['stairs_up_level']:.2f}, a rise of {health['stairs_up_rise_cm']:.1f} cm."
                     if math.isfinite(health.get("stairs_up_level", float("nan"))) else ""), ""]
    lines += ["## Evaluation", "",
              f"The protocol (`eval/report.md`), {first['robots']} robots per scenario, evaluation seed "
              f"{first['seed']}, physics: {', '.join(by_physics)} (randomized: the training's ranges; nominal: the "
              "model's own values)." + (" Weights: " + "; ".join(first["weights"].values()) + "."
                                        if first.get("weights") else "")
              + " " + describe_starts(first.get("starts", LINE_STARTS)), ""]
    titles = {"stair_sweep": "Stair sweep: success [%]", "locomotion": "Locomotion",
              "ablation": "Policy-performance table (stairs-easy, stairs-hard, discrete)"}
    for set_name in first["sets"]:
        table = stair_sweep_table(by_physics) if set_name == "stair_sweep" else scenario_table(by_physics, set_name)
        if table:
            lines += [f"### {titles.get(set_name, set_name)}", "", *table, ""]
    if seeds:
        standing = seed_standing(by_physics, seeds, int(config["seed"]))
        if standing:
            lines += ["## Among its seeds", "", *standing, "",
                      "All the seeds' tables, with the release bar: `eval/seeds/seeds.md`.", ""]
    return "\n".join(lines)
