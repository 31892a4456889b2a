"""Curricula as chains of stages, their training configs and their keys."""

from pathlib import Path

import pytest

from plaid.config import ConfigError, from_dict, to_dict
from plaid.experiment.config import (METHODS, ExperimentConfig, load_experiment, parse_seeds,
                                     presets)
from plaid.experiment.plan import chain_jobs, check_stage_names, plan, stage_config
from plaid.task.reward import RewardConfig, RewardWeights

FIVE = ExperimentConfig()


def names(method, config=FIVE):
    return [s.name for s in plan(method, config)]


def test_plaid_alternates_transfer_and_distillation():
    assert names("plaid") == ["rl_flat", "tl_incline", "distill_incline", "tl_steps",
                              "distill_steps", "tl_slopes", "distill_slopes", "tl_gaps",
                              "distill_gaps"]
    chain = {s.name: s for s in plan("plaid", FIVE)}
    assert chain["tl_incline"].init == "rl_flat"
    assert chain["distill_incline"].init == "tl_incline"  # the student starts from the newest
    assert dict(chain["distill_incline"].experts) == {"flat": "rl_flat", "incline": "tl_incline"}
    # old tasks from the previous distilled policy, the new one from its expert: two policies
    assert dict(chain["distill_steps"].experts) == {
        "flat": "distill_incline", "incline": "distill_incline", "steps": "tl_steps"}
    assert chain["tl_steps"].init == "distill_incline"
    assert chain["distill_gaps"].tasks == FIVE.tasks
    # blind for flat and incline, sighted (by injection) from the first distillation on
    assert [chain[n].sighted for n in ("rl_flat", "tl_incline", "distill_incline", "tl_steps")] \
        == [False, False, True, True]


def test_the_baselines_chains():
    assert names("multitasker") == ["rl_flat", "multi_incline", "multi_steps", "multi_slopes",
                                    "multi_gaps"]
    multi = plan("multitasker", FIVE)
    assert multi[2].tasks == ("flat", "incline", "steps") and multi[2].init == "multi_incline"
    assert [s.sighted for s in multi] == [False, False, True, True, True]
    assert names("parallel") == ["rl_flat", "rl_incline", "rl_steps", "rl_slopes", "rl_gaps",
                                 "distill_all"]
    parallel = plan("parallel", FIVE)
    assert all(s.init is None for s in parallel[:5])
    assert dict(parallel[-1].experts) == {t: f"rl_{t}" for t in FIVE.tasks}
    assert names("tl-only") == ["rl_flat", "tl_incline", "tl_steps", "tl_slopes", "tl_gaps"]
    assert plan("tl-only", FIVE)[2].init == "tl_incline"
    assert names("tl-only-distill") == names("tl-only") + ["distill_all"]
    assert dict(plan("tl-only-distill", FIVE)[-1].experts) == {
        "flat": "rl_flat", "incline": "tl_incline", "steps": "tl_steps", "slopes": "tl_slopes",
        "gaps": "tl_gaps"}


def test_one_task_is_one_stage_for_every_method():
    one = ExperimentConfig(tasks=("flat",))
    assert {m: names(m, one) for m in METHODS} == {m: ["rl_flat"] for m in METHODS}


def test_stage_configs_set_task_learner_budget_and_network():
    chain = {s.name: s for s in plan("plaid", FIVE)}
    tl = stage_config(chain["tl_steps"], 3, FIVE, init="a/best.pt")
    assert (tl.task, tl.tasks, tl.algo, tl.seed, tl.total_steps, tl.init, tl.net.kind) == (
        "steps", (), "ppo", 3, FIVE.transfer.steps, "a/best.pt", "sighted")
    d = stage_config(chain["distill_incline"], 0, FIVE, init="x",
                     experts={"flat": "f", "incline": "i"})
    assert (d.algo, d.tasks, d.total_steps, d.experts) == (
        "distill", ("flat", "incline"), FIVE.distill.steps, {"flat": "f", "incline": "i"})
    first = stage_config(chain["rl_flat"], 0, FIVE)
    assert first.total_steps == FIVE.first.steps and first.net.kind == "blind"


