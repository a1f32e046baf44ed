"""Tests of dwqpp.transforms.delay (proprioceptive latency U[0, 15] ms at 200 Hz)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.delay import DelayCfg, ProprioDelay, delay_select, sample_delay_steps
from tests.contract import TransformContract, make_env


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 6), s=st.integers(1, 5), d_dim=st.integers(2, 7), seed=st.integers(0, 2**16))
def test_select_picks_substep_s_minus_1_minus_d(n: int, s: int, d_dim: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    sub = torch.randn(n, s, d_dim, generator=g)
    d = torch.randint(0, s, (n,), generator=g)
    newest = torch.zeros(d_dim, dtype=torch.bool)
    newest[0] = True
    out = delay_select(sub, d, newest)
    for i in range(n):  # naive loop
        assert torch.equal(out[i, 1:], sub[i, s - 1 - d[i], 1:]) and out[i, 0] == sub[i, -1, 0]


def test_delay_distribution_rounds_to_the_nearest_substep() -> None:
    d = sample_delay_steps(60000, 0.0, 0.015, 0.005, generator=torch.Generator().manual_seed(0),
                           device=torch.device("cpu"))
    freq = torch.bincount(d, minlength=4).double() / d.numel()
    # tau ~ U[0, 15] ms, d = round(tau / 5 ms): d = 0 on [0, 2.5), 1 on [2.5, 7.5), 2 on [7.5, 12.5), 3 on [12.5, 15]
    torch.testing.assert_close(freq, torch.tensor([1 / 6, 1 / 3, 1 / 3, 1 / 6], dtype=torch.float64), atol=0.01, rtol=0)
    assert abs(d.double().mean().item() * 5.0 - 7.5) < 0.1       # mean delay 7.5 ms kept [ms]
    zero = sample_delay_steps(10, 0.0, 0.0, 0.005, generator=torch.Generator(), device=torch.device("cpu"))
    assert not zero.any()


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="max_delay"):
        DelayCfg(max_delay=0.02)                                    # 4 substeps of 5 ms reach 15 ms only
    with pytest.raises(ValueError, match="physics_dt"):
        DelayCfg(physics_dt=0.0)


def test_wrapper_writes_the_delayed_substep_and_keeps_command_and_action() -> None:
    t = ProprioDelay(generator=torch.Generator().manual_seed(2))
    env = make_env(t, max_steps=10**6)
    td = env.reset()
    for _ in range(3):
        td = env.step(td.set("action", env.action_spec.rand()))
        nxt, sub, d = td.get("next"), td.get(("next", layout.PROPRIO_SUBSTEPS)), t.d
        want = sub[torch.arange(6), 3 - d]
        o = nxt.get(layout.PROPRIO)
        delayed = torch.ones(45, dtype=torch.bool)
        delayed[layout.COMMAND], delayed[layout.LAST_ACTION] = False, False
        assert torch.equal(o[:, delayed], want[:, delayed])
        assert torch.equal(o[:, ~delayed], sub[:, -1, ~delayed])
        td = nxt.exclude("reward", "done", "terminated", "truncated")
    assert d.min() >= 0 and d.max() <= 3


def test_per_step_jitter_resamples() -> None:
    t = ProprioDelay(DelayCfg(per_step=True), generator=torch.Generator().manual_seed(2))
    env = make_env(t, num_envs=6, max_steps=10**6)
    td = env.reset()
    seen = []
    for _ in range(6):
        td = env.step(td.set("action", env.action_spec.rand())).get("next").exclude("reward", "done")
        seen.append(t.d.clone())
    assert len({tuple(x.tolist()) for x in seen}) > 1


class TestDelayContract(TransformContract):
    def make_transform(self, generator: torch.Generator) -> ProprioDelay:
        return ProprioDelay(generator=generator)
