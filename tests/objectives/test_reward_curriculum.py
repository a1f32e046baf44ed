from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs.rewards import RewardCfg
from dwqpp.objectives.reward_curriculum import (
    STYLE_TERMS,
    RewardCurriculum,
    RewardCurriculumCfg,
    annealed_weights,
)


def paper() -> RewardCurriculum:
    """The curriculum over the env's default reward weights, as the trainer builds it."""
    return RewardCurriculum(RewardCurriculumCfg(), {n: getattr(RewardCfg(), n) for n in STYLE_TERMS})


def test_default_initial_weights_are_the_paper_table() -> None:
    w = paper().weights()
    assert w == {
        "style_joint_torque": -5e-6,
        "style_joint_vel": -6e-6,
        "style_joint_acc": -7.5e-8,
        "style_action_rate": -1.5e-5,
        "style_smoothness": -1.5e-5,
    }


def test_step_hand_computed() -> None:
    cur = paper()
    w1 = cur.step()
    # w_1 = 0.998 * -5e-6 = -4.99e-6
    assert w1["style_joint_torque"] == pytest.approx(-4.99e-6, rel=1e-12)
    w2 = cur.step()
    # w_2 = 0.998^2 * -1.5e-5 = 0.996004 * -1.5e-5 = -1.494006e-5
    assert w2["style_smoothness"] == pytest.approx(-1.494006e-5, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(i=st.integers(0, 5000), decay=st.floats(0.9, 1.0))
def test_closed_form_agrees_with_the_recursion(i: int, decay: float) -> None:
    w0 = torch.tensor([-5e-6, -1.5e-5], dtype=torch.float64)
    w = w0.clone()
    for _ in range(min(i, 50)):
        w = decay * w  # w_{i+1} = lambda w_i (Eq. 15), first 50 steps
    torch.testing.assert_close(annealed_weights(w0, decay, min(i, 50)), w)
    wi = annealed_weights(w0, decay, i)
    assert bool((wi <= 0).all()) and bool((wi.abs() <= w0.abs()).all())  # sign kept, magnitude shrinks


def test_state_dict_resume_continues_exactly() -> None:
    cur = paper()
    for _ in range(7):
        cur.step()
    resumed = paper()
    resumed.load_state_dict(cur.state_dict())
    assert resumed.iteration.item() == 7 and resumed.weights() == cur.weights()
    assert resumed.step() == cur.step()


def test_cfg_validation() -> None:
    with pytest.raises(ValueError, match="decay"):
        RewardCurriculumCfg(decay=1.5)
    with pytest.raises(ValueError, match="duplicate"):
        RewardCurriculumCfg(terms=("a", "a"))
    with pytest.raises(ValueError, match="no initial weight for term 'style_y'"):
        RewardCurriculum(RewardCurriculumCfg(terms=("style_y",)), {"style_x": -1.0})
    with pytest.raises(ValueError, match="must be finite"):
        RewardCurriculum(RewardCurriculumCfg(terms=("style_x",)), {"style_x": float("nan")})
    custom = RewardCurriculum(RewardCurriculumCfg(decay=0.5, terms=("style_x",)), {"style_x": -1.0})
    assert custom.step() == {"style_x": -0.5}
