"""Reward helpers: filtered touchdowns (legged_gym) and the air-time reward, hand-computed."""

import torch

from dwqpp.envs import rewards as R

DT = 0.02


def _run(contacts: list[list[bool]]) -> list[tuple[list[bool], list[float]]]:
    """Feeds one foot's contact sequence through foot_touchdowns; returns (first_contact, air time) per step."""
    air = torch.zeros(1, 1)
    last = torch.zeros(1, 1, dtype=torch.bool)
    out = []
    for c in contacts:
        c = torch.tensor([c])
        first, at, air = R.foot_touchdowns(c, last, air, DT)
        last = c
        out.append((first[0].tolist(), at[0].tolist()))
    return out


def test_a_one_step_contact_dropout_is_not_a_touchdown():
    seq = [[True], [False], [True], [True]]
    assert not any(f[0] for f, _ in _run(seq))


def test_a_real_swing_gives_one_touchdown_with_its_air_time():
    seq = [[True]] + [[False]] * 10 + [[True], [True]]
    res = _run(seq)
    firsts = [i for i, (f, _) in enumerate(res) if f[0]]
    assert firsts == [11]
    # the foot is filtered as in contact for one step after lift-off, so air time counts from step 2 to step 11
    assert abs(res[11][1][0] - 10 * DT) < 1e-6


def test_feet_air_time_reward_hand_computed():
    air = torch.tensor([[0.6, 0.2, 0.0, 0.0]])
    first = torch.tensor([[True, True, False, False]])
    r = R.reward_feet_air_time(air, first, torch.tensor([True]), target=0.5)
    assert torch.allclose(r, torch.tensor([(0.6 - 0.5) + (0.2 - 0.5)]))
    assert R.reward_feet_air_time(air, first, torch.tensor([False])).item() == 0.0
