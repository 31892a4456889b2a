"""benchmarks/ptd_vs_ppo.py without training: the curve summary on hand-computed rows, the run
configs, the argument checks, the table and the figure."""

import pytest

from plaid.config import ConfigError


@pytest.fixture(scope="module")
def bench(benchmark_script):
    return benchmark_script("ptd_vs_ppo")


def rows(*points):
    """Eval rows from (minutes, success) pairs."""
    return [{"minutes": m, "steps": 100_000 * (i + 1), "success": s, "fall_rate": 1 - s,
             "distance": 80.0 * s, "score": 0.9 * s} for i, (m, s) in enumerate(points)]


def test_walk_then_swings(bench):
    # first success >= 0.9 at 2.5 min; later evaluations 0.3, 1.0, 0.6: worst 0.3, final 0.6
    curve = rows((1.0, 0.0), (1.5, 0.8), (2.5, 0.9), (3.0, 0.3), (3.5, 1.0), (4.0, 0.6))
    assert bench.summarise(curve) == {"minutes_to_walk": 2.5, "worst_after_walk": 0.3,
                                      "final_success": 0.6}


def test_walk_and_keep_walking(bench):
    curve = rows((0.5, 0.1), (1.0, 1.0), (1.5, 0.9), (2.0, 1.0))
    assert bench.summarise(curve) == {"minutes_to_walk": 1.0, "worst_after_walk": 0.9,
                                      "final_success": 1.0}


def test_a_walk_at_the_last_evaluation_has_nothing_after_it(bench):
    curve = rows((1.0, 0.2), (2.0, 0.95))
    assert bench.summarise(curve) == {"minutes_to_walk": 2.0, "worst_after_walk": None,
                                      "final_success": 0.95}


def test_no_walk_and_no_rows(bench):
    assert bench.summarise(rows((1.0, 0.0), (2.0, 0.89), (3.0, 0.5))) == {
        "minutes_to_walk": None, "worst_after_walk": None, "final_success": 0.5}
    assert bench.summarise([]) == {"minutes_to_walk": None, "worst_after_walk": None,
                                   "final_success": None}


def test_csv_strings_read_as_numbers(bench, tmp_path):
    # eval.csv's own layout: more columns than the curve keeps, numbers as text
    path = tmp_path / "eval.csv"
    path.write_text("episodes,success,fall_rate,distance,speed,score,score_std,seconds,steps,"
                    "minutes\n"
                    "10,0.3,0.7,40.1234567,0.4,0.31234567,0.01,100,100352,0.4344\n"
                    "10,0.9,0,91.2,0.9,0.88,0.01,100,200704,0.8831\n"
                    "10,0.7,0.1,85.0,0.85,0.8,0.01,100,300032,1.2853\n")
    curve = bench.read_curve(path)
    assert curve[0] == {"minutes": 0.4344, "steps": 100352, "success": 0.3, "fall_rate": 0.7,
                        "distance": 40.1235, "score": 0.3123}
    assert bench.summarise(curve) == {"minutes_to_walk": 0.8831, "worst_after_walk": 0.7,
                                      "final_success": 0.7}


def test_run_configs_set_learner_and_actions_and_apply_every_override(bench):
    configs = bench.run_configs(list(bench.RUNS), 15.0, 100_000, 10, 3,
                                ["ptd.actor_lr=1e-3", "env.substeps=10"])
    assert list(configs) == ["ptd_residual", "ptd_absolute", "ppo_residual", "ppo_absolute"]
    for key, c in configs.items():
        assert (c.algo, c.env.action_mode) == bench.RUNS[key]
        assert c.task == "flat" and c.seed == 3 and c.minutes == 15.0
        assert c.eval_every == 100_000 and c.eval_episodes == 10 and c.eval_seconds == 100.0
        assert c.ptd.actor_lr == 1e-3 and c.env.substeps == 10
        assert c.env.episode_seconds == 15.0  # the trainer's training episodes kept


def test_run_configs_refuse_what_the_runs_set_and_bad_overrides(bench):
    with pytest.raises(ConfigError, match="--only"):
        bench.run_configs(["ptd_residual"], 1.0, 0, 1, 0, ["env.action_mode=absolute"])
    with pytest.raises(ConfigError, match="--only"):
        bench.run_configs(["ptd_residual"], 1.0, 0, 1, 0, ["algo=ppo"])
    with pytest.raises(ConfigError, match="ptd"):
        bench.run_configs(["ptd_residual"], 1.0, 0, 1, 0, ["ptd.actor_lrr=1e-3"])


def test_arguments(bench, capsys):
    args = bench.parse_args(["--only", "ppo_absolute, ptd_residual", "--minutes", "2"])
    assert list(args.configs) == ["ppo_absolute", "ptd_residual"]
    assert args.eval_episodes == 10 and args.figure == "docs/img/ptd_vs_ppo.png"
    assert bench.parse_args([]).minutes == 15.0
    for bad in (["--only", "ptd"], ["--only", "ppo_residual,ppo_residual"], ["--minutes", "0"],
                ["--set", "ppo.lr=-1"], ["--set", "algo=ptd"]):
        with pytest.raises(SystemExit):
            bench.parse_args(bad)
    assert "error" in capsys.readouterr().err


def test_table_and_figure(bench, tmp_path):
    results = {
        "ptd_residual": {**bench.summarise(rows((1.0, 0.9), (2.0, 0.1))), "steps_per_s": 4682.2,
                         "curve": rows((1.0, 0.9), (2.0, 0.1))},
        "ppo_absolute": {**bench.summarise(rows((1.0, 0.0))), "steps_per_s": 3900.0,
                         "curve": rows((1.0, 0.0))},
    }
    lines = bench.table(results).splitlines()
    assert lines[1].split() == ["ptd_residual", "1.00", "0.10", "0.10", "4682"]
    assert lines[2].split() == ["ppo_absolute", "-", "-", "0.00", "3900"]
    path = bench.draw(results, tmp_path / "curves.png", "title")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
