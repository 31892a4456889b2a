"""Config loading: YAML and dotted overrides into frozen dataclasses, with clear errors."""

import dataclasses

import pytest

from plaid.config import (ConfigError, apply_overrides, differences, dump_yaml, from_dict,
                          load_yaml, parse_yaml, to_dict)
from plaid.envs.config import EnvConfig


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


def test_a_nested_mapping_starts_from_the_fields_default_not_its_class():
    from plaid.train.config import TrainConfig

    # TrainConfig.env is EnvConfig(episode_seconds=15.0, ...), EnvConfig's own default is 100 s
    assert EnvConfig().episode_seconds == 100.0
    cfg = from_dict(TrainConfig, {"env": {"substeps": 12, "reward": {"target_speed": 1.5}}})
    assert cfg.env.episode_seconds == 15.0 and cfg.env.substeps == 12
    assert cfg.env.reward.target_speed == 1.5
    assert cfg.env.reward.weights == TrainConfig().env.reward.weights
    assert cfg.env == TrainConfig(env=EnvConfig(
        episode_seconds=15.0, action_mode="residual", substeps=12,
        reward=dataclasses.replace(EnvConfig().reward, target_speed=1.5))).env
    # and a bad value inside it still names the field
    with pytest.raises(ConfigError, match="env.grid.dx"):
        from_dict(TrainConfig, {"env": {"grid": {"dx": "fine"}}})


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


# --- YAML 1.2 --------------------------------------------------------------------------------

def test_exponent_numbers_are_floats_in_files_and_overrides(tmp_path):
    from plaid.algos.ppo import PPOConfig

    path = tmp_path / "ppo.yaml"
    path.write_text("lr: 1e-4\nclip: 2E-1\n")
    cfg = load_yaml(path, PPOConfig)
    assert cfg.lr == pytest.approx(1e-4) and isinstance(cfg.lr, float)
    assert cfg.clip == pytest.approx(0.2)
    assert apply_overrides(PPOConfig(), ["lr=1e-4"]).lr == pytest.approx(1e-4)
    assert apply_overrides(PPOConfig(), ["lr=3.0e-5"]).lr == pytest.approx(3e-5)


@pytest.mark.parametrize("text", ["a: [1", "a: {b: 1", "a: 1\na: 2", "a:\n\t- 1", "- 1\n b: 2"])
def test_malformed_yaml_is_a_config_error_on_one_line(tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match="not valid YAML") as exc:
        load_yaml(path, EnvConfig)
    assert "\n" not in str(exc.value)


def test_malformed_override_names_it():
    with pytest.raises(ConfigError, match=r"override reward.weights=\[1: not valid YAML") as exc:
        apply_overrides(EnvConfig(), ["reward.weights=[1"])
    assert "\n" not in str(exc.value)


def test_unreadable_or_non_mapping_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read it"):
        load_yaml(tmp_path / "missing.yaml", EnvConfig)
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="expected a mapping of EnvConfig fields, got list"):
        load_yaml(tmp_path / "list.yaml", EnvConfig)
    (tmp_path / "empty.yaml").write_text("")
    assert load_yaml(tmp_path / "empty.yaml", EnvConfig) == EnvConfig()


# --- non-finite numbers ----------------------------------------------------------------------

@pytest.mark.parametrize("override, field", [
    ("episode_seconds=.nan", "episode_seconds"),
    ("episode_seconds=.inf", "episode_seconds"),
    ("reward.target_speed=-.inf", "reward.target_speed"),
    ("episode_seconds=1e400", "episode_seconds"),  # overflows to inf
    ("terrain_params={step_height: [0.1, .nan]}", r"terrain_params.step_height\[1\]"),
])
def test_non_finite_numbers_are_rejected_naming_the_field(override, field):
    with pytest.raises(ConfigError, match=rf"{field}: expected a finite number"):
        apply_overrides(EnvConfig(terrain="steps"), [override])


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", "NaN"])
def test_bare_nan_and_inf_are_not_numbers(text):
    # YAML 1.2 spells them .nan and .inf; nan and inf are strings, and a number field says so
    with pytest.raises(ConfigError, match="episode_seconds: expected a number"):
        apply_overrides(EnvConfig(), [f"episode_seconds={text}"])


def test_non_finite_numbers_from_python_are_rejected_too():
    with pytest.raises(ConfigError, match="episode_seconds: expected a finite number"):
        from_dict(EnvConfig, {"episode_seconds": float("nan")})
    with pytest.raises(ConfigError, match=r"grid.dx: expected a finite number"):
        from_dict(EnvConfig, {"grid": {"dx": float("inf")}})


# --- what is written reads back --------------------------------------------------------------

