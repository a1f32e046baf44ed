"""A training config as plain data: ``config_to_dict`` for checkpoints, ``config_from_dict`` to rebuild and validate.

Checkpoints store the config as a dict of numbers, strings, booleans, tuples and nested dicts (no pickled classes),
so they load with ``torch.load(weights_only=True)`` and read the same whatever the dataclasses' module layout. The
rebuild follows the dataclasses' type hints, turns lists back into tuples and runs every ``__post_init__``
validator; a field the classes do not have is an error naming its dotted path; a field the dict lacks (added after
the checkpoint was written) takes its default.
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from typing import Any

from dwqpp.training.config import TrainCfg


def upgrade_config(data: dict, version: int) -> dict:
    """A config dict written by checkpoint format ``version`` (2 or later) as the current format's (a new dict).

    - 2 -> 3: the reward curriculum's initial weights (``reward_curriculum.initial_weights``, pairs of term and w_0)
      move to the env's reward weights, which they overrode at every iteration (``env.rewards.<term> = w_0``); the
      curriculum keeps the term names (``reward_curriculum.terms``).
    """
    data = copy.deepcopy(data)
    if version <= 2:
        rc = data.get("reward_curriculum")
        if isinstance(rc, dict) and "initial_weights" in rc:
            pairs = rc.pop("initial_weights")
            rc["terms"] = [name for name, _ in pairs]
            rewards = data.setdefault("env", {}).setdefault("rewards", {})
            for name, w0 in pairs:
                rewards[name] = w0
    return data


def config_to_dict(cfg: Any) -> dict:
    """The config (a dataclass tree) as nested dicts."""
    return dataclasses.asdict(cfg)


def config_from_dict(data: dict, cls: type = TrainCfg) -> Any:
    """Rebuild a ``cls`` config from :func:`config_to_dict`'s output, validating every field (ValueError naming it)."""
    return _dataclass(cls, data, cls.__name__)


def _dataclass(cls: type, data: Any, path: str) -> Any:
    if not isinstance(data, dict):
        raise ValueError(f"config field {path} must be a dict of {cls.__name__}'s fields, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"config field {path}.{unknown[0]} is not a field of {cls.__name__} (written by another "
                         "version of dwqpp?)")
    kwargs = {k: _value(hints[k], v, f"{path}.{k}") for k, v in data.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(f"config field {path}: {e}") from None


def _value(tp: Any, value: Any, path: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _dataclass(tp, value, path)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for a in sorted(options, key=lambda a: not dataclasses.is_dataclass(a)):   # a dict: the dataclass first
            try:
                return _value(a, value, path)
            except ValueError as e:
                errors.append(str(e))
        raise ValueError(errors[0])
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"config field {path} must be a sequence, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_value(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if args and len(args) != len(value):
            raise ValueError(f"config field {path} must hold {len(args)} values, got {len(value)}")
        types_ = args or (Any,) * len(value)
        return tuple(_value(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(types_, value, strict=True)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ValueError(f"config field {path} must be a bool, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"config field {path} must be an int, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"config field {path} must be a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ValueError(f"config field {path} must be a string, got {value!r}")
        return value
    return value
