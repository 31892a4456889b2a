"""Config loading: YAML and dotted overrides into frozen dataclasses, with clear errors."""

import pytest

from plaid.config import ConfigError, apply_overrides, from_dict, load_yaml, to_dict
from plaid.envs.vector import EnvConfig


def test_round_trip_and_nested_values(tmp_path):
    path = tmp_path / "env.yaml"
    path.write_text(
        "terrain: steps\n"
        "terrain_params: {step_height: [0.1, 0.2]}\n"
        "substeps: 12\n"
        "grid: {dx: 0.02}\n"
        "reward:\n  target_speed: 1.5\n"
        "  weights: {pose: 0.5, joint_velocity: 0.0}\n"
    )
    cfg = load_yaml(path, EnvConfig)
    assert cfg.terrain == "steps" and cfg.substeps == 12 and cfg.grid.dx == 0.02
    assert cfg.reward.target_speed == 1.5 and cfg.reward.weights.pose == 0.5
    assert cfg.terrain_params == {"step_height": [0.1, 0.2]}
    assert from_dict(EnvConfig, to_dict(cfg)) == cfg


def test_overrides():
    cfg = apply_overrides(EnvConfig(), ["terrain=gaps", "reward.scales.pose=3", "grid.length=50"])
    assert cfg.terrain == "gaps" and cfg.reward.scales.pose == 3.0 and cfg.grid.length == 50.0
    with pytest.raises(ConfigError, match="field.path=value"):
        apply_overrides(EnvConfig(), ["terrain"])
    with pytest.raises(ConfigError, match="'terrain' is not a section"):
        apply_overrides(EnvConfig(), ["terrain.x=1"])


@pytest.mark.parametrize(
    "data, match",
    [
        ({"terain": "flat"}, r"unknown field 'terain' \(did you mean 'terrain'\?\)"),
        ({"reward": {"weights": {"poze": 0.5}}}, r"'reward.weights.poze'"),
        ({"substeps": "many"}, r"substeps: expected an integer"),
        ({"substeps": 2.5}, r"substeps: expected an integer"),
        ({"random_start_phase": "yes"}, r"random_start_phase: expected true or false"),
        ({"grid": 3}, r"grid: expected a mapping"),
        ({"reward": {"weights": {"pose": 0.9}}}, r"reward.weights: .*sum to 1"),
        ({"terrain": "lava"}, r"unknown terrain 'lava'"),
    ],
)
def test_bad_values_name_the_field(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(EnvConfig, data)
