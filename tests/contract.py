"""Contract tests shared by the dwqpp observation transforms (docs/reference.md, "Code conventions"), run over
:mod:`tests.toy_env`.

Subclass :class:`TransformContract` as ``TestXxxContract`` and implement :meth:`make_transform`. The suite checks
``check_env_specs`` alone and inside the full chain (``Compose``), partial resets (other rows' state untouched),
fresh output tensors, determinism given the generator, the evaluation switch and the explicit replay-buffer error.
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.envs import Compose, Transform, TransformedEnv
from torchrl.envs.utils import check_env_specs, step_mdp

from dwqpp.transforms.base import set_evaluation
from dwqpp.transforms.delay import ProprioDelay
from dwqpp.transforms.failures import ExteroFailure
from dwqpp.transforms.history import ProprioHistory
from dwqpp.transforms.memory import ExteroceptiveMemory
from dwqpp.transforms.point_noise import PointNoise
from dwqpp.transforms.proprio_noise import ProprioNoise
from dwqpp.transforms.roll_drop import RollDrop
from dwqpp.transforms.sensor_bias import SensorBias
from tests.toy_env import ToyScanEnv

# Order of the training pipeline: extero failures -> bias -> noise -> memory; delay -> noise -> drop -> history.
CHAIN = (ExteroFailure, SensorBias, PointNoise, ExteroceptiveMemory, ProprioDelay, ProprioNoise, RollDrop,
         ProprioHistory)


def gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def full_chain(seed: int = 1, *, replace: Transform | None = None) -> Compose:
    """The paper's pipeline (without failures) as a Compose; ``replace`` takes the slot of its own type."""
    made = {SensorBias: SensorBias(generator=gen(seed)), PointNoise: PointNoise(generator=gen(seed + 1)),
            ExteroceptiveMemory: ExteroceptiveMemory(), ProprioDelay: ProprioDelay(generator=gen(seed + 2)),
            ProprioNoise: ProprioNoise(generator=gen(seed + 3)), RollDrop: RollDrop(generator=gen(seed + 4)),
            ProprioHistory: ProprioHistory()}
    if replace is not None:
        made[type(replace)] = replace
    return Compose(*(made[t] for t in CHAIN if t in made))


def make_env(transform: Transform | None, *, num_envs: int = 6, seed: int = 0, max_steps: int = 12) -> TransformedEnv:
    base = ToyScanEnv(num_envs=num_envs, max_steps=max_steps, generator=gen(seed))
    return TransformedEnv(base, transform) if transform is not None else TransformedEnv(base)


def run(env: TransformedEnv, steps: int, seed: int = 7) -> list[TensorDictBase]:
    """Step with auto-reset and fixed random actions; returns the post-step ``next`` tensordicts."""
    g = gen(seed)
    td = env.reset()
    out = []
    for _ in range(steps):
        td.set("action", 2 * torch.rand(env.action_spec.shape, generator=g) - 1)
        td, td_next = env.step_and_maybe_reset(td)
        out.append(td.get("next").clone())
        td = td_next
    return out


class TransformContract:
    """Base class of the per-transform contract tests."""

    randomizer = True     # inactive (identity) in evaluation mode
    num_envs = 6

    def make_transform(self, generator: torch.Generator) -> Transform:
        raise NotImplementedError

    def out_keys(self) -> list[str]:
        return list(self.make_transform(gen(0)).out_keys)

    def test_check_env_specs(self) -> None:
        check_env_specs(make_env(self.make_transform(gen(3))))

    def test_check_env_specs_in_full_chain(self) -> None:
        env = make_env(full_chain(replace=self.make_transform(gen(3))))
        check_env_specs(env)
        run(env, 15)  # through several auto-resets

    def test_partial_reset_leaves_other_rows(self) -> None:
        t = self.make_transform(gen(3))
        env = make_env(t, max_steps=10**6)
        td = env.reset()
        for _ in range(7):
            td = step_mdp(env.step(td.set("action", env.action_spec.rand())))
        before = {k: v.clone() for k, v in t.named_buffers() if v.ndim and v.shape[0] == self.num_envs}
        rows = torch.tensor([True, False, True, False, False, True])
        env.reset(td.set("_reset", rows[:, None]))
        after = dict(t.named_buffers())
        assert before, "the transform keeps no per-robot state"
        for k, v in before.items():
            assert torch.equal(after[k][~rows], v[~rows]), f"buffer {k} changed in rows that were not reset"
        env.step(td.set("action", env.action_spec.rand()))

    def test_outputs_are_fresh_tensors(self) -> None:
        env = make_env(self.make_transform(gen(3)))
        td = env.reset()
        td = env.step(td.set("action", env.action_spec.rand()))
        first = td.get("next").select(*self.out_keys())
        kept = first.clone()
        env.step(step_mdp(td).set("action", env.action_spec.rand()))           # the state moves on
        assert (first == kept).all()

    def test_deterministic_given_generator(self) -> None:
        a = run(make_env(self.make_transform(gen(5))), 8)
        b = run(make_env(self.make_transform(gen(5))), 8)
        for x, y in zip(a, b, strict=True):
            assert (x.select(*self.out_keys()) == y.select(*self.out_keys())).all()

    def test_evaluation_mode(self) -> None:
        transformed = make_env(self.make_transform(gen(5)))
        assert set_evaluation(transformed) == 1
        got = run(transformed, 8)
        bare, training = run(make_env(None), 8), run(make_env(self.make_transform(gen(5))), 8)
        want = bare if self.randomizer else training  # identity in evaluation, or always on
        for x, y in zip(got, want, strict=True):
            assert (x.select(*self.out_keys()) == y.select(*self.out_keys())).all()
        if self.randomizer:  # TorchRL puts attached transforms in eval(): that alone must not switch them off
            assert any((x.select(*self.out_keys()) != y.select(*self.out_keys())).any()
                       for x, y in zip(training, bare, strict=True))

    def test_replay_buffer_path_raises(self) -> None:
        td = make_env(None).reset()
        rb = ReplayBuffer(storage=LazyTensorStorage(16), transform=self.make_transform(gen(3)), batch_size=2)
        rb.extend(td)
        with pytest.raises(NotImplementedError, match="TransformedEnv"):
            rb.sample()