def test_per_stage_overrides_apply_to_their_stage_only():
    cfg = from_dict(ExperimentConfig, {"stages": {"tl_gaps": {"total_steps": 123,
                                                              "ppo": {"lr": 1e-4}}}})
    chain = {s.name: s for s in plan("plaid", cfg)}
    gaps = stage_config(chain["tl_gaps"], 0, cfg)
    assert gaps.total_steps == 123 and gaps.ppo.lr == 1e-4
    assert stage_config(chain["tl_steps"], 0, cfg).total_steps == cfg.transfer.steps
    with pytest.raises(ConfigError, match="stages.tl_gaps.*ppo.nope"):
        bad = from_dict(ExperimentConfig, {"stages": {"tl_gaps": {"ppo": {"nope": 1}}}})
        stage_config(plan("plaid", bad)[-2], 0, bad)
    # a dotted override of a mapping field sets it whole, the weights it does not name at
    # their defaults; the stage trains on them and is scored on the paper's
    fast = from_dict(ExperimentConfig, {"stages": {"tl_incline": {
        "env.training.reward_weights": {"velocity": 0.4, "pose": 0.25}}}})
    chain = {s.name: s for s in plan("plaid", fast)}
    incline = stage_config(chain["tl_incline"], 0, fast).env
    assert incline.training.reward_weights == RewardWeights(velocity=0.4, pose=0.25)
    assert incline.for_evaluation().reward == RewardConfig()
    assert incline.for_evaluation().training.reward_weights is None
    assert stage_config(chain["tl_steps"], 0, fast).env.training.reward_weights is None
    typo = from_dict(ExperimentConfig, {"stages": {"tl_gapz": {"total_steps": 5}}})
    with pytest.raises(ConfigError, match="no stage named 'tl_gapz'"):
        check_stage_names(typo, ["plaid"])


def test_identical_stages_share_a_directory_and_different_ones_do_not(tmp_path):
    plaid = {j.stage.name: j for j in chain_jobs("plaid", 0, FIVE, tmp_path)}
    tl_only = {j.stage.name: j for j in chain_jobs("tl-only", 0, FIVE, tmp_path)}
    multi = {j.stage.name: j for j in chain_jobs("multitasker", 0, FIVE, tmp_path)}
    assert plaid["rl_flat"].dir == tl_only["rl_flat"].dir == multi["rl_flat"].dir
    assert plaid["tl_incline"].dir == tl_only["tl_incline"].dir
    assert plaid["tl_steps"].dir != tl_only["tl_steps"].dir  # starts from another policy
    other_seed = {j.stage.name: j for j in chain_jobs("plaid", 1, FIVE, tmp_path)}
    assert other_seed["rl_flat"].dir != plaid["rl_flat"].dir
    # the key is independent of where the experiment lives and of thread counts
    moved = {j.stage.name: j for j in chain_jobs("plaid", 0, FIVE, tmp_path / "elsewhere")}
    assert [j.key for j in moved.values()] == [j.key for j in plaid.values()]
    threads = from_dict(ExperimentConfig, {"train": {"torch_threads": 1, "physics_threads": 1}})
    assert [j.key for j in chain_jobs("plaid", 0, threads, tmp_path)] == \
        [j.key for j in plaid.values()]
    assert set(plaid["distill_steps"].depends) == {plaid["tl_steps"].dir,
                                                   plaid["distill_incline"].dir}
    assert plaid["distill_steps"].config.experts["steps"] == str(
        plaid["tl_steps"].dir / "checkpoints" / "best.pt")


