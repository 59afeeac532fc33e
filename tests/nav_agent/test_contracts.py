"""The contracts as code (nav_agent/contracts.py): one SensorSpec and one set of action ids
shared by the simulator, the agent and the harness."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from nav_agent import contracts, sim
from nav_agent.agent import HROAgent
from nav_agent.config import ConfigError
from nav_agent.sim.config import SimConfig


def test_sensor_spec_defaults_validation_and_conversion():
    spec = contracts.SensorSpec(160, 120)
    assert (spec.hfov_deg, spec.camera_height_m, spec.max_depth_m) == (79.0, 0.88, 5.0)
    assert spec.focal_px == pytest.approx(80.0 / 0.8243, rel=1e-3)  # 80 / tan(39.5 deg)
    with pytest.raises(ConfigError, match="positive"):
        contracts.SensorSpec(0, 120)
    with pytest.raises(ConfigError, match=r"hfov_deg must be in \(0, 180\)"):
        contracts.SensorSpec(160, 120, hfov_deg=180.0)
    other = SimpleNamespace(width=64, height=48, hfov_deg=90.0, extra="ignored")
    assert contracts.SensorSpec.from_fields(other) == contracts.SensorSpec(64, 48, 90.0)
    assert contracts.SensorSpec.from_fields({"width": 64, "height": 48}).hfov_deg == 79.0
    with pytest.raises(ConfigError, match=r"sensor_spec\.height is missing"):
        contracts.SensorSpec.from_fields({"width": 64})


def test_the_simulator_uses_the_contract_types():
    assert sim.SensorSpec is contracts.SensorSpec
    assert SimConfig(width=32, height=24).sensor_spec == contracts.SensorSpec(32, 24)
    assert sim.ACTION_NAMES is contracts.ACTION_NAMES
    ids = [contracts.STOP, contracts.MOVE_FORWARD, contracts.TURN_LEFT, contracts.TURN_RIGHT]
    ids += [contracts.LOOK_UP, contracts.LOOK_DOWN]
    assert [contracts.ACTION_NAMES[i] for i in ids] == [
        "stop", "move_forward", "turn_left", "turn_right", "look_up", "look_down",
    ]  # fmt: skip


def test_the_agent_takes_a_sensor_spec_only():
    with pytest.raises(ConfigError, match=r"SensorSpec\.from_fields"):
        HROAgent(None, None, {"width": 80, "height": 60})  # type: ignore[arg-type]
    agent = HROAgent(None, None, contracts.SensorSpec.from_fields({"width": 80, "height": 60}))
    assert agent.sensor_spec.width == 80
