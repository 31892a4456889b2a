"""The directory policy: what a run does with a directory that holds another experiment."""

import pytest

from plaid.experiment.grid import build_grid

from .test_grid import STEPS, TINY, tiny


def test_extend_refuses_to_replace_a_chain_with_another_configs(tmp_path):
    from plaid.config import ConfigError
    from plaid.experiment.directory import check_directory
    from plaid.experiment.manifest import write_manifest

    write_manifest(build_grid(tiny(), tmp_path, ["plaid", "tl-only"], [0, 1]))
    other = tiny(distill={"steps": STEPS * 4})
    with pytest.raises(ConfigError, match="already holds plaid seed 0 with another config"):
        check_directory(build_grid(other, tmp_path, ["plaid"], [0, 2]), "extend")
    assert check_directory(build_grid(other, tmp_path, ["plaid"], [2]), "extend") == []
    # TL-Only distils nothing: its chains are the same under both configs
    assert check_directory(build_grid(other, tmp_path, ["tl-only"], [0]), "extend") == []
    with pytest.raises(ConfigError, match=r"over the tasks \['flat', 'incline'\], not \['flat'\]"):
        check_directory(build_grid(tiny(tasks=["flat"]), tmp_path, ["plaid"], [0]), "extend")
    with pytest.raises(ConfigError, match=r"\(distill.steps differs\)"):
        check_directory(build_grid(other, tmp_path, ["plaid"], [0]), "new")


def test_thread_counts_and_when_scores_are_made_leave_it_the_same_experiment(tmp_path):
    from plaid.experiment.directory import check_directory, config_changes
    from plaid.experiment.manifest import write_manifest

    write_manifest(build_grid(tiny(), tmp_path, ["plaid"], [0]))
    same = tiny(train={**TINY["train"], "torch_threads": 2, "physics_threads": 2,
                       "checkpoint_seconds": 5.0},
                evaluation={**TINY["evaluation"], "score_at": "end"})
    assert config_changes(build_grid(same, tmp_path, ["plaid"], [0])) == []
    assert check_directory(build_grid(same, tmp_path, ["plaid"], [0]), "new") == []
    other = tiny(train={**TINY["train"], "num_envs": 8})
    assert config_changes(build_grid(other, tmp_path, ["plaid"], [0])) == ["train.num_envs"]
