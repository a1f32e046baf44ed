"""The reward registry: every weighted term has a function, the sum is Σ w dt f, zero weights are not computed."""

from __future__ import annotations

import math

import pytest
import torch

from dwqpp.envs.reward_terms import REWARD_TERMS, RewardInputs, RewardTerms
from dwqpp.envs.rewards import RewardCfg

ZERO = {n: 0.0 for n in RewardCfg().term_names}


def inputs(n: int = 2) -> RewardInputs:
    z = torch.zeros
    return RewardInputs(
        commands=torch.tensor([[1.0, 0.0, 0.0]] * n), v=z(n, 3), omega=z(n, 3), g=torch.tensor([[0.0, 0.0, -1.0]] * n),
        qd=torch.ones(n, 12), last_qd=z(n, 12), tau=torch.full((n, 12), 2.0), qpos=z(n, 19), feet=z(n, 4, 3),
        foot_vel=z(n, 4, 3), actions=z(n, 12), last_actions=z(n, 12), last_actions2=z(n, 12),
        contact=z(n, 4, dtype=torch.bool), calf=z(n, 4, dtype=torch.bool), thigh=z(n, 4, dtype=torch.bool),
        air_time=z(n, 4),
        air_time_at_touchdown=z(n, 4), first_contact=z(n, 4, dtype=torch.bool),
        terrain_height=lambda xy: torch.zeros(xy.shape[:-1]), dt=0.02, nominal_height=0.3)


def test_every_reward_cfg_term_has_a_function() -> None:
    assert set(RewardCfg().term_names) <= set(REWARD_TERMS)


def test_hand_computed_sum_and_means() -> None:
    # commanded 1 m/s, standing still: lin tracking exp(-4 * 1) ; joint power sum |2| * |1| over 12 joints = 24;
    # body height (0.3 - 0)^2 = 0.09. r = dt (1.0 e^-4 - 2e-5 * 24 - 1.0 * 0.09)
    cfg = RewardCfg(**(ZERO | {"lin_vel_tracking": 1.0, "joint_power": -2e-5, "body_height": -1.0}))
    terms = RewardTerms(cfg, dt=0.02, num_envs=2, device=torch.device("cpu"))
    r = terms(inputs())
    expected = 0.02 * (math.exp(-4.0) - 2e-5 * 24.0 - 0.09)
    assert r.shape == (2,) and r.tolist() == pytest.approx([expected] * 2, rel=1e-6)
    means = terms.pop_means()
    assert means["joint_power"] == pytest.approx(0.02 * -2e-5 * 24.0, rel=1e-6) and means["orientation"] == 0.0
    assert math.isnan(terms.pop_means()["joint_power"])                     # reset after the read


def test_zero_weight_terms_are_not_computed_and_set_weights_rescales() -> None:
    def boom(x, c):
        raise AssertionError("a zero-weight term was computed")

    cfg = RewardCfg(**(ZERO | {"lin_vel_tracking": 1.0}))
    terms = RewardTerms(cfg, 0.02, 2, torch.device("cpu"), terms=REWARD_TERMS | {"style_joint_vel": boom})
    terms(inputs())
    terms.set_weights({"style_joint_vel": 0.0, "style_joint_torque": -1.0})
    assert terms.weights[terms.names.index("style_joint_torque")] == pytest.approx(-0.02)
    # style_joint_torque = -1.0 * dt * ||tau||^2 = -0.02 * 48 on top of the tracking term
    assert terms(inputs()).tolist() == pytest.approx([0.02 * (math.exp(-4.0) - 48.0)] * 2, rel=1e-6)
    with pytest.raises(KeyError, match="unknown reward term 'nope'"):
        terms.set_weights({"nope": 1.0})
    with pytest.raises(ValueError, match="no function in the registry"):
        RewardTerms(cfg, 0.02, 2, torch.device("cpu"), terms={})


def test_the_stub_term_reads_foot_contacts_and_the_heading() -> None:
    """A 15 cm riser along +y at y = 1.0 m, every foot touching the terrain 3 cm before it: the term counts the 4
    toes of a robot heading +y (yaw 90 deg) and none of one heading +x, nor of a robot whose feet are in the air."""
    x = inputs(3)
    x.feet = torch.tensor([0.0, 0.97, 0.023]).expand(3, 4, 3).clone()                  # [N, 4, 3] foot centres
    x.contact = torch.tensor([[True] * 4, [True] * 4, [False] * 4])
    half = math.sqrt(0.5)
    x.qpos[:, 3:7] = torch.tensor([[half, 0.0, 0.0, half], [1.0, 0.0, 0.0, 0.0], [half, 0.0, 0.0, half]])
    x.terrain_height = lambda xy: torch.where(xy[..., 1] >= 1.0, 0.15, 0.0)
    assert torch.allclose(x.heading_xy, torch.tensor([[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]]), atol=1e-6)
    cfg = RewardCfg(**(ZERO | {"feet_stub": -0.5}))
    assert REWARD_TERMS["feet_stub"](x, cfg).tolist() == [4.0, 0.0, 0.0]
    terms = RewardTerms(cfg, 0.02, 3, torch.device("cpu"))
    assert terms(x).tolist() == pytest.approx([-0.5 * 0.02 * 4, 0.0, 0.0])

