"""plaid's PPO against Stable-Baselines3's PPO on the same env, networks and sample budget.

Both learners train on ``BipedVectorEnv`` (64 envs, flat, the default task config) for the same
number of env steps with the same PPO settings (rollouts of 128 steps per env, minibatches of
2048, 5 epochs, gamma = lambda = 0.95, clip 0.2, Adam 3e-4, gradient clip 1.0, initial log std
-1) and the paper's 512 x 256 ReLU networks; SB3 normalises observations with ``VecNormalize``.
Then both are scored by the same evaluation (10 episodes of 100 s, mean actions).
``speedup`` = plaid's training env steps per second / SB3's.

``--sb3 defaults`` runs SB3 as it comes instead (its PPO defaults: rollouts of 2048 steps per
env, minibatches of 64, 10 epochs, gamma 0.99, lambda 0.95; only the networks, the initial log
std and the observation normalisation are set as ours), which is what a user who picks SB3 up
gets; ``--sb3 both`` (the default) reports both, the matched run under the plain keys.

Stable-Baselines3 is a benchmark-only dependency: ``pip install -c constraints.txt
'stable-baselines3>=2.3'`` (or ``pip install -e '.[bench]'``).

    python benchmarks/vs_sb3.py --json
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time

import numpy as np
import torch

from plaid.envs.vector import BipedVectorEnv
from plaid.train.evaluate import Evaluator
from plaid.train.runner import TrainConfig, Trainer

from _report import emit


def sb3_adapter(env: BipedVectorEnv, seed: int):
    from stable_baselines3.common.vec_env import VecEnv

    class Adapter(VecEnv):
        """SB3's VecEnv interface over plaid's vector env (same-step autoreset either way)."""

        def __init__(self):
            super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
            self._actions = None

        def reset(self):
            obs, _ = env.reset(seed=seed)
            return obs

        def step_async(self, actions):
            self._actions = actions

        def step_wait(self):
            obs, reward, terminated, truncated, info = env.step(self._actions)
            dones = terminated | truncated
            infos = [{} for _ in range(env.num_envs)]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = info["final_obs"][i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            return obs, reward.astype(np.float32), dones, infos

        def close(self):
            pass

        def get_attr(self, name, indices=None):
            return [getattr(env, name)] * env.num_envs

        def set_attr(self, name, value, indices=None):
            pass

        def env_method(self, name, *args, indices=None, **kwargs):
            return [None] * env.num_envs

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * env.num_envs

    return Adapter()


def train_sb3(config: TrainConfig, steps: int, matched: bool = True):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.manual_seed(config.seed)
    env = BipedVectorEnv(config.num_envs, config.env_config, seed=config.seed)
    venv = VecNormalize(sb3_adapter(env, config.seed), norm_obs=True, norm_reward=False,
                        clip_obs=10.0)
    p = config.ppo
    settings = dict(n_steps=p.num_steps, batch_size=p.minibatch_size, n_epochs=p.epochs,
                    gamma=p.gamma, gae_lambda=p.lam, clip_range=p.clip, learning_rate=p.lr,
                    max_grad_norm=p.max_grad_norm, ent_coef=0.0) if matched else {}
    model = PPO(
        "MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0, **settings,
        policy_kwargs=dict(net_arch=dict(pi=list(config.net.hidden), vf=list(config.net.hidden)),
                           activation_fn=torch.nn.ReLU, log_std_init=config.net.init_log_std),
    )
    torch.set_num_threads(config.torch_threads)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - start
    venv.training = False

    def act(obs):
        return model.predict(venv.normalize_obs(obs), deterministic=True)[0]

    return act, model.num_timesteps / seconds, model.num_timesteps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=409_600, help="env steps for each learner")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--sb3", choices=["matched", "defaults", "both"], default="both",
                        help="SB3 with plaid's PPO settings, with its own defaults, or both")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    try:
        import stable_baselines3
    except ImportError:
        raise SystemExit("vs_sb3 needs Stable-Baselines3: pip install -c constraints.txt "
                         "'stable-baselines3>=2.3'") from None

    config = dataclasses.replace(TrainConfig(), seed=args.seed, total_steps=args.steps,
                                 eval_every=0, eval_episodes=args.eval_episodes)
    trainer = Trainer(config, tempfile.mkdtemp(prefix="vs_sb3_plaid_"))
    ours = trainer.run(progress=False)
    evaluator = Evaluator(config.env_config, config.task, args.eval_episodes, 100.0,
                          config.eval_seed)
    ours_eval = evaluator(trainer.algo.policy.as_numpy())

    result = {"steps_per_s_ours": ours["steps_per_s"], "score_ours": ours_eval["score"],
              "fall_rate_ours": ours_eval["fall_rate"], "env_steps": args.steps,
              "sb3_version": stable_baselines3.__version__, "hidden": list(config.net.hidden)}
    runs = {"matched": ("", True), "defaults": ("_sb3_defaults", False)}
    for name in (("matched", "defaults") if args.sb3 == "both" else (args.sb3,)):
        suffix, matched = runs[name]
        sb3_act, sb3_sps, sb3_steps = train_sb3(config, args.steps, matched)
        sb3_eval = evaluator(sb3_act)
        key = suffix or ""
        result[f"speedup{key}"] = ours["steps_per_s"] / sb3_sps
        result[f"score_sb3{key}"] = sb3_eval["score"]
        result[f"fall_rate_sb3{key}"] = sb3_eval["fall_rate"]
        result[f"steps_per_s_sb3{key}"] = sb3_sps
        result[f"env_steps_sb3{key}"] = sb3_steps
    emit(result, args.json)


if __name__ == "__main__":
    main()
