"""Part-1 configurations round-trip through JSON; unknown keys refused."""

import pytest

from resilient.method import config_io as config
from resilient.method.detection.config import DetectionConfig
from resilient.method.sensing import ChannelConfig


@pytest.mark.parametrize("cfg", [DetectionConfig(mu0=0.02), ChannelConfig(shadowing_db=2.0)])
def test_roundtrip(cfg, tmp_path):
    config.save_json(cfg, tmp_path / "c.json")
    assert config.load_json(type(cfg), tmp_path / "c.json") == cfg


def test_unknown_key_and_bad_value_named():
    with pytest.raises(ValueError, match="cusum_tau"):
        config.from_dict(DetectionConfig, {"cusum_tau": 3})
    with pytest.raises(ValueError, match="mu0"):
        config.from_dict(DetectionConfig, {"mu0": 1.5})
