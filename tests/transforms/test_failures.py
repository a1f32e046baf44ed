"""Tests of dwqpp.transforms.failures (exteroception failure modes for evaluation)."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import Compose

from dwqpp.envs import layout
from dwqpp.transforms.failures import MODES, ExteroFailure, FailureCfg, white_noise_points
from dwqpp.transforms.memory import ExteroceptiveMemory
from tests.contract import TransformContract, make_env, run

ONSET = 3


def rollout(mode: str, steps: int = 9, **kw: object) -> tuple[list, list]:
    """(failing run, bare run) with the same env seed and actions."""
    t = ExteroFailure(FailureCfg(mode=mode, onset=ONSET, **kw), generator=torch.Generator().manual_seed(4))
    return run(make_env(t, max_steps=10**6), steps), run(make_env(None, max_steps=10**6), steps)


@pytest.mark.parametrize("mode", MODES)
def test_nothing_changes_before_the_onset(mode: str) -> None:
    got, bare = rollout(mode)
    for a, b in zip(got[: ONSET - 1], bare[: ONSET - 1], strict=False):  # step i has steps = i + 1 < ONSET
        assert (a.select(layout.POINTS, layout.POINTS_MASK, layout.SCAN_AGE)
                == b.select(layout.POINTS, layout.POINTS_MASK, layout.SCAN_AGE)).all()


def test_white_noise_fills_every_ray_inside_the_box() -> None:
    got, _ = rollout("white_noise")
    cfg = FailureCfg()
    for td in got[ONSET:]:
        pts = td.get(layout.POINTS)
        assert td.get(layout.POINTS_MASK).all()
        assert (pts >= torch.tensor(cfg.box_low)).all() and (pts <= torch.tensor(cfg.box_high)).all()
    assert not torch.equal(got[-1].get(layout.POINTS), got[-2].get(layout.POINTS))  # white in time too
    assert white_noise_points(2, 5, torch.zeros(3), torch.ones(3), generator=torch.Generator()).shape == (2, 5, 3)


def test_missing_masks_everything() -> None:
    got, _ = rollout("missing")
    for td in got[ONSET:]:
        assert not td.get(layout.POINTS_MASK).any() and not td.get(layout.POINTS).any()


def test_frozen_stream_keeps_points_and_ages_and_the_memory_never_reanchors() -> None:
    fail = ExteroFailure(FailureCfg(mode="frozen", onset=ONSET), generator=torch.Generator().manual_seed(4))
    got = run(make_env(Compose(fail, ExteroceptiveMemory()), max_steps=10**6), 12)
    frozen = got[ONSET - 1]                                                 # the step where steps == onset
    for i, td in enumerate(got[ONSET - 1:]):
        assert torch.equal(td.get(layout.POINTS), frozen.get(layout.POINTS))
        assert torch.equal(td.get(layout.SCAN_AGE), frozen.get(layout.SCAN_AGE) + i)
        assert torch.equal(td.get(layout.SCAN_TIME), frozen.get(layout.SCAN_TIME))
    age0 = torch.stack([td.get("memory_age")[:, 0] for td in got[ONSET:]])   # slot 0 age, [T, N]
    assert (age0.diff(dim=0) == 1).all()                                    # no new scan enters the memory


def test_calibration_error_is_large_and_rigid() -> None:
    got, bare = rollout("calibration")
    a, b = got[-1], bare[-1]
    m = b.get(layout.POINTS_MASK)
    moved = (a.get(layout.POINTS) - b.get(layout.POINTS)).norm(dim=-1)[m]
    assert moved.mean() > 0.1
    for i in range(m.shape[0]):
        pa, pb = a.get(layout.POINTS)[i][m[i]], b.get(layout.POINTS)[i][m[i]]
        dist = lambda x: (x[:, None] - x[None]).norm(dim=-1)  # noqa: E731 (cdist is imprecise near 0)
        torch.testing.assert_close(dist(pa), dist(pb), atol=1e-5, rtol=1e-5)


def test_probability_sets_the_share_of_failing_robots() -> None:
    t = ExteroFailure(FailureCfg(mode="missing", probability=0.3), generator=torch.Generator().manual_seed(0))
    make_env(t, num_envs=1000).reset()
    assert abs(t.failing.double().mean().item() - 0.3) < 0.05


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="mode"):
        FailureCfg(mode="broken")
    with pytest.raises(ValueError, match="probability"):
        FailureCfg(probability=1.5)


class TestFailureContract(TransformContract):
    randomizer = False  # an evaluation tool: active in evaluation too

    def make_transform(self, generator: torch.Generator) -> ExteroFailure:
        return ExteroFailure(FailureCfg(mode="frozen", onset=2, probability=0.5), generator=generator)
