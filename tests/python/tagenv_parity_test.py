#!/usr/bin/python3
"""The Python env gives the numbers of the C++ tools: for a seed and the same
actions, every metric of `envsim run`'s run folder (metrics.csv per episode,
trace.csv per slot) equals the Python env's, as the run folder writes them
(10 significant digits, services/envsim/run/run_record.cc), for hover, random,
K-Means (also in a fixed phase) and a trained policy.tagw flown through the
bound Policy, greedy and sampled.

    PYTHONPATH=build/python /usr/bin/python3 tests/python/tagenv_parity_test.py \
        build/services/envsim/envsim build/services/learner/tag_learn
"""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

import tagenv

ENVSIM = TAG_LEARN = None
SEED, EPISODES = 7, 3
# A failure in every episode (one random UAV at a random slot in 50..150), so
# the dead-agent path is compared too.
SETTINGS = {"failure.probability": 1}
EPISODE_COLUMNS = ["episode", "phase", "seed", "reward", "coverage", "jain", "handoffs",
                   "energy_efficiency_bps_per_w", "sum_rate_bps", "min_rate_bps", "alive_uavs_end",
                   "slots", "separations", "uav_distance_m"]
SLOT_COLUMNS = ["coverage", "jain", "handoffs", "energy_efficiency_bps_per_w", "sum_rate_bps",
                "min_rate_bps", "alive_uavs", "reward"]


def plain(v):
    """A number as the run folder writes it (run_record.cc, Plain)."""
    if isinstance(v, int) or isinstance(v, str):
        return str(v)
    s = "%.10g" % v
    return "%.12f" % v if "e" in s else s


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fly(env, choose, phase_episodes=EPISODES):
    """Episodes 0.. of run SEED in the Python env; `choose(env, episode)` gives
    one action per UAV.  Returns the per-episode and per-slot rows."""
    episodes, slots = [], []
    for ep in range(phase_episodes):
        obs, infos = env.reset(seed=SEED) if ep == 0 else env.reset()
        while env.agents:
            actions = choose(env, ep)
            _, _, _, _, infos = env.step({a: int(actions[int(a[4:])]) for a in env.agents})
            info = next(iter(infos.values()))
            slots.append({c: plain(info[c]) for c in SLOT_COLUMNS})
        row = {c: plain(v) for c, v in info["episode_metrics"].items()}
        row.update(phase=env.current_phase, seed=str(SEED))
        episodes.append(row)
    return episodes, slots


class Parity(unittest.TestCase):
    def envsim_run(self, *args):
        with tempfile.TemporaryDirectory(prefix="tagenv-parity-") as folder:
            subprocess.run([ENVSIM, "run", "--quiet", "--seed", str(SEED), "--episodes",
                            str(EPISODES), "--run-dir", folder, "--set", "failure.probability=1",
                            *args], check=True, stdout=subprocess.DEVNULL)
            return (read_csv(os.path.join(folder, "metrics.csv")),
                    read_csv(os.path.join(folder, "trace.csv")))

    def check(self, cpp, py):
        cpp_episodes, cpp_slots = cpp
        py_episodes, py_slots = py
        self.assertEqual(len(cpp_episodes), EPISODES)
        self.assertEqual([e["alive_uavs_end"] for e in cpp_episodes], ["3"] * EPISODES)
        self.assertEqual(len(cpp_slots), len(py_slots))
        for c, p in zip(cpp_episodes, py_episodes):
            self.assertEqual({k: c[k] for k in EPISODE_COLUMNS}, {k: p[k] for k in EPISODE_COLUMNS})
        for i, (c, p) in enumerate(zip(cpp_slots, py_slots)):
            self.assertEqual({k: c[k] for k in SLOT_COLUMNS}, p, f"trace row {i}")

    def controller_case(self, name, phase="schedule"):
        ctrl = tagenv.make_controller(name)

        def choose(env, ep):
            if env.core.slot == 0:
                ctrl.reset(env.core, SEED, ep)
            return ctrl.act(env.core)

        cpp = self.envsim_run("--controller", name, "--phase", phase)
        self.check(cpp, fly(tagenv.parallel_env("urban", settings=SETTINGS, phase=phase), choose))

    def test_hover(self):
        self.controller_case("hover")

    def test_random(self):
        self.controller_case("random")

    def test_kmeans(self):
        self.controller_case("kmeans")

    def test_kmeans_in_the_evacuation_phase(self):
        self.controller_case("kmeans", phase="evacuation")

    def policy_case(self, mode):
        env = tagenv.parallel_env("urban", settings=SETTINGS)
        policy = tagenv.Policy(POLICY, env.config, arch="mlp")

        def choose(env, ep):
            return policy.act(env.core.observations(), mode, SEED, ep, env.core.slot)

        extra = ["--sample"] if mode == "sample" else []
        cpp = self.envsim_run("--policy", POLICY, "--method", "mlp-mappo", *extra)
        self.check(cpp, fly(env, choose))

    def test_trained_policy_greedy(self):
        self.policy_case("greedy")

    def test_trained_policy_sampled(self):
        self.policy_case("sample")


if __name__ == "__main__":
    ENVSIM, TAG_LEARN = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="tagenv-policy-") as d:
        # A policy trained briefly by the C++ learner: real weights of the
        # file format, not a hand-made blob.
        subprocess.run([TAG_LEARN, "train", "--method", "mlp-mappo", "--episodes", "16", "--envs", "8",
                        "--seed", "3", "--run-dir", d, "--quiet"], check=True, stdout=subprocess.DEVNULL)
        POLICY = os.path.join(d, "policy.tagw")
        unittest.main(argv=sys.argv[:1], verbosity=2)
