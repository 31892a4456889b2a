"""Several tasks in one run (MultiTasker's envs split across terrains) and distillation."""

import dataclasses

import numpy as np
import pytest
import torch

from plaid.algos.distill import Distill, DistillConfig
from plaid.algos.ppo import PPOConfig
from plaid.networks import NetConfig
from plaid.task.shaping import TrainingShaping
from plaid.train.loading import load_networks
from plaid.train.runner import TrainConfig, Trainer
from plaid.viz.plots import read_csv

STEPS = 4 * 16  # env steps per update of the tiny configs
TINY = TrainConfig(
    task="flat", num_envs=4, total_steps=STEPS * 2,
    ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64), net=NetConfig(hidden=(32, 32)),
    eval_every=0, eval_episodes=2, eval_seconds=0.5, torch_threads=1, physics_threads=1,
)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_envs_are_split_across_the_tasks_and_each_task_is_scored(tmp_path):
    cfg = dataclasses.replace(TINY, tasks=("flat", "incline"))
    assert cfg.env_tasks() == ["flat", "incline", "flat", "incline"]
    trainer = Trainer(cfg, tmp_path)
    assert trainer.env.terrains == ("flat", "incline", "flat", "incline")
    summary = trainer.run(progress=False)
    row = read_csv(tmp_path / "eval.csv")
    flat, incline = row["score_flat"][-1], row["score_incline"][-1]
    assert 0 <= flat <= 1 and 0 <= incline <= 1
    assert summary["score"] == pytest.approx((flat + incline) / 2, abs=1e-5)


def test_an_unknown_task_or_a_missing_expert_is_a_clear_error():
    with pytest.raises(ValueError, match="lava"):
        dataclasses.replace(TINY, tasks=("flat", "lava"))
    with pytest.raises(ValueError, match="experts lacks incline"):
        dataclasses.replace(TINY, algo="distill", tasks=("flat", "incline"),
                            experts={"flat": "runs/x"})


def train_experts(tmp_path) -> dict[str, str]:
    """A tiny flat expert and a tiny incline expert: task -> run directory."""
    experts = {}
    for task in ("flat", "incline"):
        run = tmp_path / task
        Trainer(dataclasses.replace(TINY, task=task, seed=len(task)), run).run(progress=False)
        experts[task] = str(run)
    return experts


def test_distillation_runs_from_two_experts_and_keeps_them_frozen(tmp_path):
    experts = train_experts(tmp_path)
    cfg = dataclasses.replace(
        TINY, algo="distill", tasks=("flat", "incline"), experts=experts, init=experts["incline"],
        total_steps=STEPS * 3,
        distill=DistillConfig(num_steps=16, epochs=2, minibatch_size=32, anneal_updates=2,
                              dataset_size=1000),
    )
    trainer = Trainer(cfg, tmp_path / "student")
    assert isinstance(trainer.algo, Distill)
    frozen = {t: [p.detach().clone() for p in trainer.algo.experts[t][0].parameters()]
              for t in experts}
    summary = trainer.run(progress=False)
    assert summary["updates"] == 3
    progress = read_csv(tmp_path / "student" / "progress.csv")
    assert {"action_mse", "action_mse_flat", "action_mse_incline", "beta"} <= set(progress)
    assert np.isfinite(progress["action_mse"]).all()
    for task, params in frozen.items():
        for before, after in zip(params, trainer.algo.experts[task][0].parameters()):
            assert torch.equal(before, after)
    # the student starts from the newest expert: with beta = 1 at the first update it was
    # driven by the experts, and its checkpoint loads as a policy
    policy, _, _ = load_networks(tmp_path / "student")
    assert policy.kind == "blind"


def test_a_routed_mixed_task_is_labelled_by_its_pieces_experts_and_resumes(tmp_path):
    experts = train_experts(tmp_path)
    env = dataclasses.replace(TINY.env, training=TrainingShaping(
        terrains={"mixed": {"terrains": ["flat", "incline"]}}))
    cfg = dataclasses.replace(
        TINY, algo="distill", tasks=("flat", "incline"), routed_tasks=("mixed",), env=env,
        experts=experts, init=experts["incline"], total_steps=STEPS * 2, eval_episodes=0,
        distill=DistillConfig(num_steps=16, epochs=1, minibatch_size=32, anneal_updates=2,
                              dataset_size=1000))
    assert cfg.all_tasks == ("flat", "incline", "mixed")
    assert cfg.env_tasks() == ["flat", "incline", "mixed", "flat"]
    trainer = Trainer(cfg, tmp_path / "student")
    assert trainer.algo.tasks == ("flat", "incline")  # mixed has no expert of its own
    assert trainer.algo.router == trainer.env.terrains_under_roots
    routes = []

    def router():  # what the env said was under each biped, as each state was acted in
        routes.append(trainer.env.terrains_under_roots())
        assert routes[-1][2] == trainer.env.profiles[2].terrain_at(trainer.env.qpos()[2, 0])
        return routes[-1]

    trainer.algo.router = router
    trainer.run(progress=False)
    tasks = trainer.algo.dataset.task[:len(trainer.algo.dataset)].reshape(-1, 4)
    assert len(routes) == len(tasks) == 32
    np.testing.assert_array_equal(tasks[:, 2], [trainer.algo.tasks.index(r[2]) for r in routes])
    np.testing.assert_array_equal(tasks[:, :2], [[0, 1]] * 32)  # the others keep their own
    # the checkpoint holds the pieces and resumes with them
    again = Trainer(cfg, tmp_path / "student", resume=True)
    assert [p.segments for p in again.env.profiles] == [p.segments for p in trainer.env.profiles]


def test_routed_tasks_are_checked():
    base = dataclasses.replace(TINY, algo="distill", tasks=("flat", "incline"),
                               experts={"flat": "a", "incline": "b"})
    with pytest.raises(ValueError, match="routed_tasks are labelled by experts: they need algo "
                                         "distill, got 'ppo'"):
        dataclasses.replace(TINY, routed_tasks=("mixed",))
    with pytest.raises(ValueError, match="routed_tasks: 'gaps' must be a terrain of other "
                                         "terrains' pieces"):
        dataclasses.replace(base, routed_tasks=("gaps",))
    # mixed's default pieces include steps, slopes and gaps: no expert here labels them
    with pytest.raises(ValueError, match="mixed's pieces steps, slopes, gaps are not tasks of "
                                         "this distillation"):
        dataclasses.replace(base, routed_tasks=("mixed",))
