#!/usr/bin/python3
"""tagenv under misuse: an error naming the cause, never a hang or wrong
data, and a refused call changes nothing.

- A step() or reset() while another call of the same env runs (its guard
  held, as by another thread) is a RuntimeError naming the cause, in the
  parallel and the vector env; once the other call is over, the same call
  from the same thread works (the control).
- The C++ batch itself (what the vector env wraps, stepped with the GIL
  released): two threads stepping it at once; some calls are refused with
  the same message, and a refused call did nothing: the slots the batch
  has run are exactly the accepted steps.
- Bad actions (2**32 + 3 as int64, 2**63 as uint64, floats, NaN, a wrong
  shape, -1), a bad seed (-1, 1.5, True), unknown or non-dict options and a
  bad phase are refused by name, and the env is exactly as before the call
  (its arrays, seed, episode, phase, agents).
- An episode in which every UAV fails ends the same in both APIs: the
  parallel env's last step (the last UAV's termination) carries the
  episode's metrics, those of the vector env's same episode, over all T
  slots (the GBS serves on after the last failure).
- The vector env plays each episode in its own phase: at a schedule
  boundary inside a batch (merging from episode 4, 8 envs) its episodes
  equal the parallel env's episodes of the same run, hover throughout.
"""
import threading
import unittest

import numpy as np

import tagenv
from tagenv import _core
from tagenv.parallel import BUSY

SHORT = {"episode.slots": 20}


def vector_state(v):
    obs, rewards, alive, states, metrics, episodes = v._batch.arrays()
    return (obs.tobytes(), alive.tobytes(), states.tobytes(), episodes.tobytes(), v.seed,
            v._batch.slot)


def parallel_state(p):
    return (p.run_seed, p.episode, p.current_phase, list(p.agents),
            p._core.observations().tobytes())


