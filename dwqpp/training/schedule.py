"""A run in declared phases: each phase is the recipe's command line plus its own flags, up to an iteration.

The stairs lineage of the released checkpoint was trained as five commands, each a ``--resume`` of the run with
other flags (the model card of ``checkpoints/dreamwaqpp/``). A schedule declares those commands in the config
(``TrainCfg.schedule``), and :func:`run_schedule` runs them one after another on one ``out_dir``: phase k is
``parse(phase.flags + argv + ["--iterations", until_k, "--resume", "--fresh-if-missing"])``, so a phase changes the
config exactly as its command did, every phase starts from the checkpoint the previous one wrote (each restart
begins every robot's episode afresh, as the hand-run resumes did), and calling the recipe again continues the phase
the checkpoint is in. Flags on the recipe's command line come after a phase's, so they win. A phase must not change
the sizes of the run (robots, steps, networks): the resume refuses it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dwqpp.training.checkpoint import read_state, resume_source
from dwqpp.training.config import Phase, TrainCfg
from dwqpp.training.trainer import Trainer, summary


class ScheduleError(ValueError):
    """A schedule or a command line that cannot run as a schedule; the message says what to change."""


def check_schedule(schedule: tuple[Phase, ...], iterations: int) -> None:
    """Phases in order of their ends, distinct names, the last ending at the run's ``iterations``."""
    ends = [p.until for p in schedule]
    if ends and ends[-1] != iterations:
        raise ScheduleError(f"the last phase ends at iteration {ends[-1]} but the run's iterations is {iterations}")
    if ends != sorted(set(ends)):
        raise ScheduleError(f"schedule phases must end at increasing iterations, got {ends}")
    names = [p.name for p in schedule]
    if len(set(names)) != len(names):
        raise ScheduleError(f"schedule phase names must be distinct, got {names}")


def current_phase(schedule: tuple[Phase, ...], iteration: int) -> int | None:
    """Index of the phase that trains iteration ``iteration + 1``; None when the schedule is done."""
    return next((i for i, p in enumerate(schedule) if p.until > iteration), None)


def phase_argv(phase: Phase, argv: list[str]) -> list[str]:
    """The command line of one phase: its flags, then the recipe's (which win), then the schedule's own (each phase's
    last checkpoint is kept as ``checkpoint_itNNNNN.pt``, to branch other runs from)."""
    return [*phase.flags, *argv, "--iterations", str(phase.until), "--resume", "--fresh-if-missing", "--keep-at-end"]


def run_schedule(parse: Callable[[list[str]], TrainCfg], argv: list[str]) -> tuple[Trainer | None, list[str]]:
    """Run the phases of ``parse(argv).schedule`` from wherever ``out_dir``'s checkpoint stands.

    Returns the last phase's trainer (None when the schedule was already done) and one summary line per phase run.
    A phase stopped by ``--max-minutes`` ends the call; the next call continues it.
    """
    cfg = parse(argv)
    schedule = cfg.schedule
    check_schedule_command(cfg, argv)
    iteration = checkpoint_iteration(cfg)
    trainer, lines = None, []
    while (k := current_phase(schedule, iteration)) is not None:
        phase = schedule[k]
        trainer = Trainer(parse(phase_argv(phase, argv)))
        rows = trainer.run()
        lines.append(f"phase {k + 1}/{len(schedule)} ({phase.name}): " + summary(trainer, rows))
        out_of_time = cfg.max_minutes > 0 and trainer.wall > 60 * cfg.max_minutes
        if trainer.iteration < phase.until or (out_of_time and k + 1 < len(schedule)):
            lines.append(f"stopped in phase {phase.name!r} at iteration {trainer.iteration} (--max-minutes counts "
                         "the run's whole wall time): run the command with a larger one, or without, to continue")
            break
        iteration = trainer.iteration
    return trainer, lines


def check_schedule_command(cfg: TrainCfg, argv: list[str]) -> None:
    """What :func:`run_schedule` refuses in a command line before it builds anything."""
    if not cfg.schedule:
        raise ScheduleError("the config has no schedule (TrainCfg.schedule is empty)")
    if "--iterations" in argv or "--resume" in argv:
        raise ScheduleError("with a schedule, --iterations and --resume are the schedule's: leave them out (or "
                            "train one phase with --preset cpu)")
    check_schedule(cfg.schedule, cfg.iterations)


def checkpoint_iteration(cfg: TrainCfg) -> int:
    """The iteration of ``out_dir``'s checkpoint, 0 when there is none."""
    ckpt = Path(cfg.out_dir) / "checkpoint.pt"
    return int(read_state(ckpt)["iteration"]) if ckpt.exists() else 0


def preflight(parse: Callable[[list[str]], TrainCfg], argv: list[str]) -> None:
    """Raise what :func:`train_command` would refuse (a bad schedule command line, an unusable checkpoint to resume),
    reading the checkpoint but building nothing."""
    cfg = parse(argv)
    if not cfg.schedule:
        if cfg.resume:
            resume_source(cfg)
        return
    check_schedule_command(cfg, argv)
    k = current_phase(cfg.schedule, checkpoint_iteration(cfg))
    if k is not None:
        resume_source(parse(phase_argv(cfg.schedule[k], argv)))


def train_command(parse: Callable[[list[str]], TrainCfg], argv: list[str]) -> list[str]:
    """What a training recipe does with its command line: one run, or the phases of its preset's schedule.

    Returns the summary lines to print; unusable checkpoints and schedules raise :class:`CheckpointError` /
    :class:`ScheduleError` (one line each, for the recipe to print) before any work starts.
    """
    cfg = parse(argv)
    if not cfg.schedule:
        trainer = Trainer(cfg)
        return [summary(trainer, trainer.run())]
    _, lines = run_schedule(parse, argv)
    return lines or [f"{cfg.out_dir}: the schedule is done (iteration {cfg.schedule[-1].until})"]

