"""Release an evaluated run as ``checkpoints/<name>/``: its checkpoint, metrics, learning curve, evaluation, model card.

    python recipes/release.py runs/seeds/paper/seed0 --name dreamwaqpp --seeds-dir runs/seeds/paper \
        --pair dreamwaq_blind --command "python recipes/seeds.py --seeds 0 1 2 --out-dir runs/seeds/paper"

RUN is a training run's folder (``checkpoint.pt``, ``metrics.csv``) evaluated by ``recipes/seeds.py`` (``eval/``
with one subfolder per physics). The release copies the checkpoint and ``metrics.csv``, draws ``learning_curve.png``,
copies ``eval/`` and completes it (each physics' ``stair_success.png``, a top-level ``report.md`` holding both
physics, labelled), and writes ``README.md``, the model card (``dwqpp/evaluation/model_card.py``): the command, the
schedule's phases, iterations, frames and wall time, the run's health, the stair sweep, locomotion and
policy-performance tables, and, with ``--seeds-dir``, this seed beside the mean, min and max of all its seeds (whose
``seeds.md``, with its table against the release bar, is copied to ``eval/seeds/``).
Everything is checked before anything is written, and the release is built in a hidden sibling folder that replaces
``--to/--name`` only when complete: a run short of its schedule's last iteration, an evaluation of another iteration
or not written by ``recipes/seeds.py``, a destination overlapping the run, and an existing release (without
``--force``) are refused.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from dwqpp.evaluation.model_card import model_card
from dwqpp.evaluation.report import plot_success_vs_rise, write_combined
from dwqpp.evaluation.scenarios import describe_starts, starts_of
from dwqpp.evaluation.seeds import run_health
from dwqpp.training.checkpoint import CheckpointError, read_state
from dwqpp.training.curve import plot_learning_curve
from dwqpp.training.levels import stairs_up_level


def check(a: argparse.Namespace) -> tuple[dict, dict[str, dict]]:
    """The checkpoint's state and the evaluation per physics, or SystemExit naming what is missing or stale."""
    for f in ("checkpoint.pt", "metrics.csv", "eval/results.json"):
        if not (a.run / f).exists():
            hint = " (evaluate it with recipes/seeds.py)" if f.startswith("eval") else ""
            raise SystemExit(f"{a.run / f} does not exist: RUN must be a trained run's folder{hint}")
    try:
        state = read_state(a.run / "checkpoint.pt")
    except CheckpointError as e:
        raise SystemExit(str(e)) from None
    schedule = state["config"].get("schedule") or ()     # a schedule's checkpoint holds its phase's --iterations
    final = int(schedule[-1]["until"]) if schedule else int(state["config"]["iterations"])
    if int(state["iteration"]) < final and not a.unfinished:
        raise SystemExit(f"{a.run} stands at iteration {state['iteration']} of {final}; finish it, or release it as "
                         "it is with --unfinished")
    top = json.loads((a.run / "eval" / "results.json").read_text())
    if "iteration" not in top or "physics" not in top:
        raise SystemExit(f"{a.run / 'eval' / 'results.json'} was not written by recipes/seeds.py (no iteration and "
                         "physics entries): evaluate the run with recipes/seeds.py")
    if top["iteration"] != int(state["iteration"]):
        raise SystemExit(f"{a.run / 'eval'} evaluated iteration {top['iteration']}, the checkpoint is at "
                         f"{state['iteration']}: evaluate it again (recipes/seeds.py does it when rerun)")
    if a.seeds_dir is not None and not (a.seeds_dir / "seeds.json").exists():
        raise SystemExit(f"--seeds-dir: {a.seeds_dir / 'seeds.json'} does not exist; run recipes/seeds.py for it")
    if a.seeds_dir is not None and (theirs := starts_of(json.loads((a.seeds_dir / "seeds.json").read_text()))) \
            != (ours := starts_of(top)):
        raise SystemExit(f"--seeds-dir: its seeds were evaluated from other starts ({describe_starts(theirs)}) than "
                         f"the run ({describe_starts(ours)}); run recipes/seeds.py for both with the same "
                         "--start-yaw / --start-joint-noise")
    dest = a.to / a.name
    run, out = a.run.resolve(), dest.resolve()
    if run == out or run in out.parents or out in run.parents:
        raise SystemExit(f"--to/--name gives {dest}, which overlaps the run {a.run}; release it into another folder")
    if dest.exists() and any(dest.iterdir()) and not a.force:
        raise SystemExit(f"{dest} exists and is not empty; pass --force to replace it")
    return state, top["physics"]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", type=Path)
    p.add_argument("--name", required=True, help="the release's folder name under --to")
    p.add_argument("--command", required=True, help="the command that trained the run, as you ran it")
    p.add_argument("--to", type=Path, default=Path("checkpoints"))
    p.add_argument("--seeds-dir", type=Path, default=None, help="the run's recipes/seeds.py folder (its seeds.json)")
    p.add_argument("--pair", default=None, help="the name of the release this one is compared with")
    p.add_argument("--unfinished", action="store_true", help="release a run short of its --iterations")
    p.add_argument("--force", action="store_true", help="replace an existing release of this name")
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    state, by_physics = check(a)
    final = a.to / a.name
    dest = final.with_name(f".{final.name}.partial")           # built aside, moved in place when complete
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    shutil.copy2(a.run / "checkpoint.pt", dest / "checkpoint.pt")
    shutil.copy2(a.run / "metrics.csv", dest / "metrics.csv")
    plot_learning_curve(dest / "metrics.csv", dest / "learning_curve.png")
    shutil.copytree(a.run / "eval", dest / "eval")
    reports = []                                     # an older recipes/seeds.py wrote no plots and no combined files
    for ph, results in by_physics.items():
        if "stair_sweep" in results["sets"]:
            plot_success_vs_rise(results, "stair_sweep", dest / "eval" / ph / "stair_success.png")
        reports.append((dest / "eval" / ph / "report.md").read_text())        # each keeps its evaluation's command
    write_combined(by_physics, reports, dest / "eval", meta={"iteration": int(state["iteration"])})
    seeds = json.loads((a.seeds_dir / "seeds.json").read_text())["tables"] if a.seeds_dir else None
    if a.seeds_dir is not None:                          # the seed group's tables, the release bar among them
        (dest / "eval" / "seeds").mkdir()
        for f in ("seeds.md", "seeds.json", "seeds.png"):
            if (a.seeds_dir / f).exists():
                shutil.copy2(a.seeds_dir / f, dest / "eval" / "seeds" / f)
    health = run_health(dest / "metrics.csv")
    if health is not None:                                   # where the curriculum left the stairs-up robots
        try:
            health |= stairs_up_level(state)
        except ValueError as e:                              # Ray collection: the levels are not the curriculum's
            print(f"no stairs-up level on the card: {e}")
    policy = "blind DreamWaQ" if state["config"]["blind"] else "DreamWaQ++"
    card = model_card(a.name, policy=f"{policy} on the Go1", command=a.command, config=state["config"], state=state,
                      health=health, by_physics=by_physics, seeds=seeds, pair=a.pair)
    (dest / "README.md").write_text(card)
    if final.exists():
        shutil.rmtree(final)
    dest.rename(final)
    size = sum(f.stat().st_size for f in final.rglob("*") if f.is_file()) / 2**20
    print(f"released {a.run} as {final} ({size:.1f} MB): checkpoint.pt, metrics.csv, learning_curve.png, eval/, "
          "README.md (the model card; add what the figures do not say)")


if __name__ == "__main__":
    main()
