"""Convert a checkpoint of format 1 (the config pickled as dataclasses) to the current format (the config as data).

    python -m dwqpp.training.convert OLD.pt                # in place; the original is kept as OLD.format1.pt
    python -m dwqpp.training.convert OLD.pt --out NEW.pt

Format 1 pickled the frozen config dataclasses, so a field added after a checkpoint was written read the class
default. The conversion gives such fields the value that reproduces that checkpoint's networks and simulator (the
list below), writes the config with ``config_to_dict`` and checks that ``config_from_dict`` rebuilds it. It
unpickles the old file (``weights_only=False``): convert only checkpoints you trust.

- ``context.velocity_input`` missing: ``"z"`` (the velocity head read the sampled z^p before the field existed);
- ``env.action_clip`` missing: ``0.0`` (actions reached the robot unclamped before the clamp existed);
- ``reward_curriculum.initial_weights``: the weights become ``env.rewards``' style weights, the names
  ``reward_curriculum.terms`` (as ``config_io.upgrade_config`` does for format 2);
- ``env.box_slots`` at the old default window 1.5 m / refresh 0.75 m: the current default (that window overflowed
  the box slots on stairs; the simulator's box selection, not the policy).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import torch

from dwqpp.envs.box_slots import BoxSlotCfg
from dwqpp.training.checkpoint import FORMAT_VERSION, CheckpointError, save_state
from dwqpp.training.config import TrainCfg
from dwqpp.training.config_io import config_from_dict, config_to_dict

OLD_BOX_WINDOW = (1.5, 0.75)   # BoxSlotCfg (window, refresh) default before the window was narrowed


def upgrade_format1_config(cfg: TrainCfg) -> TrainCfg:
    """Give the fields a format-1 config lacks the values that reproduce its checkpoint (the module's list)."""
    if "velocity_input" not in vars(cfg.context):
        object.__setattr__(cfg.context, "velocity_input", "z")
    if "action_clip" not in vars(cfg.env):
        object.__setattr__(cfg.env, "action_clip", 0.0)
    slots = cfg.env.box_slots
    if slots is not None and (slots.window, slots.refresh) == OLD_BOX_WINDOW:
        object.__setattr__(cfg.env, "box_slots", dataclasses.replace(slots, window=BoxSlotCfg().window,
                                                                     refresh=BoxSlotCfg().refresh))
    rc = cfg.reward_curriculum
    if "terms" not in vars(rc):                  # format 2 -> 3 (config_io.upgrade_config): w_0 moves to env.rewards
        pairs = vars(rc).pop("initial_weights", ())
        object.__setattr__(rc, "terms", tuple(n for n, _ in pairs) or type(rc)().terms)
        if pairs:
            object.__setattr__(cfg.env, "rewards", dataclasses.replace(cfg.env.rewards, **dict(pairs)))
    for f in dataclasses.fields(cfg):            # other later fields: their defaults, made explicit in the dict
        if f.name not in vars(cfg):
            object.__setattr__(cfg, f.name, getattr(TrainCfg(), f.name))
    return cfg


def convert_state(state: dict) -> dict:
    """A format-1 checkpoint dict as a current one (the config as data, no pickled classes)."""
    if state.get("format") != 1 or "config_obj" not in state:
        raise CheckpointError(f"not a format-1 checkpoint (format {state.get('format')!r}); nothing to convert")
    data = config_to_dict(upgrade_format1_config(state["config_obj"]))
    config_from_dict(data)                                                # rebuilds and validates
    out = {k: v for k, v in state.items() if k != "config_obj"}
    out["config"], out["format"] = data, FORMAT_VERSION
    return out


def convert_checkpoint(src: Path, out: Path | None = None) -> Path:
    """Write ``src`` (format 1) in the current format to ``out`` (default: ``src``, keeping ``src.format1.pt``)."""
    src = Path(src)
    if not src.is_file():
        raise CheckpointError(f"checkpoint {src} does not exist")
    try:
        state = torch.load(src, map_location="cpu", weights_only=False)
    except Exception as e:
        raise CheckpointError(f"{src} is not a readable checkpoint ({type(e).__name__})") from None
    new = convert_state(state)
    dst = Path(out) if out is not None else src
    if dst == src:
        src.replace(src.with_suffix(".format1.pt"))
    save_state(new, dst)
    return dst


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m dwqpp.training.convert", description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--out", type=Path, default=None, help="where to write (default: in place, keeping *.format1.pt)")
    a = p.parse_args(argv)
    try:
        dst = convert_checkpoint(a.checkpoint, a.out)
    except CheckpointError as e:
        raise SystemExit(str(e)) from None
    print(f"wrote {dst} (format {FORMAT_VERSION})")


if __name__ == "__main__":
    main()
