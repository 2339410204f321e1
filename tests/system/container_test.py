#!/usr/bin/python3
"""The containers, run for real with podman: the image is built from the
project's Dockerfile on a debootstrapped Debian 12 base
(deploy/containers/image.py, cached within the machine), and the topology of
deploy/containers/compose.yaml (discovery server, learner, envsim, actors, each
at its address) is started from that file on a network this test creates.
Actor 2 is SIGKILLed inside its container mid-run: envsim must see its UAV
fail, and training must complete; envsim, then the learner, are frozen past
their DDS lease (SIGSTOP 1.5 s) mid-run: each exits 3 and its container's
entry.sh starts it afresh (the learner resuming its run); after training,
actor 1 is frozen too.

    container_test.py SOURCE_DIR

Podman is driven directly (Debian's podman-compose 1.0.3 cannot read
networks given with addresses); every container, the network and the volume
carry this run's prefix and are removed at the end, whatever happens, and
the test then checks that none is left.  The network is --internal: nothing
the containers send leaves it.
"""
import csv
import os
import subprocess
import sys
import time

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from podman_tools import failer, podman  # noqa: E402

SOURCE = os.path.abspath(sys.argv[1])
CONTAINERS = os.path.join(SOURCE, "deploy", "containers")
IMAGE = "localhost/tag-mappo:latest"
PREFIX = f"tagc{os.getpid()}"
NETWORK = PREFIX
VOLUME = f"{PREFIX}-runs"
# A short run: 400 episodes of 40 slots (long enough for two freezes and
# their restarts), 2 environments, no scripted failure; envsim asks for actor
# 2's death at iteration 2, slot 10.
EPISODES = 400
FROZEN_S = 1.5  # past the lease less an announcement (0.75 s), dds::kExitFrozen
OVERRIDES = {
    "learner": ({"--episodes": str(EPISODES), "--envs": "2"},
                ["--set", "episode.slots=40", "--set", "failure.mode=none"]),
    "envsim": ({"--envs": "2"},
               ["--fault", "2:2:10", "--set", "episode.slots=40", "--set", "failure.mode=none"]),
}
fail = failer("container_test")


def with_values(command, values):
    """The compose command with some options' values replaced (each must be there)."""
    command = list(command)
    for option, value in values.items():
        if option not in command:
            fail(f"compose.yaml: the command {command} has no {option}")
        command[command.index(option) + 1] = value
    return command


def logs(service):
    return podman("logs", f"{PREFIX}-{service}", check=False).stdout


