"""The moving average of the weights (``ppo.ema_decay``, training/averaging.py).

(a) ``polyak_``: closed form under a constant target, hand-computed steps, range checks.
(b) ``WeightAverage`` averages trainable parameters only and loads back into its module.
(c) In the trainer: the average leaves the PPO trajectory bit for bit as it is, is saved, read back by
    ``load_policy_state`` (auto / raw / ema), restored on resume, and started at the checkpoint's weights when it is
    turned on at a resume; ``keep_every`` keeps numbered copies.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import torch
from torch import nn

from dwqpp.training.averaging import WeightAverage, average_checkpoints, polyak_
from dwqpp.training.checkpoint import load_policy_state, read_policy
from dwqpp.training.config import PPOCfg, TrainCfg
from dwqpp.training.presets import smoke_preset
from dwqpp.training.trainer import Trainer


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("decay", [0.0, 0.5, 0.9, 0.999])
def test_polyak_closed_form_under_a_constant_target(seed: int, decay: float) -> None:
    """avg_n = x + decay^n (avg_0 - x) when every update sees the same x."""
    g = torch.Generator().manual_seed(seed)
    a0, x = torch.randn(7, 3, generator=g), torch.randn(7, 3, generator=g)
    avg = [a0.clone()]
    for _ in range(10):
        polyak_(avg, [x], decay)
    torch.testing.assert_close(avg[0], x + decay ** 10 * (a0 - x), rtol=1e-5, atol=1e-6)


def test_polyak_hand_computed() -> None:
    avg = [torch.tensor([0.0, 4.0])]
    polyak_(avg, [torch.tensor([1.0, 0.0])], 0.75)           # 0.75 * [0, 4] + 0.25 * [1, 0] = [0.25, 3]
    torch.testing.assert_close(avg[0], torch.tensor([0.25, 3.0]))
    polyak_(avg, [torch.tensor([2.25, 3.0])], 0.75)          # 0.75 * [0.25, 3] + 0.25 * [2.25, 3] = [0.75, 3]
    torch.testing.assert_close(avg[0], torch.tensor([0.75, 3.0]))


def test_polyak_and_config_refuse_bad_decays() -> None:
    with pytest.raises(ValueError, match="decay"):
        polyak_([torch.zeros(1)], [torch.zeros(1)], 1.0)
    with pytest.raises(ValueError, match="new has 2"):
        polyak_([torch.zeros(1)], [torch.zeros(1), torch.zeros(1)], 0.5)
    with pytest.raises(ValueError, match="ema_decay"):
        PPOCfg(ema_decay=1.0)
    with pytest.raises(ValueError, match="ema_decay"):
        PPOCfg(ema_decay=-0.1)
    with pytest.raises(ValueError, match="keep_every"):
        TrainCfg(keep_every=-1)
    with pytest.raises(ValueError, match="decay"):
        WeightAverage(nn.Linear(2, 2), 0.0)


def test_weight_average_covers_trainable_parameters_only() -> None:
    torch.manual_seed(0)
    net = nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4), nn.Linear(4, 2))
    net[2].bias.requires_grad_(False)
    avg = WeightAverage(net, 0.5)
    assert "2.bias" not in avg.keys and "1.running_mean" not in avg.keys and "0.weight" in avg.keys
    w0 = net[0].weight.detach().clone()
    with torch.no_grad():
        net[0].weight.add_(2.0)
    avg.update()
    state = avg.state_dict()
    torch.testing.assert_close(state["0.weight"], w0 + 1.0)                 # halfway to the new weights
    assert torch.equal(state["1.running_mean"], net[1].running_mean)         # buffers: the module's own
    other = WeightAverage(net, 0.5)
    other.load_state_dict(state)
    torch.testing.assert_close(other.avg[0], w0 + 1.0)
    copy = nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4), nn.Linear(4, 2))
    copy.load_state_dict(state)                                              # a loadable state of the module
    with pytest.raises(KeyError, match="lacks"):
        other.load_state_dict({})


def test_weight_average_keeps_a_shared_parameter_once() -> None:
    torch.manual_seed(0)
    shared = nn.Linear(3, 3)
    net = nn.ModuleDict({"a": nn.Sequential(shared, nn.Linear(3, 1)), "b": nn.Sequential(shared)})
    avg = WeightAverage(net, 0.5)
    assert len(avg.keys) == 6 and len(avg.avg) == 4                         # a.0.* and b.0.* are one tensor each
    w0 = shared.weight.detach().clone()
    with torch.no_grad():
        shared.weight.add_(2.0)
    avg.update()
    state = avg.state_dict()
    torch.testing.assert_close(state["a.0.weight"], w0 + 1.0)
    assert torch.equal(state["a.0.weight"], state["b.0.weight"])            # both keys carry the one average
    other = WeightAverage(net, 0.5)
    other.load_state_dict(state)
    torch.testing.assert_close(other.avg[0], w0 + 1.0)


def tiny_cfg(out: Path, **ppo) -> TrainCfg:
    base = smoke_preset()
    return dataclasses.replace(base, env=dataclasses.replace(base.env, num_envs=8, nthread=1), torch_threads=1,
                               out_dir=str(out), iterations=2, checkpoint_every=2,
                               ppo=dataclasses.replace(base.ppo, steps_per_env=8, minibatches=2, epochs=1, **ppo))


def test_trainer_average_is_saved_read_back_and_resumed(tmp_path: Path) -> None:
    plain = Trainer(tiny_cfg(tmp_path / "plain"))
    plain.run()
    cfg = tiny_cfg(tmp_path / "ema", ema_decay=0.5)
    trainer = Trainer(cfg)
    initial = [a.clone() for a in trainer.average.avg]
    trainer.run()
    # PPO steps the raw weights exactly as without the average
    for k, v in plain.loss.state_dict().items():
        if torch.is_tensor(v):
            assert torch.equal(v, trainer.loss.state_dict()[k]), k
    # avg_2 = 0.25 * theta_0 + 0.25 * theta_1 + 0.5 * theta_2: between the start and the end, equal to neither
    raw = trainer.loss.state_dict()
    ema = trainer.average.state_dict()
    k0 = trainer.average.keys[0]
    assert not torch.equal(ema[k0], raw[k0]) and not torch.equal(ema[k0], initial[0])
    assert all(torch.isfinite(ema[k]).all() for k in trainer.average.keys)

    ckpt = tmp_path / "ema" / "checkpoint.pt"
    auto, _ = load_policy_state(ckpt)
    assert torch.equal(auto[k0], ema[k0]) and read_policy(ckpt)[2] == "ema (decay 0.5)"
    iterate, _ = load_policy_state(ckpt, "raw")
    assert torch.equal(iterate[k0], raw[k0]) and read_policy(ckpt, "raw")[2] == "raw"
    plain_ckpt = tmp_path / "plain" / "checkpoint.pt"
    assert read_policy(plain_ckpt)[2] == "raw"
    with pytest.raises(ValueError, match="no weight average"):
        load_policy_state(plain_ckpt, "ema")
    with pytest.raises(ValueError, match="weights must be"):
        load_policy_state(ckpt, "mean")

    resumed = Trainer(dataclasses.replace(cfg, resume=True))
    for a, b in zip(resumed.average.avg, trainer.average.avg, strict=True):
        assert torch.equal(a, b)
    with pytest.warns(UserWarning, match="average is dropped"):       # resumed without --ppo.ema-decay
        Trainer(dataclasses.replace(cfg, resume=True, ppo=dataclasses.replace(cfg.ppo, ema_decay=0.0)))
    # turned on at a resume of a run that had none: it starts at the checkpoint's weights
    late = Trainer(dataclasses.replace(cfg, out_dir=str(tmp_path / "plain"), resume=True))
    torch.testing.assert_close(late.average.state_dict()[k0], plain.loss.state_dict()[k0], rtol=0, atol=0)


def test_keep_every_keeps_numbered_copies(tmp_path: Path) -> None:
    cfg = dataclasses.replace(tiny_cfg(tmp_path / "keep"), iterations=3, checkpoint_every=25, keep_every=2)
    Trainer(cfg).run()
    assert sorted(p.name for p in (tmp_path / "keep").glob("checkpoint*.pt")) == [
        "checkpoint.prev.pt", "checkpoint.pt", "checkpoint_it00002.pt"]


def test_keep_at_end_keeps_the_last_checkpoint_of_a_call(tmp_path: Path) -> None:
    cfg = dataclasses.replace(tiny_cfg(tmp_path / "end"), iterations=2, checkpoint_every=25, keep_at_end=True)
    Trainer(cfg).run()
    Trainer(dataclasses.replace(cfg, iterations=3, resume=True)).run()          # a second phase of the same run
    assert sorted(p.name for p in (tmp_path / "end").glob("checkpoint_it*.pt")) == [
        "checkpoint_it00002.pt", "checkpoint_it00003.pt"]
    kept = torch.load(tmp_path / "end" / "checkpoint_it00002.pt", weights_only=False)
    assert kept["iteration"] == 2


def test_average_checkpoints_is_the_mean_of_the_iterates(tmp_path: Path) -> None:
    cfg = dataclasses.replace(tiny_cfg(tmp_path / "avg", ema_decay=0.5), iterations=2, checkpoint_every=1,
                              keep_every=1)
    trainer = Trainer(cfg)
    trainer.run()
    paths = [tmp_path / "avg" / f"checkpoint_it{i:05d}.pt" for i in (1, 2)]
    states = [torch.load(p, weights_only=False) for p in paths]
    out = average_checkpoints(paths)
    k = trainer.average.keys[0]
    torch.testing.assert_close(out["model"][k], (states[0]["model"][k] + states[1]["model"][k]) / 2)
    assert out["iteration"] == 2 and "model_ema" not in out and [i for _, i in out["averaged_from"]] == [1, 2]
    torch.save(out, tmp_path / "mean.pt")
    model, _ = load_policy_state(tmp_path / "mean.pt")                        # auto: no average inside, the mean
    torch.testing.assert_close(model[k], out["model"][k])
    with pytest.raises(ValueError, match="at least 2"):
        average_checkpoints(paths[:1])
