#!/usr/bin/python3
"""A small MAPPO on tagenv's batched env, in PyTorch: a shared actor on each
UAV's local observation, a centralised critic on the global state, the team
reward, failed UAVs masked out of the loss.  About a hundred lines to copy
and change; it prints the coverage rising.

    PYTHONPATH=build/python /usr/bin/python3 services/envsim/python/examples/train_mappo.py \
        --episodes 320 --envs 8 --seed 1
"""
import argparse

import numpy as np
import torch
from torch import nn

import tagenv


def mlp(inputs, outputs, hidden=64):
    return nn.Sequential(nn.Linear(inputs, hidden), nn.Tanh(), nn.Linear(hidden, hidden), nn.Tanh(),
                         nn.Linear(hidden, outputs))


TABLE2 = {"actor_lr": 1e-4, "critic_lr": 5e-4, "anneal_lr": True, "entropy_start": 0.1,
          "entropy_end": 0.01, "epochs": 10, "minibatch": 1024, "gae_lambda": 0.95, "huber_delta": 2.0}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="urban")
    p.add_argument("--episodes", type=int, default=320)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=1, help="C++ threads stepping the batch")
    p.add_argument("--preset", default="tuned",
                   help="the learners' settings (deploy/configs/learner/presets.yaml): tuned, as every "
                        "result of the README, or table2, the paper's")
    a = p.parse_args()
    # MLP-MAPPO's settings: the preset (the file tag_learn and the study plans
    # read) over the paper's Table II (services/learner/mappo/mappo_config.h).
    cfg = dict(TABLE2, **tagenv.learner_settings("mlp-mappo", a.preset))
    torch.manual_seed(a.seed)
    torch.set_num_threads(1)

    vec = tagenv.vector_env(a.envs, a.scenario, seed=a.seed, num_threads=a.threads)
    n, k, obs_dim, state_dim = vec.num_envs, vec.num_agents, vec.obs_dim, vec.state_dim
    actor = mlp(obs_dim, tagenv.num_actions)
    critic = mlp(state_dim, 1)
    optimiser = torch.optim.Adam([{"params": actor.parameters(), "lr": cfg["actor_lr"]},
                                  {"params": critic.parameters(), "lr": cfg["critic_lr"]}])
    gamma, lam, clip = 0.99, cfg["gae_lambda"], 0.2
    updates = a.episodes // n
    ret_mean, ret_var, ret_count = 0.0, 1.0, 1e-4  # running return statistics: the critic
                                                   # predicts normalised returns (a ValueNorm)

    obs, info = vec.reset()
    for update in range(updates):
        done = update / updates  # linear annealing of the entropy weight (and the rates)
        entropy_coef = cfg["entropy_start"] + (cfg["entropy_end"] - cfg["entropy_start"]) * done
        for group, lr in zip(optimiser.param_groups, (cfg["actor_lr"], cfg["critic_lr"])):
            group["lr"] = lr * (1 - done) if cfg["anneal_lr"] else lr
        # Collect one batch of episodes (T slots of N environments).
        buf = {key: [] for key in ("obs", "state", "alive", "action", "logp", "reward")}
        while True:
            o, s, alive = torch.from_numpy(obs), torch.from_numpy(info["state"]), info["alive"]
            with torch.no_grad():
                dist = torch.distributions.Categorical(logits=actor(o))
                action = dist.sample()
            obs, reward, terminated, truncated, info = vec.step(action.numpy())
            for key, value in (("obs", o), ("state", s), ("alive", torch.from_numpy(alive)),
                               ("action", action), ("logp", dist.log_prob(action)),
                               ("reward", torch.from_numpy(reward).float())):
                buf[key].append(value)
            if truncated.all():
                final_state = torch.from_numpy(info["final_info"]["state"])
                episodes = info["final_info"]["episode_metrics"]  # one array per metrics.csv column
                break
        b = {key: torch.stack(v) for key, v in buf.items()}  # [T, N, ...]
        t_len = b["reward"].shape[0]
        scale = np.sqrt(ret_var) + 1e-8
        with torch.no_grad():  # GAE on the team reward, bootstrapped at the truncation
            values = critic(b["state"]).squeeze(-1) * scale + ret_mean
            next_values = torch.cat([values[1:], critic(final_state).squeeze(-1)[None] * scale + ret_mean])
            advantages = torch.zeros_like(values)
            running = torch.zeros(n)
            for t in reversed(range(t_len)):
                delta = b["reward"][t] + gamma * next_values[t] - values[t]
                running = delta + gamma * lam * running
                advantages[t] = running
            returns = advantages + values
        batch_mean, batch_var, count = returns.mean().item(), returns.var().item(), returns.numel()
        delta, total = batch_mean - ret_mean, ret_count + count
        ret_mean += delta * count / total
        ret_var = (ret_var * ret_count + batch_var * count + delta ** 2 * ret_count * count / total) / total
        ret_count = total
        norm_returns = (returns - ret_mean) / (np.sqrt(ret_var) + 1e-8)
        flat_obs, flat_action = b["obs"].reshape(-1, obs_dim), b["action"].reshape(-1)
        flat_logp, flat_alive = b["logp"].reshape(-1), b["alive"].reshape(-1).float()
        flat_adv = advantages[:, :, None].expand(-1, -1, k).reshape(-1)
        flat_adv = (flat_adv - flat_adv.mean()) / (flat_adv.std() + 1e-8)
        flat_state, flat_ret = b["state"].reshape(-1, state_dim), norm_returns.reshape(-1)
        minibatches = max(1, round(t_len * n * k / cfg["minibatch"]))  # of about cfg["minibatch"] samples
        for _ in range(cfg["epochs"]):
            for idx in torch.randperm(t_len * n).chunk(minibatches):  # slots of envs
                agent_idx = (idx[:, None] * k + torch.arange(k)).reshape(-1)
                dist = torch.distributions.Categorical(logits=actor(flat_obs[agent_idx]))
                ratio = torch.exp(dist.log_prob(flat_action[agent_idx]) - flat_logp[agent_idx])
                adv, mask = flat_adv[agent_idx], flat_alive[agent_idx]  # a failed UAV does not learn
                surrogate = torch.min(ratio * adv, torch.clamp(ratio, 1 - clip, 1 + clip) * adv)
                policy_loss = -(surrogate * mask).sum() / mask.sum()
                entropy = (dist.entropy() * mask).sum() / mask.sum()
                value_loss = nn.functional.huber_loss(critic(flat_state[idx]).squeeze(-1), flat_ret[idx],
                                                      delta=cfg["huber_delta"])
                optimiser.zero_grad()
                (policy_loss + 0.5 * value_loss - entropy_coef * entropy).backward()
                nn.utils.clip_grad_norm_(list(actor.parameters()) + list(critic.parameters()), 10.0)
                optimiser.step()
        coverage = episodes["coverage"].mean()
        print(f"episodes {episodes['episode'][0]}-{episodes['episode'][-1]}: coverage {coverage:.3f}, "
              f"entropy {entropy.item():.2f}", flush=True)


if __name__ == "__main__":
    main()
