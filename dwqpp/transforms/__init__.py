"""DreamWaQ++ observation pipeline as TorchRL transforms, one mechanism per module.

Training order: ``SensorBias -> PointNoise -> ExteroceptiveMemory`` on the scan, ``ProprioDelay -> ProprioNoise ->
RollDrop -> ProprioHistory`` on o^p; ``ExteroFailure`` (evaluation) goes first. Each module also exposes its
pure-torch core. :func:`set_evaluation` switches the randomisers off for evaluation rollouts.
"""

from dwqpp.transforms.base import ObsTransform, set_evaluation
from dwqpp.transforms.delay import DelayCfg, ProprioDelay
from dwqpp.transforms.failures import ExteroFailure, FailureCfg
from dwqpp.transforms.history import HistoryCfg, ProprioHistory
from dwqpp.transforms.memory import ExteroceptiveMemory, MemoryCfg
from dwqpp.transforms.point_noise import PointNoise, PointNoiseCfg
from dwqpp.transforms.proprio_noise import ProprioNoise, ProprioNoiseCfg
from dwqpp.transforms.roll_drop import RollDrop, RollDropCfg
from dwqpp.transforms.sensor_bias import SensorBias, SensorBiasCfg

__all__ = [
    "DelayCfg", "ExteroFailure", "ExteroceptiveMemory", "FailureCfg", "HistoryCfg", "MemoryCfg", "ObsTransform",
    "PointNoise", "PointNoiseCfg", "ProprioDelay", "ProprioHistory", "ProprioNoise", "ProprioNoiseCfg", "RollDrop",
    "RollDropCfg", "SensorBias", "SensorBiasCfg", "set_evaluation",
]
