#!/usr/bin/python3
"""tagenv's Python API against PettingZoo's documented Parallel API contract
and the batched env's promises (services/envsim/python/tagenv/).

    PYTHONPATH=build/python /usr/bin/python3 tests/python/tagenv_api_test.py
"""
import unittest

import numpy as np

import tagenv

# A failure planned by hand: UAV 2 fails at slot 100, i.e. it serves slots
# 0..99 and is gone as slot 100 begins (spec "Node failure"): the step that
# simulates slot 99 (the 100th step) is the one that reports it terminated.
SCHEDULED = {"failure.mode": "scheduled", "failure.uav": 2, "failure.slot": 100}


def run_episode(env, seed, policy=None):
    """Steps one episode with actions from `policy(env, obs)` (default: a
    fixed cycle), checking the contract at every step; returns the trace."""
    obs, infos = env.reset(seed=seed)
    trace = []
    step = 0
    while env.agents:
        live = list(env.agents)
        actions = policy(env, obs) if policy else {a: (step + i) % 11 for i, a in enumerate(live)}
        obs, rew, term, trunc, info = env.step(actions)
        trace.append((live, obs, rew, term, trunc, info))
        step += 1
    return trace


class ParallelContract(unittest.TestCase):
    def setUp(self):
        self.env = tagenv.parallel_env("urban", settings=SCHEDULED)

    def test_possible_agents_and_spaces(self):
        env = self.env
        self.assertEqual(env.possible_agents, ["uav_0", "uav_1", "uav_2", "uav_3"])
        for a in env.possible_agents:
            self.assertIs(env.observation_space(a), env.observation_space(a))
            self.assertIs(env.action_space(a), env.action_space(a))
            self.assertEqual(env.observation_space(a).shape, (40,))  # spec: 19 + 7 (K_U - 1)
            self.assertEqual(int(env.action_space(a).n), 11)
        self.assertEqual(env.state_space.shape, (8 * 4 + 1 + 100,))
        self.assertEqual(env.metadata["name"], "tagenv_parallel_v0")
        self.assertEqual(env.max_num_agents, 4)
        self.assertIs(env.unwrapped, env)

    def test_every_dict_has_the_live_agents_and_the_dead_never_return(self):
        trace = run_episode(self.env, seed=5)
        self.assertEqual(len(trace), 200)  # T slots
        gone = set()
        for step, (live, obs, rew, term, trunc, info) in enumerate(trace):
            for d in (obs, rew, term, trunc, info):
                self.assertEqual(set(d), set(live), f"step {step}")
            self.assertFalse(gone & set(live), f"a failed UAV came back at step {step}")
            gone |= {a for a in live if term[a]}
        self.assertEqual(gone, {"uav_2"})

    def test_the_scheduled_failure_terminates_uav_2_in_the_100th_step(self):
        trace = run_episode(self.env, seed=5)
        terminated_at = [s for s, t in enumerate(trace) if t[3].get("uav_2")]
        self.assertEqual(terminated_at, [99])  # the step that simulates slot 99
        live, obs, *_ = trace[99]
        self.assertTrue(np.all(obs["uav_2"] == 0))  # a failed UAV's observation is zeros
        self.assertEqual(trace[100][0], ["uav_0", "uav_1", "uav_3"])
        self.assertEqual(trace[99][5]["uav_0"]["alive_uavs"], 4)   # slot 99 served by 4
        self.assertEqual(trace[100][5]["uav_0"]["alive_uavs"], 3)  # slot 100 by 3
        last = trace[-1]
        self.assertEqual(last[4], {"uav_0": True, "uav_1": True, "uav_3": True})
        self.assertEqual(last[3], {"uav_0": False, "uav_1": False, "uav_3": False})

    def test_spaces_contain_every_observation_and_state(self):
        env = self.env
        obs, _ = env.reset(seed=2)
        rng = np.random.default_rng(0)
        states = [env.state()]
        while env.agents:
            for a, o in obs.items():
                self.assertTrue(env.observation_space(a).contains(o), f"{a}: {o}")
            obs, *_ = env.step({a: int(rng.integers(11)) for a in env.agents})
            states.append(env.state())
        for s in states:
            self.assertTrue(env.state_space.contains(s))

    def test_reset_with_a_seed_twice_gives_the_same_episode(self):
        a = run_episode(self.env, seed=11)
        b = run_episode(tagenv.parallel_env("urban", settings=SCHEDULED), seed=11)
        c = run_episode(self.env, seed=12)
        for x, y in zip(a, b):
            self.assertEqual(x[2], y[2])
            for agent in x[1]:
                np.testing.assert_array_equal(x[1][agent], y[1][agent])
        self.assertNotEqual([t[2] for t in a], [t[2] for t in c])

    def test_reset_without_a_seed_runs_the_next_episode_of_the_run(self):
        env = self.env
        env.reset(seed=4)
        self.assertEqual(env.episode, 0)
        obs1, info = env.reset()
        self.assertEqual(env.episode, 1)
        self.assertEqual(info["uav_0"]["episode"], 1)
        other = tagenv.parallel_env("urban", settings=SCHEDULED)
        other.reset(seed=4)
        other.reset()
        for a in obs1:
            np.testing.assert_array_equal(obs1[a], other.core.observations()[int(a[4:])])

    def test_an_action_for_a_failed_uav_is_a_clear_error(self):
        env = self.env
        env.reset(seed=1)
        for _ in range(100):
            env.step({a: 0 for a in env.agents})
        self.assertNotIn("uav_2", env.agents)
        with self.assertRaisesRegex(ValueError, "uav_2 has failed"):
            env.step({a: 0 for a in ["uav_0", "uav_1", "uav_2", "uav_3"]})
        env.step({a: 0 for a in env.agents})  # the live ones still act

    def test_bad_actions_name_the_agent_and_the_value(self):
        env = self.env
        env.reset(seed=1)
        good = {a: 0 for a in env.agents}
        for value, pattern in [(11, "action 11 of uav_1 is not an action"),
                               (-1, "action -1 of uav_1 is not an action"),
                               (1.5, "action of uav_1 must be an integer.*1.5"),
                               (True, "action of uav_1 must be an integer.*True"),
                               ("3", "action of uav_1 must be an integer.*'3'")]:
            with self.assertRaisesRegex(ValueError, pattern):
                env.step({**good, "uav_1": value})
        with self.assertRaisesRegex(ValueError, "no action for uav_3"):
            env.step({a: 0 for a in ["uav_0", "uav_1", "uav_2"]})
        with self.assertRaisesRegex(ValueError, "'uav_9' is not an agent"):
            env.step({**good, "uav_9": 0})
        self.assertEqual(env.core.slot, 0)  # nothing was stepped by a refused call
        env.step({**good, "uav_1": np.int64(10)})
        self.assertEqual(env.core.slot, 1)

    def test_settings_and_files_as_the_cpp_commands_take_them(self):
        with self.assertRaisesRegex(ValueError, "unknown config key 'bogus.key'"):
            tagenv.parallel_env("urban", settings={"bogus.key": 1})
        with self.assertRaisesRegex(ValueError, "uav.count"):
            tagenv.parallel_env("urban", settings={"uav.count": 0})
        with self.assertRaisesRegex(ValueError, "cannot read config file '/nonexistent.yaml'"):
            tagenv.parallel_env("urban", config="/nonexistent.yaml")
        with self.assertRaisesRegex(ValueError, "scenario"):
            tagenv.parallel_env("lunar")
        with self.assertRaisesRegex(ValueError, "failure.recover_after_slots: under PettingZoo's API"):
            tagenv.parallel_env("urban", settings={"failure.recover_after_slots": 20})
        with self.assertRaisesRegex(ValueError, r"failure.count \(5\) exceeds uav.count \(4\)"):
            tagenv.parallel_env("urban", settings={"failure.count": 5})
        env = tagenv.parallel_env("rural", settings={"uav.count": 6, "failure.mode": "none"})
        self.assertEqual(len(env.possible_agents), 6)
        self.assertEqual(env.observation_space("uav_5").shape, (19 + 7 * 5,))
        self.assertEqual(env.config.scenario, "rural")

    def test_the_last_step_reports_the_episode_metrics(self):
        trace = run_episode(self.env, seed=3)
        info = trace[-1][5]["uav_0"]
        ep = info["episode_metrics"]
        coverage = [t[5][t[0][0]]["coverage"] for t in trace]
        self.assertEqual(ep["slots"], 200)
        self.assertAlmostEqual(ep["coverage"], sum(coverage) / 200, places=12)
        self.assertEqual(ep["handoffs"], sum(t[5][t[0][0]]["handoffs"] for t in trace))
        self.assertEqual(ep["alive_uavs_end"], 3)
        self.assertNotIn("episode_metrics", trace[-2][5]["uav_0"])

    def test_step_after_the_end_is_a_clear_error(self):
        run_episode(self.env, seed=3)
        with self.assertRaisesRegex(ValueError, "call reset"):
            self.env.step({})


