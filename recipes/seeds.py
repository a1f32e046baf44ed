"""Train S seeds of one config one after another, evaluate each with the protocol, and tabulate mean, min and max.

    python recipes/seeds.py --seeds 0 1 2 --out-dir runs/seeds/dreamwaqpp
    python recipes/seeds.py --recipe dreamwaq --seeds 0 1 2 --out-dir runs/seeds/blind
    python recipes/seeds.py --seeds 0 1 2 --out-dir runs/seeds/lr3e-4 -- --ppo.lr 3e-4 --max-minutes 480
    python recipes/seeds.py --seeds 0 1 --jobs 2 --out-dir runs/seeds/dreamwaqpp   # two seeds side by side
    python recipes/seeds.py --seeds 0 1 2 --out-dir runs/seeds/dreamwaqpp --baseline runs/seeds/blind  # and the gap

Everything after ``--`` goes to the training recipe (``recipes/dreamwaqpp.py`` or ``recipes/dreamwaq.py``) for every
seed; ``--seed`` and ``--out-dir`` are set per seed (``OUT_DIR/seedS``). The command is resumable: run it again and
each seed continues where it stopped (a seed whose run reached its ``--iterations`` is not trained again; one stopped
by ``--max-minutes``, which counts the run's whole wall time, continues with a larger value or without it, and the
later seeds wait for it), each finished seed is evaluated once (``seedS/eval/``, again when its checkpoint moved
on), and ``OUT_DIR/seeds.md``, ``seeds.json`` and ``seeds.png`` are rewritten from the seeds evaluated so far, with a
table of each run's budget and health (skipped steps, trust-region stops, non-finite resets). ``--baseline DIR``
(another seeds folder, e.g. the blind recipe's) adds to ``seeds.md`` both groups' success and the gap of their means,
per physics and scenario, and says where their min-max ranges do not overlap; both must be evaluated from the same
starts (``--start-yaw``, ``--start-joint-noise``, as in ``recipes/evaluate.py``: a seed evaluated from other starts is
evaluated again, a baseline is refused until it is).

``--jobs J`` runs the seeds in J processes side by side: the k-th seed of ``--seeds`` goes to job k mod J (one after
another within a job), job j logs to ``OUT_DIR/job{j}.log``, each job gets an equal share of the CPUs as torch and
MuJoCo threads unless the training flags set them, and the table is written when all jobs are done.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

from dwqpp.evaluation.protocol import SETS, evaluate
from dwqpp.evaluation.report import write_json, write_outputs
from dwqpp.evaluation.runner import PHYSICS
from dwqpp.evaluation.scenarios import add_start_flags, describe_starts, parsed_starts, start_flags, starts_of
from dwqpp.evaluation.seeds import (
    bar_markdown,
    gap_markdown,
    health_markdown,
    plot_seeds,
    run_health,
    seed_table,
    seeds_markdown,
)
from dwqpp.training.checkpoint import CheckpointError, read_policy, read_state
from dwqpp.training.levels import stairs_up_level
from dwqpp.training.schedule import ScheduleError, checkpoint_iteration, preflight, train_command
from dwqpp.training.trainer import SetupError

RECIPES = ("dreamwaqpp", "dreamwaq")


def training_parser(recipe: str):
    """The ``parse`` function of ``recipes/<recipe>.py`` (argv -> TrainCfg)."""
    spec = importlib.util.spec_from_file_location(f"_{recipe}_recipe", Path(__file__).with_name(f"{recipe}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.parse


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    ours, train_args = (argv[: argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--out-dir", type=Path, required=True)
    p.add_argument("--recipe", choices=RECIPES, default="dreamwaqpp")
    p.add_argument("--sets", nargs="+", choices=sorted(SETS), default=["locomotion", "stair_sweep", "ablation"],
                   help="scenario sets (default: flat and rough, the stair sweep, and the paper's policy-performance "
                        "table: stairs-easy, stairs-hard, discrete)")
    p.add_argument("--robots", type=int, default=256, help="robots per scenario (the paper: 1,000)")
    p.add_argument("--physics", choices=[*PHYSICS, "both"], default="both")
    p.add_argument("--eval-seed", type=int, default=0, help="the evaluation's seed (the same for every run)")
    add_start_flags(p)
    p.add_argument("--baseline", type=Path, default=None,
                   help="another seeds folder (e.g. the blind recipe's): seeds.md adds a table of the success of both "
                        "and the gap of their means, from its seeds.json")
    p.add_argument("--jobs", type=int, default=1, help="processes side by side, each training its share of the seeds")
    p.add_argument("--no-summary", action="store_true", help=argparse.SUPPRESS)  # set for the jobs of --jobs
    p.add_argument("--command", default=None, help=argparse.SUPPRESS)  # the reports' command (jobs: the caller's)
    a = p.parse_args(ours)
    if len(set(a.seeds)) != len(a.seeds):
        raise SystemExit(f"--seeds must be distinct, got {a.seeds}")
    if not 1 <= a.robots <= 4096:
        raise SystemExit(f"--robots must be in [1, 4096], got {a.robots}")
    if not 1 <= a.jobs <= len(a.seeds):
        raise SystemExit(f"--jobs must be in [1, {len(a.seeds)}] (at least one seed per job), got {a.jobs}")
    a.starts = parsed_starts(a)
    if a.baseline is not None and not a.baseline.is_dir():
        raise SystemExit(f"--baseline {a.baseline} is not a folder; give the --out-dir of another recipes/seeds.py run")
    if a.baseline is not None and (other := a.baseline / "seeds.json").exists() and \
            (theirs := starts_of(json.loads(other.read_text()))) != a.starts:
        raise SystemExit(f"--baseline {a.baseline} was evaluated from other starts than this command's: "
                         f"{start_flags(theirs)} against {start_flags(a.starts)}; give this command its flags, or "
                         f"evaluate it again (recipes/seeds.py with its seeds, recipe and training flags, --out-dir "
                         f"{a.baseline})")
    for flag in ("--seed", "--out-dir", "--resume"):
        if flag in train_args:
            raise SystemExit(f"{flag} is set per seed by this recipe; leave it out of the training flags")
    parse = training_parser(a.recipe)
    argvs = {s: [*train_args, "--seed", str(s), "--out-dir", str(a.out_dir / f"seed{s}")] for s in a.seeds}
    cfgs = {s: parse(v) for s, v in argvs.items()}                                # every flag checked up front
    argvs = {s: v if cfgs[s].schedule else [*v, "--resume", "--fresh-if-missing"] for s, v in argvs.items()}
    try:                                       # and what training would refuse, before any seed starts
        for v in argvs.values():
            preflight(parse, v)
    except (CheckpointError, ScheduleError) as e:
        raise SystemExit(str(e)) from None
    physics = list(PHYSICS) if a.physics == "both" else [a.physics]
    command = a.command or "python recipes/seeds.py " + " ".join(argv)
    if a.jobs > 1:
        failed = run_jobs(train_args, a, command)
        for s, cfg in cfgs.items():
            if (iteration := checkpoint_iteration(cfg)) < cfg.iterations:
                print(f"seed {s} stands at iteration {iteration} of {cfg.iterations} (see its job's log)")
        write_summary(a.out_dir, a.seeds, physics, command, a.starts, a.baseline)
        if failed:
            raise SystemExit(f"{len(failed)} of {a.jobs} jobs failed; see {', '.join(failed)}")
        return
    for s, cfg in cfgs.items():
        try:                                   # one run, or the phases of the preset's schedule, resumed
            lines = train_command(parse, argvs[s])
        except (CheckpointError, ScheduleError, SetupError) as e:
            raise SystemExit(str(e)) from None
        print("\n".join(f"seed {s}: {line}" for line in lines), flush=True)
        run = Path(cfg.out_dir)
        iteration, final = int(read_state(run / "checkpoint.pt")["iteration"]), cfg.iterations
        if iteration < final:                                         # stopped by --max-minutes
            print(f"seed {s} stopped at iteration {iteration} of {final}; run the command with a larger "
                  "--max-minutes (it counts the run's whole wall time), or without, to continue it (the later seeds "
                  "wait)", flush=True)
            break
        evaluate_seed(run, f"seed{s}", a, physics, command)
    if not a.no_summary:
        write_summary(a.out_dir, a.seeds, physics, command, a.starts, a.baseline)


def run_jobs(train_args: list[str], a: argparse.Namespace, command: str) -> list[str]:
    """This recipe once per job, side by side, on seeds ``a.seeds[j::jobs]``; returns the logs of the failed jobs.

    The thread flags go before the training flags, so any the user gives win. Interrupting the caller stops the jobs.
    """
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    threads = str(max(1, cpus // a.jobs))
    ours = ["--out-dir", str(a.out_dir), "--recipe", a.recipe, "--sets", *a.sets, "--robots", str(a.robots),
            "--physics", a.physics, "--eval-seed", str(a.eval_seed), "--start-yaw", str(a.start_yaw),
            "--start-joint-noise", str(a.start_joint_noise), "--no-summary", "--command", command]
    a.out_dir.mkdir(parents=True, exist_ok=True)
    procs = []
    try:
        for job in range(a.jobs):
            seeds = [str(s) for s in a.seeds[job::a.jobs]]
            log = a.out_dir / f"job{job}.log"
            print(f"job {job}: seeds {' '.join(seeds)}, log {log}", flush=True)
            cmd = [sys.executable, __file__, "--seeds", *seeds, *ours, "--",
                   "--torch-threads", threads, "--env.nthread", threads, *train_args]
            with log.open("a") as f:
                procs.append((log, subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT,
                                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})))
        return [str(log) for log, proc in procs if proc.wait() != 0]
    finally:
        for _, proc in procs:
            if proc.poll() is None:
                proc.terminate()


def evaluate_seed(run: Path, name: str, a: argparse.Namespace, physics: list[str], command: str) -> None:
    """The protocol for one seed's final checkpoint, into ``run/eval`` (skipped when done for this iteration from
    these starts)."""
    iteration = int(read_state(run / "checkpoint.pt")["iteration"])
    out = run / "eval"
    done = out / "results.json"
    if done.exists() and (r := json.loads(done.read_text())).get("iteration") == iteration \
            and starts_of(r) == a.starts:
        return
    loaded = {name: read_policy(run)}
    both = {}
    for ph in physics:
        both[ph] = evaluate(loaded, a.sets, robots=a.robots, seed=a.eval_seed, physics=ph, starts=a.starts) \
            | {"iteration": iteration}
    write_outputs(both, out, command, meta={"iteration": iteration})


def write_summary(out_dir: Path, seeds: list[int], physics: list[str], command: str, starts: dict[str, float],
                  baseline: Path | None = None) -> None:
    """seeds.md, seeds.json and seeds.png from every seed evaluated so far from ``starts``; with ``baseline``
    (another seeds folder) seeds.md also compares the two groups' success."""
    evaluated = {}
    for s in seeds:
        f = out_dir / f"seed{s}" / "eval" / "results.json"
        if f.exists():
            r = json.loads(f.read_text())
            if starts_of(r) == starts:
                evaluated[s] = r["physics"]
            else:
                print(f"seed {s}: evaluated from other starts ({start_flags(starts_of(r))}, not "
                      f"{start_flags(starts)}); left out of the table until it is evaluated again (finish its run, or "
                      "run this command again)")
    if not evaluated:
        print("no seed evaluated yet")
        return
    tables = {ph: seed_table({s: r[ph] for s, r in evaluated.items() if ph in r}) for ph in physics}
    health = {s: run_health(out_dir / f"seed{s}" / "metrics.csv") for s in evaluated}
    for s, h in health.items():                              # where the curriculum left the stairs-up robots
        if h is not None:
            try:
                h |= stairs_up_level(read_state(out_dir / f"seed{s}" / "checkpoint.pt"))
            except (CheckpointError, ValueError, KeyError) as e:  # unreadable, or Ray collection: no level column
                print(f"seed {s}: no stairs-up level in the table ({e})")
    write_json({"seeds": sorted(evaluated), "starts": starts, "tables": tables, "runs": health},
               out_dir / "seeds.json")
    md = seeds_markdown(tables, f"{out_dir.name}: {len(evaluated)} seeds", command, describe_starts(starts)) \
        + "\n" + health_markdown(health)
    base_tables = None
    if baseline is not None:
        other = baseline / "seeds.json"
        theirs = json.loads(other.read_text()) if other.exists() else None
        if theirs is None:
            print(f"--baseline: {other} does not exist yet (no seed of it evaluated); seeds.md has no comparison")
        elif starts_of(theirs) != starts:
            print(f"--baseline: {other} is now from other starts ({start_flags(starts_of(theirs))}); seeds.md has no "
                  "comparison")
        else:
            base_tables = theirs["tables"]
            md += "\n" + gap_markdown(tables, base_tables, out_dir.name, baseline.name)
    md += "\n" + bar_markdown(tables, base_tables)
    (out_dir / "seeds.md").write_text(md)
    plot_seeds(tables, out_dir / "seeds.png")
    print(f"wrote {out_dir / 'seeds.md'}, seeds.json and seeds.png ({len(evaluated)} of {len(seeds)} seeds)")


if __name__ == "__main__":
    main()
