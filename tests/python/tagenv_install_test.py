#!/usr/bin/python3
"""`pip install .` and a wheel give an importable tagenv, offline.

    tagenv_install_test.py SOURCE_DIR

In a throwaway virtual environment (`python3 -m venv --system-site-packages`,
so Debian's numpy is seen), `pip install --no-build-isolation --no-index
SOURCE_DIR` builds the C++ module with CMake and installs tagenv; from a
folder outside the source tree it imports from the venv's site-packages and
a PettingZoo-style episode runs to its end with its metrics, and the
batched env steps. The control: a fresh venv without the install cannot
import tagenv from the same folder. Then `python3 -m build --wheel
--no-isolation` makes a wheel that installs the same way into another venv.
"""
import glob
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

SRC = os.path.abspath(sys.argv[1])

SMOKE = r"""
import numpy as np, tagenv
print(tagenv.__file__)
env = tagenv.parallel_env(scenario="urban", settings={"episode.slots": 30, "failure.probability": 1,
                                                      "failure.earliest_slot": 5, "failure.latest_slot": 10})
obs, infos = env.reset(seed=3)
steps = 0
while env.agents:
    obs, rewards, terms, truncs, infos = env.step({a: env.action_space(a).sample() for a in env.agents})
    steps += 1
last = next(iter(infos.values()))
print("steps", steps, "coverage" in last["episode_metrics"])
vec = tagenv.vector_env(2, scenario="urban", seed=1)
o, info = vec.reset()
o, r, te, tr, info = vec.step(np.zeros((2, 4), np.int32))
print("vector", o.shape, r.shape)
print("preset epochs", tagenv.learner_settings("mlp-mappo")["epochs"])
"""


def venv(path):
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", path], check=True)
    return os.path.join(path, "bin", "python")


class InstallTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="tag_install_")
        cls.away = os.path.join(cls.tmp, "elsewhere")  # no source tree here
        os.makedirs(cls.away)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def smoke(self, python):
        return subprocess.run([python, "-c", SMOKE], cwd=self.away, capture_output=True, text=True,
                              env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})

    def check_installed(self, python, venv_dir):
        done = self.smoke(python)
        self.assertEqual(done.returncode, 0, done.stderr[-2000:])
        lines = done.stdout.splitlines()
        self.assertTrue(lines[0].startswith(os.path.join(venv_dir, "lib")), lines[0])
        self.assertEqual(lines[1], "steps 30 True")
        self.assertEqual(lines[2], "vector (2, 4, 40) (2,)")
        self.assertEqual(lines[3], "preset epochs 8")  # deploy/configs/learner/presets.yaml, tuned

    def test_pip_install_then_a_wheel(self):
        control = venv(os.path.join(self.tmp, "control"))
        done = self.smoke(control)
        self.assertNotEqual(done.returncode, 0)
        self.assertIn("No module named 'tagenv'", done.stderr)

        a_dir = os.path.join(self.tmp, "a")
        a = venv(a_dir)
        done = subprocess.run([a, "-m", "pip", "install", "--no-build-isolation", "--no-index", SRC],
                              capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stdout[-2000:] + done.stderr[-2000:])
        self.check_installed(a, a_dir)

        wheels = os.path.join(self.tmp, "wheels")
        done = subprocess.run(["/usr/bin/python3", "-m", "build", "--wheel", "--no-isolation",
                               "--outdir", wheels, SRC], capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stdout[-2000:] + done.stderr[-2000:])
        built = glob.glob(os.path.join(wheels, "tagenv-0.1.0-*.whl"))
        self.assertEqual(len(built), 1, os.listdir(wheels))
        b_dir = os.path.join(self.tmp, "b")
        b = venv(b_dir)
        done = subprocess.run([b, "-m", "pip", "install", "--no-index", built[0]],
                              capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr[-2000:])
        self.check_installed(b, b_dir)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
