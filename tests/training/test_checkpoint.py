"""Checkpoints: format-1 configs (pickled before a field existed) convert to the behaviour they were trained with;
resumes restore the run and keep the command line's configuration."""

from __future__ import annotations

from dwqpp.training.config import TrainCfg
from dwqpp.training.convert import upgrade_format1_config as _upgrade_config


def test_old_config_keeps_the_sampled_velocity_input() -> None:
    cfg = TrainCfg()
    assert cfg.context.velocity_input == "mu"
    object.__delattr__(cfg.context, "velocity_input")     # what unpickling an older ContextCfg gives
    assert cfg.context.velocity_input == "mu"              # the class default would silently change the networks
    assert _upgrade_config(cfg).context.velocity_input == "z"
    fresh = TrainCfg()
    assert _upgrade_config(fresh).context.velocity_input == "mu"


def test_old_box_window_is_replaced_and_a_chosen_one_kept() -> None:
    """The earlier default window (1.5 m / 0.75 m) overflowed the box slots: loading takes the new default."""
    import dataclasses

    from dwqpp.envs.box_slots import BoxSlotCfg

    def with_slots(slots: BoxSlotCfg) -> TrainCfg:
        cfg = TrainCfg()
        return dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, box_slots=slots))

    old = _upgrade_config(with_slots(BoxSlotCfg(window=1.5, refresh=0.75)))
    assert (old.env.box_slots.window, old.env.box_slots.refresh) == (BoxSlotCfg().window, BoxSlotCfg().refresh)
    chosen = _upgrade_config(with_slots(BoxSlotCfg(window=2.0, refresh=0.5, slots=64)))
    assert (chosen.env.box_slots.window, chosen.env.box_slots.slots) == (2.0, 64)
    assert _upgrade_config(with_slots(None)).env.box_slots is None


def test_resumed_metrics_csv_gets_the_new_columns(tmp_path) -> None:
    """A metrics.csv written by an older version is rewritten with the current columns (old rows: nan) on resume."""
    import csv

    from dwqpp.training.logs import continue_metrics_csv

    path = tmp_path / "metrics.csv"
    path.write_text("iteration,frames,gone\n1,10,x\n2,20,y\n")
    fields = continue_metrics_csv(path, ("iteration", "frames", "rew_new"), 2)
    rows = list(csv.DictReader(path.open()))
    assert fields == ("iteration", "frames", "rew_new", "gone")
    assert [r["iteration"] for r in rows] == ["1", "2"] and rows[1]["rew_new"] == "nan" and rows[1]["gone"] == "y"


def test_resume_drops_the_rows_written_after_the_checkpoint(tmp_path) -> None:
    """A run killed after its checkpoint at iteration 2 logged 3 and 4; resuming from 2 must not repeat them."""
    import csv

    from dwqpp.training.logs import continue_metrics_csv

    path = tmp_path / "metrics.csv"
    path.write_text("iteration,frames\n1,10\n2,20\n3,30\n4,40\n")
    continue_metrics_csv(path, ("iteration", "frames"), 2)
    assert [r["iteration"] for r in csv.DictReader(path.open())] == ["1", "2"]
    continue_metrics_csv(path, ("iteration", "frames"), 4)   # nothing past the checkpoint: the file is left alone
    assert [r["iteration"] for r in csv.DictReader(path.open())] == ["1", "2"]


def test_resume_starts_the_episode_statistics_afresh(tmp_path) -> None:
    """The resumed env restarts every episode, so the running return / length must not continue the saved ones."""
    import dataclasses

    import torch

    from dwqpp.training.checkpoint import read_state, save_checkpoint
    from dwqpp.training.presets import smoke_preset
    from dwqpp.training.trainer import Trainer

    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                              out_dir=str(tmp_path / "run"))
    trainer = Trainer(cfg)
    trainer.running_length.fill_(900.0)                       # robots 900 steps into episodes that the resume ends
    trainer.running_return.fill_(3.0)
    trainer.iteration = 7
    save_checkpoint(tmp_path / "checkpoint.pt", trainer.state_dict())
    resumed = Trainer(cfg)
    resumed.load_state_dict(read_state(tmp_path / "checkpoint.pt"), str(tmp_path / "checkpoint.pt"))
    assert resumed.iteration == 7
    assert torch.equal(resumed.running_length, torch.zeros(8)) and torch.equal(resumed.running_return, torch.zeros(8))


