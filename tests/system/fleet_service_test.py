#!/usr/bin/python3
"""The service at K_U = 16 with several failures by real process death
(issue 23): a quarter of the fleet fails, staggered, in an in-process
`envsim run --policy`; the same policy flown over DDS (envsim and 16 actor
processes, deploy/run_local.py --policy --config deploy/configs/fleets/k16.yaml)
with those actors SIGKILLed at those slots gives the same metrics.csv and
trace.csv, every UAV down exactly where the in-process one is.  Then with
failure.recover_after_slots = 6: the killed actors started again by the
launcher at the slot envsim announces give the in-process run with recovery.

    fleet_service_test.py BUILD_DIR SOURCE_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

build, source = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(source, "deploy", "soak"))
import fleet_deaths  # noqa: E402
fleet = os.path.join(source, "deploy", "configs", "fleets", "k16.yaml")
slots = ["--set", "episode.slots=40"]
plan = ["--set", "failure.probability=1", "--set", "failure.share=0.25", "--set", "failure.staggered=true",
        "--set", "failure.earliest_slot=10", "--set", "failure.latest_slot=30"]
# Over DDS a late actor waits rather than hovering (the default 0.25 s
# deadline let a loaded machine's stall change the episode once); a killed
# actor's UAV still fails at its slot: envsim waits for the announced death.
service_flags = slots + ["--action-timeout", "30"]
work = tempfile.mkdtemp(prefix="fleet-service-")
TIMINGS = {"wall_time_s", "policy_version"}


def rows(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k not in TIMINGS} for r in csv.DictReader(f)]


try:
    policy_dir = os.path.join(work, "train")
    subprocess.run([os.path.join(build, "services", "learner", "tag_learn"), "train", "--config", fleet,
                    "--episodes", "4", "--envs", "2", "--set", "failure.mode=none", "--run-dir", policy_dir,
                    "--quiet"] + slots, check=True, stdout=subprocess.DEVNULL)
    policy = os.path.join(policy_dir, "policy.tagw")


    def in_process(name, extra):
        """The episode in-process, its trace, and each UAV's first slot down and back."""
        local = os.path.join(work, name)
        fleet_deaths.in_process(build, policy, fleet, 1, 5, local, slots + plan + extra)
        died = fleet_deaths.deaths(os.path.join(local, "trace.csv"))
        down = {k: d for (_, k), (d, _) in died.items()}
        back = {k: b for (_, k), (_, b) in died.items() if b is not None}
        return local, rows(os.path.join(local, "trace.csv")), down, back

    def serve(name, kills):
        service = os.path.join(work, name)
        return service, fleet_deaths.serve(build, policy, fleet, 1, 5, service, kills, service_flags,
                                           os.getpid() % 150 + 60)

    def same(local, trace, service):
        served = rows(os.path.join(service, "trace.csv"))
        assert len(served) == 40 and len(trace) == 40
        bad = [i for i, (a, b) in enumerate(zip(trace, served)) if a != b]
        assert not bad, f"trace rows differ from slot {bad[0]}: {trace[bad[0]]} != {served[bad[0]]}"
        assert rows(os.path.join(local, "metrics.csv")) == rows(os.path.join(service, "metrics.csv"))
        return served


    local, trace, down, back = in_process("local", [])
    print("in-process failures (UAV: first slot down):", down)
    assert len(down) == 4, f"a quarter of 16 is 4 failures, got {down}"
    assert all(10 <= s <= 30 for s in down.values()), down
    assert not back, back
    service, out = serve("service", fleet_deaths.kill_flags({(0, k): (s, None) for k, s in down.items()}))
    assert "4 actor kill(s)" in out, out
    served = same(local, trace, service)
    assert [r["alive_uavs"] for r in served][-1] == "12"
    print("the service with 4 actors SIGKILLed equals the in-process run: metrics.csv and 40 trace rows")

    # Brought back 6 slots later: in-process by failure.recover_after_slots,
    # over DDS by the launcher starting each killed actor again at its slot.
    local, trace, down, back = in_process("local-back", ["--set", "failure.recover_after_slots=6"])
    print("in-process with recovery (UAV: down, back):", {k: (down[k], back.get(k)) for k in down})
    assert len(down) == 4 and back == {k: s + 6 for k, s in down.items()}, (down, back)
    kills = fleet_deaths.kill_flags({(0, k): (s, s + 6) for k, s in down.items()})
    service, out = serve("service-back", kills)
    assert "4 actor kill(s)" in out and out.count("[launcher] restarting actor") == 4, out
    served = same(local, trace, service)
    assert [r["alive_uavs"] for r in served][-1] == "16"
    with open(os.path.join(service, "logs", "envsim0.summary.json")) as f:
        summary = json.load(f)
    assert summary["restarts_announced"] == 4 and summary["restarts_served"] == 4, summary
    print("killed and started again at their slots, 4 actors give the in-process run with recovery: "
          "metrics.csv and 40 trace rows, 16 alive at the end")

    # Two episodes without recovery: in-process a failed UAV is back at the
    # next episode; over DDS (one environment an iteration) envsim asks for
    # each actor killed in episode 0 as episode 1 begins and holds slot 0
    # until it answers: compare_runs.py finds the two runs equal.
    local = os.path.join(work, "local-two")
    fleet_deaths.in_process(build, policy, fleet, 2, 5, local, slots + plan)
    died = fleet_deaths.deaths(os.path.join(local, "trace.csv"))
    assert [e for e, _ in sorted(died)] == [0] * 4 + [1] * 4, died
    service = os.path.join(work, "service-two")
    out = fleet_deaths.serve(build, policy, fleet, 2, 5, service, fleet_deaths.kill_flags(died),
                             service_flags,
                             os.getpid() % 150 + 60)
    assert "8 actor kill(s)" in out and out.count("[launcher] restarting actor") == 4, out
    assert rows(os.path.join(service, "trace.csv"))[40]["alive_uavs"] == "16"  # episode 1, slot 0
    compared = subprocess.run([sys.executable, os.path.join(source, "deploy", "study", "compare_runs.py"),
                               local, service], capture_output=True, text=True)
    assert compared.returncode == 0, compared.stdout
    print("two episodes, 8 actors SIGKILLed, the 4 of episode 0 started again as episode 1 begins: "
          "compare_runs.py finds the in-process run's metrics.csv and trace.csv")

    # Training, 3 episodes of one environment: tag_learn train with the
    # failures against the synchronous service with those actors SIGKILLed
    # (placed from a hover run of the same seed; 40 slots, failures in
    # [10, 30]): the same metrics.csv, train.csv and final weights.
    schedule = os.path.join(work, "schedule")
    fleet_deaths.in_process(build, None, fleet, 3, 5, schedule, slots + plan)
    died = fleet_deaths.deaths(os.path.join(schedule, "trace.csv"))
    assert [e for e, _ in sorted(died)] == [0] * 4 + [1] * 4 + [2] * 4, died
    local = os.path.join(work, "train-local")
    fleet_deaths.train_in_process(build, fleet, 3, 5, local, slots + plan)
    service = os.path.join(work, "train-service")
    out = fleet_deaths.serve(build, None, fleet, 3, 5, service, fleet_deaths.kill_flags(died),
                             service_flags,
                             os.getpid() % 150 + 60)
    assert "12 actor kill(s)" in out, out
    compared = subprocess.run([sys.executable, os.path.join(source, "deploy", "study", "compare_runs.py"),
                               local, service], capture_output=True, text=True)
    assert compared.returncode == 0 and "policy.tagw: identical" in compared.stdout, compared.stdout
    print("training, 3 episodes with 12 actors SIGKILLed: metrics.csv, train.csv and policy.tagw "
          "those of tag_learn train with the failures")

    # A back slot that does not follow the kill's: refused at start, by name.
    bad = subprocess.run([sys.executable, os.path.join(source, "deploy", "run_local.py"), "--bin-dir", build,
                          "--config", fleet, "--episodes", "1", "--kill-actor", "3:0:20:12"] + slots,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "slot BACK 12 must follow slot 20" in bad.stderr, bad.stderr
    bad = subprocess.run([os.path.join(build, "services", "envsim", "envsim_node"), "--config", fleet,
                          "--profile", os.path.join(source, "deploy", "qos", "local.xml"), "--fault", "3:0:20:12"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and "its back slot must follow its slot 20" in bad.stdout + bad.stderr, \
        bad.stdout + bad.stderr
    print("a back slot before its kill refused by the launcher and by envsim_node, by name")
    # --agents must agree with the configuration (its default comes from it).
    bad = subprocess.run([sys.executable, os.path.join(source, "deploy", "run_local.py"), "--config", fleet,
                          "--agents", "4", "--episodes", "1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--agents 4 but the configuration's uav.count is 16" in bad.stderr, bad.stderr
    print("--agents 4 with a 16-UAV configuration refused by name")
finally:
    shutil.rmtree(work, ignore_errors=True)
