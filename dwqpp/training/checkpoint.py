"""Checkpoint files: written atomically (temp file + ``os.replace``), refused when a weight is non-finite, read
with ``weights_only=True`` and one-line errors that name the file. What they hold is ``Trainer.state_dict()``
(training/state.py)."""

from __future__ import annotations

import dataclasses
import os
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from dwqpp.training.config_io import config_from_dict, upgrade_config

if TYPE_CHECKING:
    from dwqpp.training.config import TrainCfg

# 3: the style reward weights in env.rewards only; 2: the config as plain data (config_io), loadable with
# weights_only=True, read and upgraded to 3 at load (config_io.upgrade_config); 1: the config pickled (convert.py)
FORMAT_VERSION = 3
READABLE_FORMATS = (2, 3)


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and says what to do."""


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file, or a run folder (a training run's ``--out-dir``) holding ``checkpoint.pt``."""
    path = Path(path)
    if path.is_dir():
        if not (path / "checkpoint.pt").exists():
            raise CheckpointError(f"{path} is a folder without checkpoint.pt: give a checkpoint file or a run folder")
        return path / "checkpoint.pt"
    if not path.exists():
        raise CheckpointError(f"checkpoint {path} does not exist")
    return path


def read_state(path: Path) -> dict:
    """The dict a checkpoint file holds; :class:`CheckpointError` (one line, naming the file) when it is unusable."""
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)       # data only: no code is unpickled
    except Exception as e:                    # truncated (a killed write), empty, not a torch file, or format 1
        if "dwqpp" in str(e):                 # format 1 pickled the config dataclasses, which weights_only refuses
            raise CheckpointError(f"{path} is a checkpoint of format 1 (a pickled config); convert it once with "
                                  f"python -m dwqpp.training.convert {path}") from None
        reason = str(e).strip().splitlines()[0][:120] if str(e).strip() else "no detail"
        raise CheckpointError(f"{path} is not a readable checkpoint ({type(e).__name__}: {reason}); a run keeps the "
                              f"one before as {previous_checkpoint(path).name}") from None
    if not isinstance(state, dict) or "model" not in state or "config" not in state:
        raise CheckpointError(f"{path} is a torch file but not a dwqpp checkpoint (no model and config entries)")
    if state.get("format") not in READABLE_FORMATS:
        raise CheckpointError(f"{path}: checkpoint format {state.get('format')} is not one this version reads "
                              f"({', '.join(map(str, READABLE_FORMATS))}); it was written by a newer dwqpp")
    if state["format"] != FORMAT_VERSION:
        state["config"] = upgrade_config(state["config"], state["format"])
        state["format"] = FORMAT_VERSION
    return state


# Config fields that size the run or its networks: a resume whose command line gives other values (another preset,
# say) would silently train another run from this one's weights, or fail deep inside load_state_dict.
SIZE_FIELDS = ("env.num_envs", "ppo.steps_per_env", "blind", "context", "actor_critic.actor_hidden",
               "actor_critic.critic_hidden", "obs.history", "obs.memory.num_scans", "env.sensor.kind",
               "env.sensor.rows", "env.sensor.cols")


def _field(config: dict, dotted: str) -> Any:
    value: Any = config
    for part in dotted.split("."):
        value = value.get(part) if isinstance(value, dict) else None
    return value


def size_mismatches(saved: dict, cfg: TrainCfg) -> list[str]:
    """``field: saved -> now`` for each :data:`SIZE_FIELDS` entry where ``cfg`` differs from a checkpoint's config."""
    now = dataclasses.asdict(cfg)
    out = []
    for f in SIZE_FIELDS:
        a, b = _field(saved, f), _field(now, f)
        if a is not None and _plain(a) != _plain(b):
            if not isinstance(a, dict):
                out.append(f"{f}: {a} -> {b}")
            elif any(_plain(a[k]) != _plain((b or {}).get(k)) for k in a):    # a field added since: not a size
                out.append(f"{f}.{next(k for k in a if _plain(a[k]) != _plain((b or {}).get(k)))} differs")
    return out


def _plain(v):
    return [_plain(x) for x in v] if isinstance(v, (list, tuple)) else v