def test_resume_keeps_the_saved_step_size_unless_lr_was_changed(tmp_path) -> None:
    """The saved lr (where an adaptive schedule left it) is restored; a --ppo.lr changed at the resume wins, warned."""
    import dataclasses

    import pytest

    from dwqpp.training.checkpoint import read_state, save_checkpoint
    from dwqpp.training.presets import smoke_preset
    from dwqpp.training.trainer import Trainer

    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                              out_dir=str(tmp_path / "run"))
    trainer = Trainer(cfg)
    trainer.lr = 4e-4                                          # as if the KL-adaptive schedule had moved it
    save_checkpoint(tmp_path / "checkpoint.pt", trainer.state_dict())
    same = Trainer(cfg)
    same.load_state_dict(read_state(tmp_path / "checkpoint.pt"), str(tmp_path / "checkpoint.pt"))
    assert same.lr == 4e-4 and all(g["lr"] == 4e-4 for g in same.optim.param_groups)
    changed = Trainer(dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, lr=3e-4)))
    with pytest.warns(UserWarning, match="step size restarts at 0.0003"):
        changed.load_state_dict(read_state(tmp_path / "checkpoint.pt"), str(tmp_path / "checkpoint.pt"))
    assert changed.lr == 3e-4 and all(g["lr"] == 3e-4 for g in changed.optim.param_groups)


def test_old_config_keeps_unclamped_actions() -> None:
    """Checkpoints trained before env.action_clip existed are evaluated as they were trained: actions unclamped."""
    import dataclasses

    cfg = TrainCfg()
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env))   # a copy: TrainCfg's default env is shared
    assert cfg.env.action_clip == 10.0
    object.__delattr__(cfg.env, "action_clip")             # what unpickling an older QuadrupedCfg gives
    assert _upgrade_config(cfg).env.action_clip == 0.0
    assert _upgrade_config(TrainCfg()).env.action_clip == 10.0


def test_resume_uses_the_configured_loss_coefficients(tmp_path) -> None:
    """ClipPPOLoss keeps its coefficients as buffers (in the state dict); a resume with other values trains with
    those (before the fix, --loss.ppo.entropy-coeff 0 at a resume trained with the checkpoint's 0.01), warned."""
    import dataclasses
    import warnings

    import pytest

    from dwqpp.training.checkpoint import read_state, save_checkpoint
    from dwqpp.training.presets import smoke_preset
    from dwqpp.training.trainer import Trainer

    base = smoke_preset()
    cfg = dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                              out_dir=str(tmp_path / "run"))
    save_checkpoint(tmp_path / "checkpoint.pt", Trainer(cfg).state_dict())
    ppo = dataclasses.replace(cfg.loss.ppo, entropy_coeff=0.0, clip_epsilon=0.1)
    changed = Trainer(dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, ppo=ppo)))
    with pytest.warns(UserWarning, match=r"loss.ppo.entropy_coeff is 0 here and was 0.01"):
        changed.load_state_dict(read_state(tmp_path / "checkpoint.pt"), str(tmp_path / "checkpoint.pt"))
    assert float(changed.loss.ppo.entropy_coeff) == 0.0
    assert float(changed.loss.ppo.clip_epsilon) == pytest.approx(0.1)
    assert float(changed.loss.ppo.clip_value) == pytest.approx(0.1)        # clip_value=True: the ratio's epsilon
    same = Trainer(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                                     # nothing changed: nothing to say
        same.load_state_dict(read_state(tmp_path / "checkpoint.pt"), str(tmp_path / "checkpoint.pt"))
    assert float(same.loss.ppo.entropy_coeff) == pytest.approx(cfg.loss.ppo.entropy_coeff)
