"""The config as data (config_io) and the one-time conversion of format-1 checkpoints (convert.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch

from dwqpp.training.checkpoint import FORMAT_VERSION, CheckpointError, read_policy, read_state, save_checkpoint
from dwqpp.training.config import TrainCfg
from dwqpp.training.config_io import config_from_dict, config_to_dict, upgrade_config
from dwqpp.training.convert import convert_checkpoint, main
from dwqpp.training.presets import PRESETS, smoke_preset
from dwqpp.training.trainer import Trainer


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_every_preset_survives_the_round_trip_as_data(preset: str) -> None:
    cfg = PRESETS[preset]()
    data = config_to_dict(cfg)
    assert config_from_dict(data) == cfg
    lists = {**data, "env": {**data["env"], "commands": {**data["env"]["commands"], "lin_vel_x": [0.0, 1.0]}}}
    assert config_from_dict(lists).env.commands.lin_vel_x == (0.0, 1.0)          # lists come back as tuples


def test_bad_config_data_is_named_by_its_dotted_field() -> None:
    data = config_to_dict(TrainCfg())
    with pytest.raises(ValueError, match=r"TrainCfg\.ppo\.epoch is not a field of PPOCfg"):
        config_from_dict({**data, "ppo": {**data["ppo"], "epoch": 5}})
    with pytest.raises(ValueError, match=r"TrainCfg\.ppo\.epochs must be an int, got '5'"):
        config_from_dict({**data, "ppo": {**data["ppo"], "epochs": "5"}})
    with pytest.raises(ValueError, match=r"TrainCfg\.ppo: .*epochs must be"):                # the validator runs
        config_from_dict({**data, "ppo": {**data["ppo"], "epochs": 0}})
    older = {**data, "ppo": {k: v for k, v in data["ppo"].items() if k != "fused"}}     # a field added later
    assert config_from_dict(older).ppo.fused == TrainCfg().ppo.fused


def _format1(tmp_path: Path) -> tuple[Path, Trainer]:
    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                              out_dir=str(tmp_path / "run"))
    trainer = Trainer(cfg)
    path = tmp_path / "run" / "checkpoint.pt"
    save_checkpoint(path, trainer.state_dict())
    state = torch.load(path, weights_only=True)
    old_cfg = dataclasses.replace(cfg, context=dataclasses.replace(cfg.context))
    object.__delattr__(old_cfg.context, "velocity_input")       # a config pickled before the field existed
    state.update(format=1, config_obj=old_cfg)
    torch.save(state, path)
    return path, trainer


def test_format1_is_refused_with_the_command_and_converts_in_place(tmp_path: Path) -> None:
    path, trainer = _format1(tmp_path)
    with pytest.raises(CheckpointError, match=r"format 1 \(a pickled config\); convert it once with python -m "
                                              r"dwqpp\.training\.convert .*checkpoint\.pt"):
        read_policy(path)
    main([str(path)])
    assert path.with_suffix(".format1.pt").is_file()
    state = torch.load(path, weights_only=True)                 # plain data now
    assert state["format"] == FORMAT_VERSION and "config_obj" not in state
    model, cfg, _ = read_policy(path)
    assert cfg.context.velocity_input == "z"                    # the behaviour it was trained with
    assert all(torch.equal(model[k], v) for k, v in trainer.loss.state_dict().items())
    with pytest.raises(CheckpointError, match="not a format-1 checkpoint"):
        convert_checkpoint(path)


def test_format2_config_reads_with_the_curriculum_weights_moved_to_the_env(tmp_path: Path) -> None:
    data = config_to_dict(TrainCfg())
    rc = data["reward_curriculum"]
    del rc["terms"]                                              # format 2: (term, w_0) pairs in the curriculum
    rc["initial_weights"] = [["style_joint_torque", -1e-5], ["style_smoothness", -2e-5]]
    cfg = config_from_dict(upgrade_config(data, 2))
    assert cfg.reward_curriculum.terms == ("style_joint_torque", "style_smoothness")
    assert cfg.env.rewards.style_joint_torque == -1e-5 and cfg.env.rewards.style_smoothness == -2e-5
    assert cfg.style_weights() == {"style_joint_torque": -1e-5, "style_smoothness": -2e-5}
    path = tmp_path / "format2.pt"
    torch.save({"format": 2, "model": {}, "config": data}, path)
    state = read_state(path)
    assert state["format"] == FORMAT_VERSION and state["config"]["env"]["rewards"]["style_smoothness"] == -2e-5


def test_curriculum_terms_must_be_reward_terms() -> None:
    from dwqpp.objectives.reward_curriculum import RewardCurriculumCfg

    with pytest.raises(ValueError, match=r"reward_curriculum.terms: 'style_x' is not a reward term of env.rewards"):
        TrainCfg(reward_curriculum=RewardCurriculumCfg(terms=("style_x",)))