def wait_for_log(service, text, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if text in logs(service):
            return
        time.sleep(0.2)
    fail(f"'{text}' did not appear in {service}'s log within {seconds} s; its end:\n"
         + "\n".join(logs(service).splitlines()[-10:]))


def state(service):
    """(status, exit code) of a service's container."""
    out = podman("inspect", "--format", "{{.State.Status}} {{.State.ExitCode}}",
                 f"{PREFIX}-{service}").stdout.split()
    return out[0], int(out[1])


def wait_exited(service, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        status, code = state(service)
        if status == "exited":
            return code
        time.sleep(0.5)
    fail(f"{service} still {state(service)[0]} after {seconds} s")


def service_pid(service, binary):
    """The PID of /opt/tag/bin/BINARY inside SERVICE's container (one must run)."""
    out = podman("exec", f"{PREFIX}-{service}", "pgrep", "-f", f"/opt/tag/bin/{binary} ",
                 check=False).stdout.split()
    if len(out) != 1:
        fail(f"{service}: {len(out)} processes of {binary} running, expected 1")
    return int(out[0])


def freeze(service, binary):
    """SIGSTOP the service's process FROZEN_S, then SIGCONT; it must exit 3 and
    entry.sh start a new one (another PID)."""
    before = service_pid(service, binary)
    podman("exec", f"{PREFIX}-{service}", "kill", "-STOP", str(before))
    time.sleep(FROZEN_S)
    podman("exec", f"{PREFIX}-{service}", "kill", "-CONT", str(before))
    wait_for_log(service, f"entry.sh: {service} was frozen past its DDS lease; starting it afresh",
                 10)
    time.sleep(0.5)  # the new process's exec
    after = service_pid(service, binary)
    if after == before:
        fail(f"{service}: still PID {before} after its freeze")
    print(f"container_test: {service} frozen {FROZEN_S} s exited and was started afresh "
          f"(PID {before} -> {after})", flush=True)


def actor_pids():
    """{agent index: PID inside the actors container} of the running actors."""
    out = podman("exec", f"{PREFIX}-actors", "pgrep", "-a", "-f", "/opt/tag/bin/actor ",
                 check=False).stdout
    pids = {}
    for line in out.splitlines():
        words = line.split()
        pids[int(words[words.index("--agent") + 1])] = int(words[0])
    return pids


def start_topology(compose):
    subnet = compose["networks"]["tagnet"]["ipam"]["config"][0]["subnet"]
    podman("network", "create", "--internal", "--subnet", subnet, NETWORK)
    podman("volume", "create", VOLUME)
    for name, service in compose["services"].items():
        values, extra = OVERRIDES.get(name, ({}, []))
        command = with_values(service["command"], values) + extra
        run = ["run", "-d", "--name", f"{PREFIX}-{name}", "--network", NETWORK,
               "--ip", service["networks"]["tagnet"]["ipv4_address"]]
        for key, value in service.get("environment", {}).items():
            run += ["-e", f"{key}={value}"]
        if "stop_signal" in service:
            run += ["--stop-signal", service["stop_signal"]]
        for volume in service.get("volumes", []):
            run += ["-v", volume.replace("runs:", f"{VOLUME}:", 1)]
        podman(*run, service["image"], *command)
        print(f"container_test: started {name} at {service['networks']['tagnet']['ipv4_address']}: "
              + " ".join(command), flush=True)


def check_run(compose):
    wait_for_log("envsim", "FAULT kill-actor 2", 240)
    before = actor_pids()
    if sorted(before) != [0, 1, 2, 3]:
        fail(f"actors running before the kill: {sorted(before)}, expected [0, 1, 2, 3]")
    podman("exec", f"{PREFIX}-actors", "kill", "-9", str(before[2]))
    killed_at = time.monotonic()
    wait_for_log("envsim", "actor 2 lost liveliness", 10)
    print(f"container_test: actor 2 (PID {before[2]} in its container) SIGKILLed; envsim saw "
          f"its UAV fail within {time.monotonic() - killed_at:.1f} s", flush=True)
    freeze("envsim", "envsim_node")
    freeze("learner", "learner")
    wait_for_log("learner", "learner: resumed at episode", 30)
    code = wait_exited("learner", 300)
    if code != 0:
        fail(f"the learner exited with {code}:\n" + logs("learner")[-2000:])
    # Read the run folder off the volume before anything is removed.
    mount = podman("volume", "inspect", "--format", "{{.Mountpoint}}", VOLUME).stdout.strip()
    command = compose["services"]["learner"]["command"]
    run_dir = os.path.join(mount, os.path.relpath(command[command.index("--run-dir") + 1], "/runs"))
    with open(os.path.join(run_dir, "metrics.csv")) as f:
        rows = list(csv.DictReader(f))
    if [int(r["episode"]) for r in rows] != list(range(EPISODES)):
        fail(f"metrics.csv episodes {[r['episode'] for r in rows]}, expected 0..{EPISODES - 1}")
    # envsim asks for the kill in episode 2 (2 environments: episodes 2 and 3
    # run together) at slot 10; the slot waits for the dead actor until its
    # 0.5 s liveliness lease ends, long before slot 40:
    # both end with 3 UAVs, and every later episode starts without UAV 2,
    # the restarted envsim's too (actor 2 never answers it).
    alive = [int(r["alive_uavs_end"]) for r in rows]
    if alive != [4, 4] + [3] * (EPISODES - 2):
        fail(f"alive UAVs at each episode's end: {alive}; expected 4, 4, then 3 in all "
             f"{EPISODES - 2} others")
    if not os.path.isfile(os.path.join(run_dir, "policy.tagw")):
        fail("no policy.tagw in the learner's run folder")
    after = actor_pids()
    if sorted(after) != [0, 1, 3]:
        fail(f"actors running after the kill: {sorted(after)}, expected [0, 1, 3]")
    print(f"container_test: training completed ({EPISODES} episodes; UAVs alive at the end: 4, 4, "
          f"then 3 in the other {EPISODES - 2}); actors 0, 1, 3 still running", flush=True)
    # Actor 1 frozen past its DDS lease (envsim, still up, drops it) exits 3
    # and entry.sh starts it afresh: a new PID, the others' unchanged.
    podman("exec", f"{PREFIX}-actors", "kill", "-STOP", str(after[1]))
    time.sleep(1.5)
    podman("exec", f"{PREFIX}-actors", "kill", "-CONT", str(after[1]))
    wait_for_log("actors", "entry.sh: actor 1 was frozen past its DDS lease; starting it afresh", 10)
    time.sleep(0.5)  # the new actor's exec
    thawed = actor_pids()
    if sorted(thawed) != [0, 1, 3] or thawed[1] == after[1] or \
            (thawed[0], thawed[3]) != (after[0], after[3]):
        fail(f"actors after actor 1's freeze: {thawed}, expected 0 and 3 as {after} and a new 1")
    print(f"container_test: actor 1 frozen 1.5 s exited and was started afresh (PID {after[1]} -> "
          f"{thawed[1]})", flush=True)
    # The rest stop on their stop signal by themselves, within podman's
    # 10 s (before the cleanup's rm -f): exit 0, not 137 (SIGKILLed).
    for name in ("envsim", "actors", "discovery"):
        if state(name)[0] == "running":
            podman("stop", "-t", "10", f"{PREFIX}-{name}")
        status, code = state(name)
        if code != 0:
            fail(f"{name} ended with exit code {code} when stopped")
    # What is there before the cleanup removes it: exactly the compose file's
    # containers, none still running, the network and the volume; so the
    # check after the cleanup, that finds none of them, can see them.
    there = sorted(leftovers())
    want = sorted([f"{PREFIX}-{n}" for n in compose["services"]] +
                  ["network " + NETWORK, "volume " + VOLUME])
    if there != want:
        fail(f"before the cleanup: {there}, expected {want}")
    running = [n for n in compose["services"] if state(n)[0] == "running"]
    if running:
        fail(f"still running before the cleanup: {running}")
    print(f"container_test: before the cleanup {len(there)} things of the run were there, "
          "every container exited", flush=True)


def leftovers():
    names = podman("ps", "-a", "--format", "{{.Names}}").stdout.split()
    left = [n for n in names if n.startswith(PREFIX + "-")]
    if podman("network", "exists", NETWORK, check=False).returncode == 0:
        left.append("network " + NETWORK)
    if podman("volume", "exists", VOLUME, check=False).returncode == 0:
        left.append("volume " + VOLUME)
    return left


def main():
    if os.geteuid() != 0:
        fail("needs root (podman's bridge networks)")
    subprocess.run(["/usr/bin/python3", os.path.join(CONTAINERS, "image.py"), "--tag", IMAGE],
                   check=True)
    size_bytes = int(podman("image", "inspect", "--format", "{{.Size}}", IMAGE).stdout)
    with open(os.path.join(CONTAINERS, "compose.yaml")) as f:
        compose = yaml.safe_load(f)
    try:
        start_topology(compose)
        check_run(compose)
    finally:
        for name in compose["services"]:
            podman("rm", "-f", "-t", "2", f"{PREFIX}-{name}", check=False)
        podman("network", "rm", "-f", NETWORK, check=False)
        podman("volume", "rm", "-f", VOLUME, check=False)
    left = leftovers()
    if left:
        fail(f"left after the cleanup: {left}")
    print(f"container_test: image {size_bytes / 1e9:.2f} GB; every container, the network and "
          "the volume removed", flush=True)
    print("1 passed, 0 failed")


if __name__ == "__main__":
    main()