class ConcurrentCallTest(unittest.TestCase):
    def call_while_held(self, env, call):
        """`call` from another thread while env's guard is held: its error."""
        errors = []

        def other():
            try:
                call()
            except RuntimeError as e:
                errors.append(str(e))
        env._one_call._lock.acquire()
        try:
            t = threading.Thread(target=other)
            t.start()
            t.join(10)
            self.assertFalse(t.is_alive(), "the second call hung")
        finally:
            env._one_call._lock.release()
        return errors

    def test_a_second_call_of_one_env_is_refused_by_name(self):
        v = tagenv.vector_env(2, settings=SHORT, seed=1)
        v.reset()
        actions = np.zeros((2, 4), np.int32)
        self.assertEqual(self.call_while_held(v, lambda: v.step(actions)), [BUSY])
        self.assertEqual(self.call_while_held(v, lambda: v.reset()), [BUSY])
        self.assertEqual(v._batch.slot, 0)  # the refused step did nothing
        v.step(actions)  # the control: the call alone goes through
        self.assertEqual(v._batch.slot, 1)
        p = tagenv.parallel_env(settings=SHORT)
        p.reset(seed=2)
        hover = {a: 0 for a in p.agents}
        self.assertEqual(self.call_while_held(p, lambda: p.step(hover)), [BUSY])
        self.assertEqual(self.call_while_held(p, lambda: p.reset()), [BUSY])
        self.assertEqual(p.episode, 0)
        p.step(hover)
        p.reset()
        self.assertEqual(p.episode, 1)

    def test_the_cpp_batch_refuses_a_concurrent_step_and_it_does_nothing(self):
        cfg = _core.load_config("urban", "", ["uav.count=16", "users.count=476", "area.size_m=1844",
                                              "episode.slots=100000"])
        batch = _core.BatchedEnv(cfg, 16, 1, 1, "schedule")
        batch.reset()
        actions = np.zeros((16, 16), np.int32)
        accepted, refused = [0, 0], []

        def stepper(i):
            for _ in range(300):
                try:
                    batch.step(actions)
                    accepted[i] += 1
                except RuntimeError as e:
                    refused.append(str(e))
        threads = [threading.Thread(target=stepper, args=(i,)) for i in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        self.assertGreater(len(refused), 0, "no call was ever concurrent")
        self.assertEqual(set(refused), {BUSY})
        self.assertEqual(sum(accepted) + len(refused), 600)
        self.assertEqual(batch.slot, sum(accepted))


class RefusedInputTest(unittest.TestCase):
    def test_bad_vector_actions_are_refused_and_change_nothing(self):
        v = tagenv.vector_env(2, settings=SHORT, seed=1)
        v.reset()
        v.step(np.ones((2, 4), np.int32))
        before = vector_state(v)
        cases = [(np.full((2, 4), 2**32 + 3, np.int64), "actions[0, 0] = 4294967299 is not an action (0..10)"),
                 (np.full((2, 4), 2**63, np.uint64), "actions[0, 0] = 9223372036854775808 is not an action"),
                 (np.full((2, 4), -1), "actions[0, 0] = -1 is not an action (0..10)"),
                 (np.zeros((2, 4)), "actions must be integers, not float64"),
                 (np.full((2, 4), np.nan), "actions must be integers, not float64"),
                 (np.zeros((2, 3), np.int32), "actions must be an [2, 4] integer array, not shape [2, 3]"),
                 (np.zeros((2, 4), bool), "actions must be integers, not bool")]
        for actions, message in cases:
            with self.assertRaises(ValueError) as e:
                v.step(actions)
            self.assertIn(message, str(e.exception))
            self.assertEqual(vector_state(v), before, message)

    def test_bad_resets_are_refused_and_change_nothing(self):
        v = tagenv.vector_env(2, settings=SHORT, seed=1)
        v.reset()
        v.step(np.ones((2, 4), np.int32))
        before = vector_state(v)
        for kw, message in [({"seed": -1}, "seed must be a non-negative integer below 2**63, not -1"),
                            ({"seed": 1.5}, "seed must be a non-negative integer, not 1.5"),
                            ({"seed": True}, "seed must be a non-negative integer, not True"),
                            ({"options": {"phase": "merging"}},
                             "unknown reset option(s) ['phase']; known: none"),
                            ({"options": ["x"]}, "options must be a dict, not list")]:
            with self.assertRaises(ValueError) as e:
                v.reset(**kw)
            self.assertEqual(str(e.exception), message)
            self.assertEqual(vector_state(v), before, message)
        p = tagenv.parallel_env(settings=SHORT)
        p.reset(seed=3)
        p.step({a: 1 for a in p.agents})
        before = parallel_state(p)
        for kw, message in [({"options": {"phase": "bogus"}},
                             "phase 'bogus': one of schedule, standard, merging, evacuation"),
                            ({"options": {"phsae": "merging"}},
                             "unknown reset option(s) ['phsae']; known: ['phase']"),
                            ({"seed": -1}, "seed must be a non-negative integer below 2**63, not -1"),
                            ({"seed": 1.5}, "seed must be a non-negative integer, not 1.5")]:
            with self.assertRaises(ValueError) as e:
                p.reset(**kw)
            self.assertEqual(str(e.exception), message)
            self.assertEqual(parallel_state(p), before, message)
        p.reset()  # the control: a good reset moves on
        self.assertEqual((p.run_seed, p.episode), (3, 1))


class SpacesTest(unittest.TestCase):
    def test_the_parallel_env_has_pettingzoos_space_dicts(self):
        p = tagenv.parallel_env(settings=SHORT)
        self.assertEqual(sorted(p.observation_spaces), sorted(p.possible_agents))
        for a in p.possible_agents:
            self.assertIs(p.observation_spaces[a], p.observation_space(a))
            self.assertIs(p.action_spaces[a], p.action_space(a))


class PhasePerEpisodeTest(unittest.TestCase):
    def test_a_batch_across_a_schedule_boundary_plays_each_episode_in_its_phase(self):
        settings = {"episode.slots": 20, "phase.merging_from_episode": 4,
                    "phase.evacuation_from_episode": 100}
        v = tagenv.vector_env(8, settings=settings, seed=5)
        v.reset()
        for _ in range(20):
            obs, r, te, tr, info = v.step(np.zeros((8, 4), np.int32))
        vector = info["final_info"]["episode_metrics"]["coverage"].tolist()
        p = tagenv.parallel_env(settings=settings)
        phases, parallel = [], []
        for episode in range(8):
            p.reset(seed=5) if episode == 0 else p.reset()
            phases.append(p.current_phase)
            while p.agents:
                *_, infos = p.step({a: 0 for a in p.agents})
            parallel.append(next(iter(infos.values()))["episode_metrics"]["coverage"])
        self.assertEqual(phases, ["standard"] * 4 + ["merging"] * 4)
        self.assertEqual(vector, parallel)

    def test_an_episode_in_which_every_uav_fails_ends_alike_in_both_apis(self):
        settings = {"episode.slots": 60, "failure.mode": "random", "failure.probability": 1,
                    "failure.count": 4, "failure.earliest_slot": 10, "failure.latest_slot": 30,
                    "failure.staggered": True}
        p = tagenv.parallel_env(settings=settings)
        p.reset(seed=3)
        steps, infos = 0, {}
        while p.agents:
            *_, infos = p.step({a: 0 for a in p.agents})
            steps += 1
        self.assertLessEqual(steps, 31)  # the last UAV failed by slot 30: the control
        metrics = [i["episode_metrics"] for i in infos.values() if "episode_metrics" in i]
        self.assertEqual(len(metrics), len(infos))  # every agent of the last step carries them
        self.assertGreater(len(metrics), 0)
        self.assertEqual(metrics[0]["slots"], 60)  # the whole episode (episode.slots)
        self.assertEqual(metrics[0]["alive_uavs_end"], 0)
        v = tagenv.vector_env(1, settings=settings, seed=3)
        v.reset()
        for _ in range(60):
            *_, info = v.step(np.zeros((1, 4), np.int32))
        vector = info["final_info"]["episode_metrics"]
        for key in ("reward", "coverage", "jain", "handoffs", "slots", "alive_uavs_end"):
            self.assertEqual(metrics[0][key], vector[key][0], key)


if __name__ == "__main__":
    unittest.main(verbosity=2)
