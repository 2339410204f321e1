#!/usr/bin/python3
"""A wedged transport heals (issue 25, item 4).  The symptom seen with Fast
DDS 2.9's shared memory after SIGKILLs: an actor whose liveliness is still
asserted receives nothing more, and every slot misses its deadline.  The
actor's --deaf-after N injects exactly that (deploy/run_local.py
--deaf-actor K:N).  envsim, after --wedged-after-slots slots in a row
unanswered, prints "FAULT replace-actor", the launcher replaces the process
(a new participant, new ports), envsim holds the slot until the new actor
answers, and the UAV never fails: exactly that many slots missed, every UAV
alive in every slot, the replacement counted in restarts.json.  The control:
with detection off the deaf actor misses every slot after it went deaf.

    wedged_actor_test.py BUILD_DIR SOURCE_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

build, source = sys.argv[1], sys.argv[2]
work = tempfile.mkdtemp(prefix="wedged-actor-")
SLOTS = 40
LONG = 1500  # slots: the run goes on well past the old actor's lease (0.5 s) after its replacement


def run(name, extra, slots=SLOTS):
    run_dir = os.path.join(work, name)
    res = subprocess.run([sys.executable, os.path.join(source, "deploy", "run_local.py"), "--bin-dir", build,
                          "--policy", policy, "--episodes", "1", "--envs", "1", "--seed", "3",
                          "--run-dir", run_dir, "--domain", str(os.getpid() % 150 + 61),
                          "--set", f"episode.slots={slots}", "--set", "failure.mode=none",
                          "--action-timeout", "1", "--deaf-actor", "1:20"] + extra,
                         capture_output=True, text=True, timeout=300)
    with open(os.path.join(run_dir, "logs", "envsim0.summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(run_dir, "trace.csv"), newline="") as f:
        trace = list(csv.DictReader(f))
    return run_dir, res, summary, trace


try:
    train = os.path.join(work, "train")
    subprocess.run([os.path.join(build, "services", "learner", "tag_learn"), "train", "--episodes", "2",
                    "--envs", "2", "--set", f"episode.slots={SLOTS}", "--run-dir", train, "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    policy = os.path.join(train, "policy.tagw")

    # Detection after 5 slots: replaced, healed, the UAV flying throughout.
    run_dir, res, summary, trace = run("healed", ["--wedged-after-slots", "5"], LONG)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.count("[launcher] replacing actor1") == 1, res.stdout
    assert summary["wedged_actors"] == 1 and summary["wedged_healed"] == 1, summary
    assert summary["missed_actions"] == 5, summary  # the 5 slots before the replacement, no more
    # The old actor's reader stays matched until its participant's lease ends:
    # no observation write may be refused meanwhile (keep-all history did, 400
    # samples later, and a slot after the replacement missed its deadline).
    assert summary["unsent_observations"] == 0, summary
    assert summary["liveliness_failures"] == 0, summary  # a replacement, not the UAV's failure
    assert len(trace) == LONG and all(r["alive_uavs"] == "4" for r in trace), \
        [r["alive_uavs"] for r in trace if r["alive_uavs"] != "4"][:3]
    with open(os.path.join(run_dir, "restarts.json")) as f:
        restarts = json.load(f)
    assert list(restarts) == ["actor1"] and len(restarts["actor1"]) == 1 and \
        restarts["actor1"][0]["cause"].startswith("wedged transport: 5 slots unanswered"), restarts
    print("a deaf actor replaced after 5 unanswered slots: 5 missed, 4 UAVs alive in all",
          LONG, "slots, counted in restarts.json")

    # The control: detection off, the deaf actor misses every slot from the
    # one it went deaf at (its 20 answers cover slots 0..19 at most).
    run_dir, res, summary, trace = run("control", ["--wedged-after-slots", "0"])
    assert res.returncode == 0, res.stdout + res.stderr
    assert "replacing" not in res.stdout and summary["wedged_actors"] == 0, res.stdout
    assert 20 <= summary["missed_actions"] <= SLOTS - 1 and summary["missed_actions"] > 5, summary
    assert not os.path.exists(os.path.join(run_dir, "restarts.json"))
    print(f"control, detection off: {summary['missed_actions']} slots missed, no replacement")

    # A budget of 0: the replacement asked for ends the run, naming the actor.
    run_dir, res, summary, trace = run("budget", ["--wedged-after-slots", "5", "--restart-budget", "0"])
    assert res.returncode == 1, res.stdout + res.stderr
    assert "[launcher] error: actor1 died (wedged (5 slots unanswered" in res.stdout, res.stdout
    print("past its restart budget the run ends naming actor1")
    bad = subprocess.run([sys.executable, os.path.join(source, "deploy", "run_local.py"), "--bin-dir", build,
                          "--deaf-actor", "7:3"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--deaf-actor '7:3' is not K:N with K < 4" in bad.stderr, bad.stderr
finally:
    shutil.rmtree(work, ignore_errors=True)
