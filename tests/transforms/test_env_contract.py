"""What a transform requires of an env, checked on the first call with messages that name the field to set.

An env that is not the Go1 (other key names, another proprio size, another control period) must fail loudly on the
first reset, not run with channels left undelayed or a memory integrated with the wrong step (docs/keys.md).
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv

from dwqpp.envs import layout
from dwqpp.transforms.delay import DelayCfg, ProprioDelay
from dwqpp.transforms.failures import ExteroFailure
from dwqpp.transforms.memory import ExteroceptiveMemory, MemoryCfg
from dwqpp.transforms.point_noise import PointNoise
from dwqpp.transforms.sensor_bias import SensorBias, SensorBiasCfg
from tests.toy_env import ToyScanEnv


def gen() -> torch.Generator:
    return torch.Generator().manual_seed(0)


def test_in_keys_name_every_key_read() -> None:
    assert set(SensorBias(generator=gen()).in_keys) == {layout.POINTS, layout.POINTS_MASK, layout.SENSOR_POSE}
    assert set(PointNoise(generator=gen()).in_keys) == {layout.POINTS, layout.POINTS_MASK, layout.SCAN_AGE}
    assert set(ExteroceptiveMemory(MemoryCfg(fallback_velocity_key=layout.BASE_LIN_VEL)).in_keys) == {
        layout.POINTS, layout.POINTS_MASK, layout.SCAN_AGE, layout.IMU_QUAT, layout.BASE_LIN_VEL}
    assert {layout.SENSOR_POSE, layout.SCAN_TIME} <= set(ExteroFailure(generator=gen()).in_keys)


def test_a_misnamed_key_fails_with_its_name_and_field() -> None:
    env = TransformedEnv(ToyScanEnv(num_envs=3), SensorBias(SensorBiasCfg(sensor_pose_key="camera_pose"),
                                                            generator=gen()))
    with pytest.raises(KeyError, match=r"SensorBias: no 'camera_pose' \(SensorBiasCfg\.sensor_pose_key\) in the "
                                       r"tensordict, which holds \[.*'sensor_pose'"):
        env.reset()
    env = TransformedEnv(ToyScanEnv(num_envs=3), ExteroceptiveMemory(MemoryCfg(quat_key="orientation")))
    with pytest.raises(KeyError, match=r"ExteroceptiveMemory: no 'orientation' \(MemoryCfg\.quat_key\)"):
        env.reset()


def test_the_memory_refuses_another_control_period() -> None:
    env = TransformedEnv(ToyScanEnv(num_envs=3, control_dt=0.05), ExteroceptiveMemory(MemoryCfg()))
    with pytest.raises(ValueError, match=r"MemoryCfg\.dt is 0\.02 s but the env's control period is 0\.05 s; set "
                                         r"MemoryCfg\(dt=0\.05\)"):
        env.reset()
    ok = TransformedEnv(ToyScanEnv(num_envs=3, control_dt=0.05), ExteroceptiveMemory(MemoryCfg(dt=0.05)))
    assert ok.reset()["memory_points"].shape == (3, 5 * 32, 3)


def test_the_delay_refuses_go1_slices_on_a_smaller_proprio_and_other_substeps() -> None:
    n, s, d = 4, 3, 10                                            # a rover: 10 proprio channels, 3 substeps
    td = TensorDict({layout.PROPRIO_SUBSTEPS: torch.randn(n, s, d)}, batch_size=[n])
    with pytest.raises(ValueError, match=r"newest_slices \[\(33, 45\)\] reach past the observation's D = 10"):
        ProprioDelay(DelayCfg(substeps=3, max_delay=0.01), generator=gen())._reset(td, td.clone())
    with pytest.raises(ValueError, match=r"S = DelayCfg\.substeps = 4, got \(4, 3, 10\)"):
        ProprioDelay(DelayCfg(newest_slices=()), generator=gen())._reset(td, td.clone())
    out = ProprioDelay(DelayCfg(substeps=3, max_delay=0.01, newest_slices=((0, 2),)), generator=gen())._reset(
        td, td.clone())
    assert out[layout.PROPRIO].shape == (n, d)