def test_dump_yaml_reads_back_identically():
    data = {"z": 1, "a": {"lr": 1e-10, "big": 1e20, "s": "1e5", "o": "0o7", "yes": "yes",
                          "empty": "", "none": None, "flag": True, "list": [1, 2.5, "x"]}}
    text = dump_yaml(data)
    assert parse_yaml(text) == data
    assert list(parse_yaml(text)) == ["z", "a"]  # the order kept


def test_configs_written_by_pyyaml_read_back_identically():
    # run directories and experiments written before dump_yaml have PyYAML's safe_dump text
    import yaml

    from plaid.experiment.config import ExperimentConfig, load_experiment, presets
    from plaid.train.runner import TrainConfig

    for cls, config in [(TrainConfig, TrainConfig()), (EnvConfig, EnvConfig())] + [
            (ExperimentConfig, load_experiment(name)) for name in presets()]:
        text = yaml.safe_dump(to_dict(config), sort_keys=False)
        assert from_dict(cls, parse_yaml(text)) == config
        assert from_dict(cls, parse_yaml(dump_yaml(to_dict(config)))) == config


def test_differences_names_dotted_fields():
    a = to_dict(EnvConfig())
    b = to_dict(apply_overrides(EnvConfig(), ["substeps=12", "reward.target_speed=1.2"]))
    assert differences(a, b) == ["reward.target_speed", "substeps"]
    assert differences(a, a) == []


def test_differences_names_a_leaf_mapping_whole():
    import dataclasses

    from plaid.train.runner import TrainConfig

    a = to_dict(EnvConfig(terrain="steps"))
    b = to_dict(EnvConfig(terrain="steps", terrain_params={"step_height": [0.1, 0.2]}))
    assert differences(a, b) == ["terrain_params"]
    c = to_dict(EnvConfig(terrain="steps", terrain_params={"step_height": [0.1, 0.3]}))
    assert differences(b, c) == ["terrain_params"]  # not terrain_params.step_height
    one = to_dict(TrainConfig(task="flat", tasks=("flat", "steps"), algo="distill",
                              experts={"flat": "a", "steps": "b"}))
    other = to_dict(TrainConfig(task="flat", tasks=("flat", "steps"), algo="distill",
                                experts={"flat": "a", "steps": "c"}, seed=3))
    assert differences(one, other) == ["experts", "seed"]
    # sections are still looked into, down to the leaf
    base = TrainConfig(task="incline", env=EnvConfig(terrain="incline", episode_seconds=15.0))
    steeper = dataclasses.replace(base, env=dataclasses.replace(
        base.env, terrain_params={"angle_deg": [1, 2]}))
    assert differences(to_dict(base), to_dict(steeper)) == ["env.terrain_params"]


def test_the_leaf_fields_are_the_free_form_mappings_of_a_training_config():
    import dataclasses
    import typing

    from plaid.config import LEAF_FIELDS, is_leaf
    from plaid.train.runner import TrainConfig

    def mappings(cls) -> set[str]:
        found = set()
        for f in dataclasses.fields(cls):
            hint = typing.get_type_hints(cls)[f.name]
            if dataclasses.is_dataclass(hint):
                found |= mappings(hint)
            elif hint is dict or typing.get_origin(hint) is dict:
                found.add(f.name)
            elif any(dataclasses.is_dataclass(a) for a in typing.get_args(hint)):
                found.add(f.name)  # an optional section: None or set whole
        return found

    assert mappings(TrainConfig) == LEAF_FIELDS == {"experts", "task_weights", "terrain_params",
                                                 "terrains", "reward_weights"}
    assert is_leaf("terrain_params", {"a": 1}) and is_leaf("experts", {})
    assert is_leaf("terrains", {"incline": {"ramp_length": [6, 10]}})
    assert is_leaf("env.training.reward_weights", {"pose": 0.25})
    assert not is_leaf("env.training", {})
    assert is_leaf("ppo", 3) and not is_leaf("ppo", {"lr": 1e-4})


def test_training_weights_are_set_whole_over_the_defaults():
    from plaid.task.reward import RewardWeights
    from plaid.train.runner import TrainConfig

    config = apply_overrides(TrainConfig(),
                             ['env.training.reward_weights={"velocity": 0.3, "pose": 0.35}'])
    assert config.env.training.reward_weights == RewardWeights(velocity=0.3, pose=0.35)
    assert config.env.reward.weights == RewardWeights()
    back = from_dict(TrainConfig, parse_yaml(dump_yaml(to_dict(config))))
    assert back == config
    assert to_dict(TrainConfig())["env"]["training"]["reward_weights"] is None
    with pytest.raises(ConfigError, match=r"env\.training\.reward_weights.*sum to 1"):
        apply_overrides(TrainConfig(), ['env.training.reward_weights={"velocity": 0.3}'])
