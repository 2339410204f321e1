#!/usr/bin/python3
"""What the README and the docs show works as written.

    doc_commands_test.py BUILD_DIR SOURCE_DIR

- Every command the README and docs/running.md name (a binary under
  build/, a script under deploy/) answers --help with exit status 0.
- The main job's command, shortened to 16 episodes, trains over the
  service and leaves a run folder with 16 episodes in metrics.csv.
- Every concrete `--set key=value` of the README and docs/*.md is taken by
  `envsim config`, and every `--ppo key=value` by `tag_learn train`.
- Every configuration key docs/model.md names (`section.key`) is a key of
  `envsim config`'s output.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

BUILD = os.path.abspath(sys.argv[1])
SRC = os.path.abspath(sys.argv[2])
PAGES = ["README.md", "docs/running.md"]


def text(rel):
    with open(os.path.join(SRC, rel), encoding="utf-8") as f:
        return f.read()


def all_docs():
    out = text("README.md")
    for name in sorted(os.listdir(os.path.join(SRC, "docs"))):
        if name.endswith(".md"):
            out += "\n" + text(os.path.join("docs", name))
    return out


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, cwd=SRC, timeout=300, **kw)


def envsim():
    return os.path.join(BUILD, "services", "envsim", "envsim")


class DocumentedCommandsTest(unittest.TestCase):
    def test_every_named_command_answers_help(self):
        found = set()
        for page in PAGES:
            found |= set(re.findall(r"build/services/[a-z_]+/[a-z_]+(?=[\s`|])", text(page)))
            found |= set(re.findall(r"deploy/[a-z_/]+\.py", text(page)))
        self.assertIn("deploy/run_local.py", found)  # the reading found the main job
        self.assertGreaterEqual(len(found), 8, sorted(found))
        failed = []
        for command in sorted(found):
            if command.startswith("build/"):
                cmd = [os.path.join(BUILD, command[len("build/"):]), "--help"]
            else:
                if not os.path.isfile(os.path.join(SRC, command)):
                    failed.append(f"{command}: no such file")
                    continue
                cmd = ["/usr/bin/python3", command, "--help"]
            done = run(cmd)
            if done.returncode != 0:
                failed.append(f"{command} --help: exit {done.returncode}: {done.stderr[-300:]}")
        self.assertEqual(failed, [])

    def test_the_main_job_in_16_episodes(self):
        tmp = tempfile.mkdtemp(prefix="tag_main_job_")
        try:
            folder = os.path.join(tmp, "run")
            done = run(["/usr/bin/python3", "deploy/run_local.py", "--episodes", "16",
                        "--bin-dir", BUILD, "--run-dir", folder])
            self.assertEqual(done.returncode, 0, done.stdout[-1500:] + done.stderr[-1500:])
            with open(os.path.join(folder, "metrics.csv")) as f:
                self.assertEqual(len(f.read().splitlines()), 1 + 16)
            self.assertIn("[launcher] done (learner exit 0", done.stdout + done.stderr)
        finally:
            shutil.rmtree(tmp)

    def test_every_documented_setting_is_taken(self):
        docs = all_docs()
        sets = sorted(set(re.findall(r"--set ([a-z_]+\.[a-z_]+=[^\s`)|,\]]+)", docs)))
        sets = [s for s in sets if "key=value" not in s and not s.endswith("=")]
        self.assertIn("episode.slots=100", sets)
        for s in sets:
            done = run([envsim(), "config", "--set", s])
            self.assertEqual(done.returncode, 0, f"--set {s}: {done.stderr}")
        ppos = sorted(set(re.findall(r"--ppo ([a-z_]+=[a-z0-9][a-z0-9_.]*)(?=[\s`)|\]])", docs)))
        ppos = [p for p in ppos if p != "key=value"]  # the placeholder of a usage line
        self.assertIn("actor=attention", ppos)
        tmp = tempfile.mkdtemp(prefix="tag_doc_ppo_")
        try:
            for p in ppos:
                done = run([os.path.join(BUILD, "services", "learner", "tag_learn"), "train",
                            "--method", "tag-mappo", "--episodes", "8", "--envs", "8", "--quiet",
                            "--snapshots", "0", "--set", "episode.slots=20", "--ppo", p,
                            "--run-dir", os.path.join(tmp, p.replace("=", "_"))])
                self.assertEqual(done.returncode, 0, f"--ppo {p}: {done.stderr[-500:]}")
        finally:
            shutil.rmtree(tmp)

    def test_every_key_of_the_model_page_is_a_configuration_key(self):
        named = set(re.findall(r"`([a-z]+\.[a-z_]+)`", text("docs/model.md")))
        named = {k for k in named if not k.endswith((".md", ".py", ".yaml", ".h", ".cc", ".json", ".csv"))}
        self.assertIn("uav.count", named)
        done = run([envsim(), "config"])
        self.assertEqual(done.returncode, 0, done.stderr)
        keys, section = set(), None
        for line in done.stdout.splitlines():
            m = re.match(r"^([a-z_]+):\s*(#.*)?$", line)
            if m:
                section = m.group(1)
                continue
            m = re.match(r"^\s+([a-z_]+):", line)
            if m and section:
                keys.add(f"{section}.{m.group(1)}")
        self.assertIn("failure.share", keys)  # the reading found the sections
        self.assertEqual(sorted(named - keys), [])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