def test_intermediate_stages_are_scored_on_every_task_what_they_learned_or_new(tmp_path):
    every = {j.stage.name: j for j in chain_jobs("plaid", 0, FIVE, tmp_path)}
    assert all(j.eval_tasks == FIVE.eval_tasks for j in every.values())
    learned = from_dict(ExperimentConfig, {"evaluation": {"intermediate": "learned"}})
    jobs = {j.stage.name: j for j in chain_jobs("plaid", 0, learned, tmp_path)}
    assert jobs["rl_flat"].eval_tasks == ("flat",)
    assert jobs["tl_incline"].eval_tasks == ("incline",)  # an expert: its own task
    assert jobs["distill_steps"].eval_tasks == ("flat", "incline", "steps")  # every task so far
    final = jobs["distill_gaps"]
    assert final.final and final.eval_tasks == FIVE.eval_tasks  # mixed too
    # TL-Only's last stage is final there: every task; what is scored is not in the key
    tl_only = {j.stage.name: j for j in chain_jobs("tl-only", 0, learned, tmp_path)}
    assert tl_only["tl_gaps"].final and tl_only["tl_gaps"].eval_tasks == FIVE.eval_tasks
    assert [j.key for j in jobs.values()] == [j.key for j in every.values()]
    experts = from_dict(ExperimentConfig, {"evaluation": {"intermediate": "experts"}})
    jobs = {j.stage.name: j for j in chain_jobs("plaid", 0, experts, tmp_path)}
    assert jobs["rl_flat"].eval_tasks == ("flat",) and jobs["tl_steps"].eval_tasks == ("steps",)
    assert jobs["distill_steps"].eval_tasks == ()  # forgetting needs no distillation between
    assert jobs["distill_gaps"].eval_tasks == FIVE.eval_tasks
    assert [j.key for j in jobs.values()] == [j.key for j in every.values()]