class PresetsTest(unittest.TestCase):
    def test_the_learners_presets_are_the_learners_file(self):
        # Values copied by hand from deploy/configs/learner/presets.yaml.
        tuned = tagenv.learner_settings("mlp-mappo")
        self.assertEqual((tuned["actor_lr"], tuned["critic_lr"], tuned["epochs"], tuned["minibatch"]),
                         (0.000680983, 0.000903398, 8, 712))
        self.assertEqual(tuned, tagenv.learner_settings("tag-mappo", "tuned"))
        self.assertEqual(tagenv.learner_settings("tag-mappo", "table2"), {})  # Table II as it is
        with self.assertRaisesRegex(ValueError, "preset 'bogus': one of tuned, table2"):
            tagenv.learner_settings("tag-mappo", "bogus")
        with self.assertRaisesRegex(ValueError, "method 'ppo': one of tag-mappo, mlp-mappo, qmix"):
            tagenv.learner_settings("ppo")


class RenderTest(unittest.TestCase):
    """render_mode="rgb_array": the map drawn as tagenv/render.py says,
    checked pixel by pixel on a map worked by hand (100 m on 100 px: the
    pixel of row r, column c is centred on x = c + 0.5, y = 99.5 - r)."""

    def test_a_map_worked_by_hand(self):
        from tagenv.render import render_map
        m = {"area_size_m": 100.0, "gbs_xy_m": (50.0, 90.0), "half_beamwidth_deg": 45.0,
             "uav_xyz_m": np.array([[50.0, 50.0, 10.0], [20.0, 80.0, 10.0]]),
             "alive": np.array([True, False]),
             "users_xy_m": np.array([[20.0, 20.0], [80.0, 80.0]]),
             "serving_node": np.array([1, 0])}
        img = render_map(m, size_px=100)
        self.assertEqual((img.shape, img.dtype), ((100, 100, 3), np.uint8))
        blue, white, black = [31, 119, 180], [255, 255, 255], [0, 0, 0]
        self.assertEqual(img[50, 50].tolist(), blue)           # UAV 0, alive, at (50, 50)
        # Its footprint: radius 10 tan(45) = 10 m; tint 255 - (255 - c) / 4.
        self.assertEqual(img[50, 58].tolist(), [199, 221, 236])  # 8.5 m from it
        self.assertEqual(img[50, 62].tolist(), white)            # 12.5 m: outside
        self.assertEqual(img[80, 20].tolist(), blue)             # the user at (20, 20), UAV 0's
        self.assertEqual(img[20, 80].tolist(), [127, 127, 127])  # the user at (80, 80), the GBS's
        self.assertEqual(img[10, 50].tolist(), black)            # the GBS at (50, 90)
        self.assertEqual(img[20, 20].tolist(), black)            # UAV 1, failed: an X at (20, 80)
        self.assertEqual(img[23, 23].tolist(), black)
        self.assertEqual(img[20, 25].tolist(), white)            # no footprint for the failed one

    def test_the_env_renders_only_when_asked(self):
        p = tagenv.parallel_env(render_mode="rgb_array", settings={"episode.slots": 5})
        p.reset(seed=1)
        p.step({a: 0 for a in p.agents})
        img = p.render()
        self.assertEqual((img.shape, img.dtype), ((400, 400, 3), np.uint8))
        self.assertEqual(img[200, 200].tolist(), [0, 0, 0])  # the GBS at (500, 500) of 1000 m
        quiet = tagenv.parallel_env(settings={"episode.slots": 5})
        quiet.reset(seed=1)
        with self.assertWarns(UserWarning):
            self.assertIsNone(quiet.render())
        with self.assertRaisesRegex(ValueError, "render_mode 'human'"):
            tagenv.parallel_env(render_mode="human")


