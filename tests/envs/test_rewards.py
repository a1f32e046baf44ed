"""Reward helpers: filtered touchdowns (legged_gym) and the air-time reward, hand-computed."""

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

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


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), distance=st.floats(0.0, 0.5))
def test_lookahead_points_move_moving_feet_by_the_distance_along_their_velocity(seed, distance):
    g = torch.Generator().manual_seed(seed)
    xy = torch.rand(3, 4, 2, generator=g) * 10                                        # [N, F, 2]
    vel = torch.randn(3, 4, 2, generator=g)
    vel[0, 0] = 0.0                                                                    # a foot at rest
    vel[1, 1] = torch.tensor([0.03, 0.0])                                             # slower than min_speed
    out = R.lookahead_points(xy, vel, distance, min_speed=0.05)
    moving = vel.norm(dim=-1) > 0.05                                                   # [N, F]
    step = out - xy
    assert torch.allclose(step[~moving], torch.zeros_like(step[~moving]))
    assert torch.allclose(step[moving].norm(dim=-1), torch.full_like(step[moving][:, 0], distance), atol=1e-5)
    if distance > 1e-3:                                                                # along the velocity
        cos = (step[moving] * vel[moving]).sum(-1) / (step[moving].norm(dim=-1) * vel[moving].norm(dim=-1))
        assert torch.allclose(cos, torch.ones_like(cos), atol=1e-5)


def test_foot_clearance_against_the_riser_ahead_hand_computed():
    """A foot 8 cm up at x = 0.95 m swings +x at 1 m/s towards a 10 cm step starting at x = 1.0 m (flat before)."""
    feet = torch.tensor([[[0.95, 0.0, 0.08]]])                                         # [1, 1, 3]
    vel = torch.tensor([[[1.0, 0.0]]])
    ground = lambda xy: torch.where(xy[..., 0] >= 1.0, 0.10, 0.0)                      # noqa: E731  step at 1.0 m
    ahead = R.lookahead_points(feet[..., :2], vel, 0.1)                                # x = 1.05: on the step
    assert torch.allclose(ahead, torch.tensor([[[1.05, 0.0]]]))
    h = R.foot_clearance_height(feet, vel, ground, lookahead=0.1)                      # 0.08 - 0.10 = -0.02
    assert torch.allclose(h, torch.tensor([[-0.02]]))
    assert torch.allclose(R.cost_foot_clearance(h, vel, target=0.12), torch.tensor([0.0196]))   # (0.12 + 0.02)^2
    plain = R.foot_clearance_height(feet, vel, ground)                                 # lookahead 0: DreamWaQ's
    assert torch.allclose(plain, torch.tensor([[0.08]]))
    assert torch.allclose(R.cost_foot_clearance(plain, vel, target=0.12), torch.tensor([0.0016]))  # (0.12 - 0.08)^2
    still = R.foot_clearance_height(feet, torch.zeros_like(vel), ground, lookahead=0.1)  # a foot at rest looks down
    assert torch.allclose(still, torch.tensor([[0.08]]))


def test_reward_cfg_rejects_a_lookahead_out_of_range_by_name():
    with pytest.raises(ValueError, match="foot_clearance_lookahead"):
        R.RewardCfg(foot_clearance_lookahead=-0.1)
    with pytest.raises(ValueError, match="foot_clearance_lookahead"):
        R.RewardCfg(foot_clearance_lookahead=0.6)
    assert "foot_clearance_lookahead" not in R.RewardCfg().term_names               # a setting, not a weight


def test_foot_clearance_speed_cap_hand_computed():
    """Two feet 7 cm up (target 12 cm): one swinging at 2 m/s, one at 0.5 m/s; cap 1 m/s."""
    h = torch.tensor([[0.07, 0.07]])                                                   # [1, 2]
    vel = torch.tensor([[[2.0, 0.0], [0.0, 0.5]]])                                     # [1, 2, 2]
    # (0.05)^2 = 0.0025: uncapped 0.0025 * (2 + 0.5) = 0.00625; capped 0.0025 * (1 + 0.5) = 0.00375
    assert torch.allclose(R.cost_foot_clearance(h, vel, target=0.12), torch.tensor([0.00625]))
    assert torch.allclose(R.cost_foot_clearance(h, vel, target=0.12, speed_cap=1.0), torch.tensor([0.00375]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), cap=st.floats(0.05, 3.0))
def test_foot_clearance_speed_cap_bounds_the_cost_and_ignores_speed_above_it(seed, cap):
    g = torch.Generator().manual_seed(seed)
    h = torch.rand(8, 4, generator=g) * 0.3 - 0.05                                    # [N, 4]
    vel = torch.randn(8, 4, 2, generator=g)                                            # [N, 4, 2]
    plain = R.cost_foot_clearance(h, vel, target=0.12)
    capped = R.cost_foot_clearance(h, vel, target=0.12, speed_cap=cap)
    assert (capped <= plain + 1e-7).all()                                              # never more than DreamWaQ's
    assert (capped <= cap * (0.12 - h).pow(2).sum(-1) + 1e-7).all()                    # bounded by the cap
    above = vel / vel.norm(dim=-1, keepdim=True) * (cap + 0.5)                         # every foot above the cap
    faster = R.cost_foot_clearance(h, above, target=0.12, speed_cap=cap)
    assert torch.allclose(faster, cap * (0.12 - h).pow(2).sum(-1), rtol=1e-5)


def test_reward_cfg_rejects_a_speed_cap_out_of_range_by_name():
    with pytest.raises(ValueError, match="foot_clearance_speed_cap"):
        R.RewardCfg(foot_clearance_speed_cap=-1.0)
    assert "foot_clearance_speed_cap" not in R.RewardCfg().term_names              # a setting, not a weight