def resume_source(cfg: TrainCfg) -> tuple[Path, dict] | None:
    """The checkpoint a ``resume=True`` run continues, read and checked before any work starts.

    None (a fresh run) only with ``cfg.fresh_if_missing`` when ``out_dir`` holds no checkpoint. An unreadable
    ``checkpoint.pt`` falls back to ``checkpoint.prev.pt`` with a warning; a checkpoint whose run had other sizes
    (:data:`SIZE_FIELDS`) is refused unless ``cfg.resume_override``.
    """
    path = Path(cfg.out_dir) / "checkpoint.pt"
    if not path.exists():
        if cfg.fresh_if_missing:
            return None
        raise CheckpointError(f"--resume: no checkpoint at {path}; check --out-dir, or add --fresh-if-missing to "
                              "start a new run there")
    try:
        state = read_state(path)
    except CheckpointError as e:
        prev = previous_checkpoint(path)
        if not prev.exists():
            raise
        try:
            state = read_state(prev)
        except CheckpointError as e_prev:
            raise CheckpointError(f"{e}; {e_prev}") from None
        warnings.warn(f"{e}: resuming from {prev} (iteration {state['iteration']}) instead", stacklevel=2)
        path = prev
    bad = size_mismatches(state.get("config", {}), cfg)
    if bad and not cfg.resume_override:
        raise CheckpointError(f"--resume: {path} was trained with other sizes ({'; '.join(bad)}); give the command "
                              "line it was trained with (its --preset and size flags), or add --resume-override")
    theirs, ours = phase_names(state.get("config", {}).get("schedule")), phase_names(cfg.schedule)
    if theirs != ours and not cfg.resume_override:
        said: dict[tuple, str] = {(): "a single-phase run"}
        raise CheckpointError(f"--resume: {path} was trained as {said.get(theirs, f'the schedule {list(theirs)}')}, "
                              f"this command runs {said.get(ours, f'the schedule {list(ours)}')}; give its --preset "
                              "(e.g. --preset cpu for a single-phase run), another --out-dir, or --resume-override")
    return path, state


def phase_names(schedule) -> tuple[tuple[str, int], ...]:
    """(name, until) per phase of a schedule given as Phases or as their saved dicts; () for none."""
    return tuple((p["name"], int(p["until"])) if isinstance(p, dict) else (p.name, p.until) for p in schedule or ())


def save_checkpoint(path: Path, state: dict) -> None:
    """Write a run's state (``Trainer.state_dict()``) to ``path`` atomically, keeping the file it replaces as
    ``checkpoint.prev.pt``; raise (writing nothing) if a weight is non-finite."""
    bad = [k for part in ("model", "model_ema") for k, v in state.get(part, {}).items()
           if torch.is_tensor(v) and v.is_floating_point() and not torch.isfinite(v).all()]
    if bad:
        raise RuntimeError(f"refusing to checkpoint non-finite tensors: {bad[:5]}")
    save_state(state, path, keep_previous=True)


def save_state(state: dict, path: Path, *, keep_previous: bool = False) -> None:
    """``torch.save`` to ``path`` atomically (a temp file, then ``os.replace``).

    ``keep_previous``: a file already at ``path`` survives as :func:`previous_checkpoint` (``checkpoint.prev.pt``),
    so a run that diverged in its last iterations (finite, so not refused by :func:`save_checkpoint`) can still be
    rolled back.
    """
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(state, tmp)
    if keep_previous and path.exists():
        os.replace(path, previous_checkpoint(path))
    os.replace(tmp, path)


def previous_checkpoint(path: Path) -> Path:
    """Where :func:`save_checkpoint` keeps the checkpoint it replaced: ``checkpoint.pt`` -> ``checkpoint.prev.pt``."""
    return path.with_suffix(".prev" + path.suffix)


WEIGHTS = ("auto", "raw", "ema")
WEIGHTS_HELP = ("which weights: the PPO iterate (raw), the moving average of the weights (ema; runs trained with "
                "--ppo.ema-decay > 0), or the average where the checkpoint has one, else the iterate (auto)")


def load_policy_state(path: str | Path, weights: str = "auto") -> tuple[dict, TrainCfg]:
    """(model state_dict, training config) of a checkpoint, for play / export / evaluation (:func:`read_policy`)."""
    model, cfg, _ = read_policy(path, weights)
    return model, cfg


def read_policy(path: str | Path, weights: str = "auto") -> tuple[dict, TrainCfg, str]:
    """(model state_dict, training config, which weights) of a checkpoint (a file or a run folder), read once.

    ``weights``: ``"raw"`` the PPO iterate, ``"ema"`` the moving average of the weights (``ppo.ema_decay``; an error
    if the run kept none), ``"auto"`` the average where there is one, else the iterate. The third element names
    what was read, for reports: ``"raw"`` or ``"ema (decay D)"``.
    """
    if weights not in WEIGHTS:
        raise ValueError(f"weights must be one of {WEIGHTS}, got {weights!r}")
    path = resolve_checkpoint(path)
    state = read_state(path)
    if weights == "ema" and "model_ema" not in state:
        raise ValueError(f"{path} holds no weight average (trained with ppo.ema_decay = 0); use weights 'raw'")
    try:
        cfg = config_from_dict(state["config"])
    except ValueError as e:
        raise CheckpointError(f"{path}: {e}") from None
    if weights != "raw" and "model_ema" in state:
        return state["model_ema"], cfg, f"ema (decay {state['ema_decay']})"
    return state["model"], cfg, "raw"