class VectorContract(unittest.TestCase):
    def actions(self, step, n, k):
        return (np.arange(n * k).reshape(n, k) + step) % 11

    def run_vec(self, threads, n=5, steps=410, seed=9):
        vec = tagenv.vector_env(n, "urban", settings=SCHEDULED, seed=seed, num_threads=threads)
        obs, info = vec.reset()
        out = [(obs, info["state"])]
        rewards, finals = [], []
        for s in range(steps):
            obs, rew, term, trunc, info = vec.step(self.actions(s, n, 4))
            self.assertFalse(term.any())  # an episode never ends early
            out.append((obs, info["state"]))
            rewards.append(rew)
            if trunc.all():
                finals.append((s, info["final_info"], info["final_obs"], info))
        return out, np.array(rewards), finals, vec

    def test_shapes(self):
        out, rewards, finals, vec = self.run_vec(1, steps=3)
        self.assertEqual(out[0][0].shape, (5, 4, 40))
        self.assertEqual(out[0][0].dtype, np.float32)
        self.assertEqual(out[0][1].shape, (5, 133))
        self.assertEqual(rewards.shape, (3, 5))

    def test_gymnasiums_spaces_one_env_the_whole_fleet(self):
        vec = tagenv.vector_env(3, "urban", seed=1)
        self.assertEqual(vec.single_observation_space.shape, (4, 40))
        self.assertEqual(vec.single_action_space.nvec.tolist(), [11, 11, 11, 11])
        self.assertEqual(vec.observation_space.shape, (3, 4, 40))
        self.assertEqual(vec.action_space.shape, (3, 4))
        self.assertEqual(vec.action_space.low.tolist(), [[0] * 4] * 3)
        self.assertEqual(vec.action_space.high.tolist(), [[10] * 4] * 3)
        self.assertIs(vec.metadata["autoreset_mode"], tagenv.vector.AutoresetMode.SAME_STEP)
        self.assertEqual(vec.metadata["autoreset_mode"].value, "SameStep")
        obs, info = vec.reset()
        self.assertTrue(vec.observation_space.contains(obs))
        self.assertEqual(sorted(info), ["_alive", "_episode_index", "_metrics", "_state",
                                        "alive", "episode_index", "metrics", "state"])
        self.assertEqual(info["episode_index"].tolist(), [0, 1, 2])
        vec.action_space.seed(4)
        for _ in range(20):
            obs, *_ = vec.step(vec.action_space.sample())  # a sample of the batch is a valid action
            self.assertTrue(vec.observation_space.contains(obs))
        vec.close()
        self.assertTrue(vec.closed)
        with self.assertRaisesRegex(RuntimeError, "closed"):
            vec.step(np.zeros((3, 4), np.int32))

    def test_the_same_numbers_whatever_the_thread_count(self):
        one = self.run_vec(1)
        three = self.run_vec(3)
        self.assertEqual(three[3].num_threads, 3)
        np.testing.assert_array_equal(one[1], three[1])
        for (o1, s1), (o3, s3) in zip(one[0], three[0]):
            np.testing.assert_array_equal(o1, o3)
            np.testing.assert_array_equal(s1, s3)

    def test_same_step_reset_into_the_next_episodes(self):
        out, rewards, finals, vec = self.run_vec(2)
        self.assertEqual([f[0] for f in finals], [199, 399])  # steps that end a batch
        final_info, final_obs, info = finals[0][1], finals[0][2], finals[0][3]
        self.assertEqual(final_info["episode_index"].tolist(), [0, 1, 2, 3, 4])
        self.assertEqual(final_info["episode_metrics"]["episode"].tolist(), [0, 1, 2, 3, 4])
        self.assertEqual(finals[1][1]["episode_index"].tolist(), [5, 6, 7, 8, 9])
        # The step's own info is the next batch's first, as reset() gives it.
        self.assertEqual(info["episode_index"].tolist(), [5, 6, 7, 8, 9])
        self.assertTrue(info["alive"].all())
        np.testing.assert_array_equal(info["metrics"], np.zeros((5, len(tagenv.metric_names))))
        # The failed UAV is not alive in the ended episodes; its last observation is zeros.
        np.testing.assert_array_equal(final_info["alive"], np.tile([True, True, False, True], (5, 1)))
        self.assertEqual((final_obs.dtype, final_obs.shape, final_obs[0].shape), (object, (5,), (4, 40)))
        self.assertTrue(np.all(np.stack(final_obs)[:, 2] == 0))
        self.assertTrue(np.all(np.any(out[200][0][:, 2] != 0, axis=1)))  # new episodes: UAV 2 back
        for key in ("final_obs", "final_info"):
            self.assertEqual(info[f"_{key}"].tolist(), [True] * 5)
        self.assertEqual(final_info["_episode_metrics"].tolist(), [True] * 5)

    def test_env_i_runs_the_parallel_envs_episode_i(self):
        out, rewards, finals, vec = self.run_vec(2, n=3, steps=400)
        penv = tagenv.parallel_env("urban", settings=SCHEDULED)
        names = tagenv.metric_names
        for episode in range(6):
            batch, i = divmod(episode, 3)
            obs, _ = penv.reset(seed=9) if episode == 0 else penv.reset()
            for s in range(200):
                step = batch * 200 + s
                np.testing.assert_array_equal(
                    np.stack([obs.get(f"uav_{k}", np.zeros(40, np.float32)) for k in range(4)]),
                    out[step][0][i])  # after a batch's last step: the next batch's first
                acts = self.actions(step, 3, 4)[i]
                obs, rew, _, _, pinfo = penv.step({a: int(acts[int(a[4:])]) for a in penv.agents})
                self.assertEqual(rew["uav_0"], rewards[step][i], f"episode {episode} slot {s}")
            # The ended episode as the parallel env's last step reports it.
            final_info, final_obs = finals[batch][1], finals[batch][2]
            last = pinfo["uav_0"]
            np.testing.assert_array_equal(
                np.stack([obs.get(f"uav_{k}", np.zeros(40, np.float32)) for k in range(4)]),
                final_obs[i])
            self.assertEqual(final_info["metrics"][i].tolist(), [float(last[c]) for c in names])
            columns = [c for c in final_info["episode_metrics"] if not c.startswith("_")]
            # Every column but the phase's name (the parallel env's current_phase).
            self.assertEqual(sorted(columns + ["phase"]), sorted(last["episode_metrics"]))
            for c in columns:
                self.assertEqual(final_info["episode_metrics"][c][i], last["episode_metrics"][c], c)

    def test_a_recovered_uav_shows_alive_again(self):
        settings = dict(SCHEDULED, **{"failure.recover_after_slots": 30})
        vec = tagenv.vector_env(2, "urban", settings=settings, seed=1)
        vec.reset()
        down = []
        for s in range(200):
            _, _, _, _, info = vec.step(np.zeros((2, 4), np.int64))
            down.append(not info["alive"][0, 2])
        # Down for slots 100..129: reported by the steps 99..128.
        self.assertEqual([s for s, d in enumerate(down) if d], list(range(99, 129)))

    def test_bad_actions(self):
        vec = tagenv.vector_env(2, "urban", seed=1)
        vec.reset()
        bad = np.zeros((2, 4), np.int64)
        bad[1, 3] = 11
        with self.assertRaisesRegex(ValueError, r"actions\[1, 3\] = 11 is not an action"):
            vec.step(bad)
        with self.assertRaisesRegex(ValueError, r"actions must be an \[2, 4\] integer array"):
            vec.step(np.zeros((2, 3), np.int64))
        with self.assertRaisesRegex(ValueError, "actions must be integers"):
            vec.step(np.zeros((2, 4)))
        obs, rew, *_ = vec.step(np.zeros((2, 4), np.int64))  # nothing was stepped before
        self.assertEqual(vec._batch.slot, 1)


if __name__ == "__main__":
    unittest.main(verbosity=2)