def test_feet_air_excess_hand_computed():
    """Limit 0.5 s: a front foot up 2.0 s, a hind one 0.3 s, two in contact; commanded to move or not."""
    air = torch.tensor([[2.0, 0.0, 0.3, 0.0], [2.0, 0.0, 0.3, 0.0]])                 # [2, 4]
    moving = torch.tensor([True, False])
    # robot 0: (2.0 - 0.5) + 0 + 0 (0.3 < 0.5) + 0 = 1.5; robot 1 is not commanded to move
    assert torch.allclose(R.cost_feet_air_excess(air, moving, limit=0.5), torch.tensor([1.5, 0.0]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), limit=st.floats(0.05, 2.0), extra=st.floats(0.0, 1.0))
def test_feet_air_excess_grows_with_the_hold_and_is_zero_below_the_limit(seed, limit, extra):
    g = torch.Generator().manual_seed(seed)
    air = torch.rand(8, 4, generator=g) * 3.0                                          # [N, 4] s
    moving = torch.ones(8, dtype=torch.bool)
    cost = R.cost_feet_air_excess(air, moving, limit)
    assert (cost >= 0).all()
    assert torch.equal(R.cost_feet_air_excess(air.clamp(max=limit), moving, limit), torch.zeros(8))
    longer = R.cost_feet_air_excess(air + extra, moving, limit)                        # every foot held longer
    assert (longer >= cost).all()
    assert (longer <= cost + 4 * extra + 1e-5).all()                                  # 1 per foot per second
    assert torch.equal(R.cost_feet_air_excess(air, ~moving, limit), torch.zeros(8))


def test_reward_cfg_rejects_a_feet_air_limit_out_of_range_by_name():
    with pytest.raises(ValueError, match="feet_air_limit"):
        R.RewardCfg(feet_air_limit=0.0)
    with pytest.raises(ValueError, match="feet_air_excess"):
        R.RewardCfg(feet_air_excess=1.0)                                               # a cost: weight <= 0
    assert "feet_air_limit" not in R.RewardCfg().term_names                         # a setting, not a weight
    assert "feet_air_excess" in R.RewardCfg().term_names


def test_feet_at_riser_and_the_stub_cost_hand_computed():
    """A 15 cm step at x = 1.0 m; foot centres 2.3 cm up (a sphere of that radius on the ground); reach 4 cm."""
    ground = lambda xy: torch.where(xy[..., 0] >= 1.0, 0.15, 0.0)                      # noqa: E731  step at 1.0 m
    feet = torch.tensor([[[0.97, 0.0, 0.023],       # toe at the riser: terrain 4 cm ahead (x = 1.01) is 15 cm up
                          [0.80, 0.0, 0.023],       # mid-tread: flat 4 cm ahead
                          [0.97, 0.0, 0.20],        # touching, centre above the step's top: ahead 0.15 < 0.20
                          [0.97, 0.0, 0.023]]])     # at the riser but in the air (contact False)
    contact = torch.tensor([[True, True, True, False]])
    east = torch.tensor([[1.0, 0.0]])                                                  # heading +x
    at = R.feet_at_riser(feet, contact, east, ground)                                 # RISER_REACH = 0.04
    assert at.tolist() == [[True, False, False, False]]
    assert torch.equal(R.cost_feet_stub(at), torch.tensor([1.0]))
    west = torch.tensor([[-1.0, 0.0]])                                                 # facing away from the step
    assert not R.feet_at_riser(feet, contact, west, ground, reach=0.04).any()
    low = lambda xy: torch.where(xy[..., 0] >= 1.0, 0.02, 0.0)                         # noqa: E731  below the radius
    assert not R.feet_at_riser(feet, contact, east, low, reach=0.04).any()


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), reach=st.floats(0.005, 0.2), slope=st.floats(-0.2, 0.2))
def test_no_foot_on_a_plane_flatter_than_its_radius_over_the_reach_is_at_a_riser(seed, reach, slope):
    """On a plane z = slope * x every grounded foot centre sits 2.3 cm above it: along a heading the plane rises
    slope * reach * cos(yaw) (at most 0.04 m) over the reach, and a foot is at a riser only where that exceeds the
    radius."""
    g = torch.Generator().manual_seed(seed)
    xy = torch.rand(8, 4, 2, generator=g) * 4.0                                        # [N, 4, 2]
    plane = lambda p: slope * p[..., 0]                                                # noqa: E731
    feet = torch.cat([xy, (plane(xy) + 0.023)[..., None]], -1)                         # [N, 4, 3]
    yaw = torch.rand(8, generator=g) * 6.283
    heading = torch.stack((yaw.cos(), yaw.sin()), -1)                                  # [N, 2]
    at = R.feet_at_riser(feet, torch.ones(8, 4, dtype=torch.bool), heading, plane, reach)
    rise = slope * reach * heading[:, 0]                                               # [N] along each heading
    clear = (rise - 0.023).abs() > 1e-5                                                # off the float boundary
    assert torch.equal(at[clear], (rise > 0.023)[:, None].expand(8, 4)[clear])
    assert not R.feet_at_riser(feet, torch.zeros(8, 4, dtype=torch.bool), heading, plane, reach).any()


def test_reward_cfg_rejects_a_stub_reach_out_of_range_by_name():
    for reach in (0.0, 0.21):
        with pytest.raises(ValueError, match="feet_stub_reach"):
            R.RewardCfg(feet_stub_reach=reach)
    with pytest.raises(ValueError, match="feet_stub"):
        R.RewardCfg(feet_stub=1.0)                                                     # a cost: weight <= 0
    assert "feet_stub_reach" not in R.RewardCfg().term_names and "feet_stub" in R.RewardCfg().term_names
