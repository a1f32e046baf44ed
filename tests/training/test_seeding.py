"""The run's generators: one table of derivations, distinct streams, a clear error for an unknown name."""

from __future__ import annotations

import pytest
import torch

from dwqpp.training.seeding import DERIVATIONS, derived_seed, generator


def test_the_released_derivations() -> None:
    assert [derived_seed(3, n) for n in ("env", "delay", "roll_drop", "loss", "rollout_noise", "shuffle")] == [
        3, 3 * 7919 + 1, 3 * 7919 + 5, 104, 205, 306]


@pytest.mark.parametrize("seed", [0, 1, 7, 1000])
def test_streams_of_one_run_are_distinct_and_reproducible(seed: int) -> None:
    names = [n for n in DERIVATIONS if n not in ("global", "failure")]   # global: the env's seed; failure: evaluation
    draws = {n: torch.rand(4, generator=generator(seed, n)) for n in names}
    assert len({tuple(d.tolist()) for d in draws.values()}) == len(draws)
    assert torch.equal(torch.rand(4, generator=generator(seed, "loss")), draws["loss"])


def test_unknown_name() -> None:
    with pytest.raises(KeyError, match="no generator named 'nope'"):
        generator(0, "nope")