@pytest.mark.parametrize("data, match", [
    ({"tasks": ["flat", "lava"]}, "lava"),
    ({"evaluation": {"intermediate": "some"}}, "intermediate must be one of all, learned, experts"),
    ({"tasks": ["flat", "mixed"]}, "zero-shot"),
    ({"tasks": ["flat", "flat"]}, "repeat"),
    ({"tasks": []}, "at least one task"),
    ({"methods": ["plaid", "dagger"]}, "unknown method 'dagger'"),
    ({"first": {"steps": 0}}, "steps must be an integer >= 1"),
    ({"transfer": {"stepz": 10}}, "did you mean 'steps'"),
    ({"evaluation": {"checkpoint": "last"}}, "best' or 'latest"),
    ({"distill": {"steps": "many"}}, "distill.steps: expected an integer"),
    ({"workers": 0}, "workers must be"),
    ({"train": {"algo": "sarsa"}}, "algo 'sarsa'"),
])
def test_bad_experiment_configs_name_the_field(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(ExperimentConfig, data)


def test_seeds_parse_ranges_and_lists():
    assert parse_seeds("0-4") == (0, 1, 2, 3, 4)
    assert parse_seeds("0,2, 5") == (0, 2, 5)
    assert parse_seeds("1-2,7") == (1, 2, 7)
    for bad in ("a", "3-1", "1,1", "", "0-", "-1", "2,-3"):
        with pytest.raises(ValueError, match="--seeds"):
            parse_seeds(bad)
    with pytest.raises(ValueError, match="the range 3-1 runs backwards; write 1-3"):
        parse_seeds("0,3-1")
    with pytest.raises(ValueError, match="a seed must be an integer in \\[0, \\d+\\], got -1"):
        parse_seeds("-1")


@pytest.mark.parametrize("field, value, match", [
    ("seeds", [0, -1], "seeds: a seed must be an integer in \\[0, \\d+\\], got -1"),
    ("evaluation", {"seed": -5}, "seed: a seed must be an integer in \\[0, \\d+\\], got -5"),
    ("train", {"seed": -2}, "seed: a seed must be an integer in \\[0, \\d+\\], got -2"),
    ("train", {"eval_seed": -1}, "eval_seed: a seed must be an integer in \\[0, \\d+\\], got -1"),
])
def test_negative_seeds_are_refused_before_any_work(field, value, match):
    with pytest.raises(ValueError, match=match):
        from_dict(ExperimentConfig, {"tasks": ["flat"], field: value})


def test_presets_load_and_an_unknown_one_lists_them():
    assert {"plaid", "quick", "compare"} <= set(presets())
    configs = {name: load_experiment(name) for name in presets()}
    for name in ("plaid", "quick"):  # the whole curriculum
        assert configs[name].tasks == ("flat", "incline", "steps", "slopes", "gaps")
    assert configs["compare"].methods == METHODS
    with pytest.raises(ConfigError, match="not a preset.*plaid"):
        load_experiment("plaidd")


def test_the_main_jobs_last_distillation_gives_gaps_twice_the_envs_and_mixed_its_own():
    """The plaid preset's distill_gaps weights gaps 2 against 1 for each other task and for
    mixed (routed: incline and gaps pieces, each state labelled by the expert of its piece):
    2/7 of 64 envs is 18.3, so 19 on gaps (the round-robin's last env) and 9 on each of the
    five others; the distillations before it share their envs equally."""
    config = load_experiment("plaid")
    chain = {s.name: s for s in plan("plaid", config)}

    def envs(name):
        tasks = chain[name].tasks
        return stage_config(chain[name], 0, config, experts={t: "x" for t in tasks})

    last = envs("distill_gaps")
    assert last.routed_tasks == ("mixed",)
    assert last.env.terrain_config("mixed").terrains == ("incline", "gaps")
    # the incline envs keep the training inclines that end
    assert last.env.terrain_config("incline").ramp_length == (6, 10)
    split = last.env_tasks()
    assert len(split) == 64 and split.count("gaps") == 19
    assert all(split.count(t) == 9 for t in ("flat", "incline", "steps", "slopes", "mixed"))
    before = envs("distill_slopes").env_tasks()
    assert sorted(before.count(t) for t in ("flat", "incline", "steps", "slopes")) == [16] * 4
    assert envs("distill_slopes").routed_tasks == ()


MAIN_JOB_KEYS = {"rl_flat": "24573d10fb", "tl_incline": "3aefb9e1e8",
                 "distill_incline": "c07b421add", "tl_steps": "37482fe41d",
                 "distill_steps": "a4a2e6257f", "tl_slopes": "f234a631f8",
                 "distill_slopes": "d5d965de33", "tl_gaps": "8e721b9ee7",
                 "distill_gaps": "d60ae95461"}


@pytest.mark.parametrize("native", [False, True])
def test_the_main_jobs_keys_are_fixed(native, monkeypatch, tmp_path):
    # `make run` computes the main job (docs/RESULTS.md), under the effective-config keys of
    # plaid 0.2 (CHANGELOG.md), in float32 on every CPU: the same keys where bfloat16 is
    # native. A change to what the preset computes must change this test, and the docs must
    # say what it measured
    from plaid.algos import base

    monkeypatch.setattr(base, "native_bfloat16", lambda: native)
    keys = {j.stage.name: j.key for j in chain_jobs("plaid", 0, load_experiment("plaid"),
                                                     tmp_path)}
    assert keys == MAIN_JOB_KEYS


RUN_6 = Path(__file__).with_name("run6.yaml")


def test_a_ground_of_boxes_or_another_stop_rule_is_another_computation(tmp_path):
    # the preset of 2026-12-17 (written the way plaid named its fields then) at the
    # neutral values of fields added since: a value off neutral changes every key
    config = load_experiment(RUN_6)
    keys = {j.stage.name: j.key for j in chain_jobs("plaid", 0, config, tmp_path)}
    boxes = from_dict(ExperimentConfig, {**to_dict(config),
                                         "train": {**to_dict(config.train),
                                                   "env": {**to_dict(config.train.env),
                                                           "ground": "boxes"}}})
    other = {j.stage.name: j.key for j in chain_jobs("plaid", 0, boxes, tmp_path)}
    assert not set(other.values()) & set(keys.values())
    pooled = from_dict(ExperimentConfig, {**to_dict(config),
                                          "train": {**to_dict(config.train),
                                                    "stop_rule": "pooled"}})
    other = {j.stage.name: j.key for j in chain_jobs("plaid", 0, pooled, tmp_path)}
    assert not set(other.values()) & set(keys.values())


def _keys(config, method="plaid", seed=0, out=Path("/x")):
    return {j.stage.name: j.key for j in chain_jobs(method, seed, config, out)}


def test_a_distillation_setting_changes_only_the_distillations_and_what_they_start():
    # a PPO stage's key no longer hashes the distillation's settings: rl_flat and tl_incline,
    # which no distillation precedes, keep their keys, and so does every PPO stage's own
    # config; a transfer stage that starts from a distilled policy changes with it
    from plaid.train.effective import effective_config

    config = load_experiment("plaid")
    data = to_dict(config)
    data["train"]["distill"]["anneal_updates"] += 1
    other = from_dict(ExperimentConfig, data)
    before, after = _keys(config), _keys(other)
    changed = [n for n in before if before[n] != after[n]]
    assert changed == [n for n in before if n not in ("rl_flat", "tl_incline")]
    jobs = [chain_jobs("plaid", 0, c, Path("/x")) for c in (config, other)]
    def own(job):  # the stage's own settings: its start and experts are upstream keys
        return {k: v for k, v in effective_config(job.config).items()
                if k not in ("init", "experts")}

    for a, b in zip(*jobs):
        same = own(a) == own(b)
        assert same == (not a.stage.name.startswith("distill_")), a.stage.name


def test_cacla_and_ptd_are_one_computation():
    keys = [_keys(from_dict(ExperimentConfig, {"train": {"algo": algo}})) for algo in
            ("cacla", "ptd")]
    assert keys[0] == keys[1]


@pytest.mark.parametrize("native", [True, False])
def test_auto_is_planned_as_this_cpus_dtype_and_keyed_by_it(native, monkeypatch):
    from plaid.algos import base

    config = load_experiment("plaid")
    config = from_dict(ExperimentConfig, {**to_dict(config), "train": {
        **to_dict(config.train), "ppo": {"update_dtype": "auto"},
        "distill": {**to_dict(config.train.distill), "update_dtype": "auto"}}})
    monkeypatch.setattr(base, "native_bfloat16", lambda: native)
    jobs = chain_jobs("plaid", 0, config, Path("/x"))
    want = "bfloat16" if native else "float32"
    # the job carries the dtype, so a resume or a retry on another CPU computes the same
    assert {j.config.ppo.update_dtype for j in jobs} == {want}
    assert {j.config.distill.update_dtype for j in jobs} == {want}
    monkeypatch.setattr(base, "native_bfloat16", lambda: not native)
    other = chain_jobs("plaid", 0, config, Path("/x"))
    assert not {j.key for j in jobs} & {j.key for j in other}


def test_an_experiment_resolves_auto_in_its_training_and_its_stage_overrides(monkeypatch):
    from plaid.algos import base
    from plaid.experiment.plan import resolved_experiment

    monkeypatch.setattr(base, "native_bfloat16", lambda: True)
    config = from_dict(ExperimentConfig, {
        "train": {"ppo": {"update_dtype": "auto"}},
        "stages": {"tl_incline": {"ppo.update_dtype": "auto"},
                   "distill_steps": {"distill": {"update_dtype": "auto", "epochs": 2}}}})
    out = resolved_experiment(config)
    assert out.train.ppo.update_dtype == "bfloat16"
    assert out.train.distill.update_dtype == "float32"  # not auto: as it was
    assert out.stages == {"tl_incline": {"ppo.update_dtype": "bfloat16"},
                          "distill_steps": {"distill": {"update_dtype": "bfloat16",
                                                        "epochs": 2}}}
    explicit = from_dict(ExperimentConfig, {"train": {"ppo": {"update_dtype": "float32"}}})
    assert resolved_experiment(explicit) is explicit
