#!/usr/bin/python3
"""The Kubernetes manifests of deploy/kubernetes, run for real with
`podman kube play` on this machine (no cluster needed): the project's image
(deploy/containers/image.py, cached within the machine), the Discovery
Server, the learner with its standby on the run folder's volume, envsim and
one pod per actor, on a network this test creates (--internal: nothing the
pods send leaves it). A short run trains to its end; actor 2's pod is
deleted mid-run (envsim asks for it at iteration 2, slot 10): its UAV must
fail and the run finish. The liveness probe's script is checked on a
running and on a stopped actor. Everything is torn down whatever happens,
and the test checks, before and after, what is there.

    kubernetes_test.py SOURCE_DIR

The manifests are played unchanged; the one value a site sets, the
ConfigMap `tag-mappo` (config.yaml: where the Discovery Server is, the
learner's and envsim's arguments), is this test's own, passed with
--configmap: podman 4.3 has no Service DNS (its dnsname plugin does not
work on internal networks), so the server gets a fixed address (--ip) and
the ConfigMap names it. With kubectl on the PATH, `kubectl kustomize` must
build the directory, and its resources must be the files played here.
"""
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from podman_tools import failer, podman  # noqa: E402

SOURCE = os.path.abspath(sys.argv[1])
KUBE = os.path.join(SOURCE, "deploy", "kubernetes")
CONTAINERS = os.path.join(SOURCE, "deploy", "containers")
IMAGE = "localhost/tag-mappo:latest"
NETWORK = f"tagk{os.getpid()}"
SUBNET_PREFIX = "10.234.7"
DISCOVERY_IP = f"{SUBNET_PREFIX}.10"
FILES = ["discovery.yaml", "learner.yaml", "envsim.yaml", "actors.yaml"]  # in start order
VOLUME = "tag-mappo-runs"  # the PersistentVolumeClaim's name: podman's named volume
EPISODES = 400
SHORT = "--set episode.slots=40 --set failure.mode=none"
TEST_CONFIG = {
    "discovery_server": f"{DISCOVERY_IP}:11811",
    "learner_args": f"--run-dir /runs/ktest --episodes {EPISODES} --envs 2 {SHORT}",
    "envsim_args": f"--envs 2 --fault 2:2:10 {SHORT}",
}
fail = failer("kubernetes_test")


def manifests():
    """{file: [its documents]} of the four workload files."""
    out = {}
    for name in FILES:
        with open(os.path.join(KUBE, name)) as f:
            out[name] = [d for d in yaml.safe_load_all(f) if d]
    return out


def pod_names(docs):
    """The pods podman makes of the manifests: a Pod's name, a Deployment's
    NAME-pod-0 (podman 4.3 plays one replica)."""
    names = []
    for d in (d for ds in docs.values() for d in ds):
        if d["kind"] == "Pod":
            names.append(d["metadata"]["name"])
        elif d["kind"] == "Deployment":
            names.append(d["metadata"]["name"] + "-pod-0")
    return names


def container(pod):
    """The container podman names POD-CONTAINER (each of our pods has one)."""
    return {"discovery-pod-0": "discovery-pod-0-server", "learner-standby": "learner-standby-learner",
            }.get(pod, f"{pod}-{pod.split('-')[0]}")


def logs(pod):
    return podman("logs", container(pod), check=False).stdout


def wait_for_log(pod, text, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if text in logs(pod):
            return
        time.sleep(0.2)
    fail(f"'{text}' did not appear in {pod}'s log within {seconds} s; its end:\n"
         + "\n".join(logs(pod).splitlines()[-15:]))


def state(pod):
    out = podman("inspect", "--format", "{{.State.Status}} {{.State.ExitCode}}", container(pod)).stdout.split()
    return out[0], int(out[1])


def wait_exited(pod, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        status, code = state(pod)
        if status in ("exited", "stopped"):
            return code
        time.sleep(0.5)
    fail(f"{pod} still {state(pod)[0]} after {seconds} s; its log's end:\n"
         + "\n".join(logs(pod).splitlines()[-15:]))


def existing_pods():
    return set(podman("pod", "ps", "--format", "{{.Name}}").stdout.split())


def leftovers(names):
    left = sorted(existing_pods() & set(names))
    if podman("network", "exists", NETWORK, check=False).returncode == 0:
        left.append("network " + NETWORK)
    if podman("volume", "exists", VOLUME, check=False).returncode == 0:
        left.append("volume " + VOLUME)
    return left


def metrics_rows(run_dir):
    path = os.path.join(run_dir, "metrics.csv")
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def check_kustomization():
    with open(os.path.join(KUBE, "kustomization.yaml")) as f:
        kust = yaml.safe_load(f)
    missing = [f for f in FILES + ["config.yaml"] if f not in kust["resources"]]
    if missing:
        fail(f"kustomization.yaml does not list {missing}")
    kubectl = shutil.which("kubectl")
    if not kubectl:
        print("kubernetes_test: no kubectl on the PATH; kustomize build not checked", flush=True)
        return
    built = subprocess.run([kubectl, "kustomize", KUBE], text=True, capture_output=True)
    if built.returncode != 0:
        fail(f"kubectl kustomize {KUBE}: {built.stderr}")
    kinds = sorted(d["kind"] for d in yaml.safe_load_all(built.stdout) if d)
    want = sorted(["Namespace", "ConfigMap", "Service", "Deployment", "PersistentVolumeClaim"] + ["Pod"] * 7)
    if kinds != want:
        fail(f"kubectl kustomize made {kinds}, expected {want}")
    print(f"kubernetes_test: kubectl kustomize builds {len(kinds)} objects: " + ", ".join(sorted(set(kinds))),
          flush=True)


def play(config_file):
    for name in FILES:
        args = ["kube", "play", "--network", NETWORK, "--configmap", config_file]
        if name == "discovery.yaml":
            args += ["--ip", DISCOVERY_IP]
        podman(*args, os.path.join(KUBE, name))
        print(f"kubernetes_test: played {name}", flush=True)


def check_run(names):
    wait_for_log("envsim", "FAULT kill-actor 2", 240)
    mount = podman("volume", "inspect", "--format", "{{.Mountpoint}}", VOLUME).stdout.strip()
    run_dir = os.path.join(mount, "ktest")
    rows_at_fault = len(metrics_rows(run_dir))
    podman("pod", "rm", "-f", "-t", "0", "actor-2")
    deleted_at = time.monotonic()
    wait_for_log("envsim", "actor 2 lost liveliness", 20)
    rows_at_lapse = len(metrics_rows(run_dir))
    print(f"kubernetes_test: actor 2's pod deleted; envsim saw its UAV fail within "
          f"{time.monotonic() - deleted_at:.1f} s (episodes written: {rows_at_fault} at the fault, "
          f"{rows_at_lapse} at the lapse)", flush=True)
    code = wait_exited("learner", 600)
    if code != 0:
        fail(f"the learner exited with {code}:\n" + logs("learner")[-2000:])
    rows = metrics_rows(run_dir)
    if [int(r["episode"]) for r in rows] != list(range(EPISODES)):
        fail(f"metrics.csv episodes {[r['episode'] for r in rows][:20]}..., expected 0..{EPISODES - 1}")
    alive = [int(r["alive_uavs_end"]) for r in rows]
    # Every UAV serves until the pod is gone, UAV 2 never after: 4s, then 3s,
    # switching between the episodes written at the fault and those written
    # at the lapse plus the iteration in flight (2 environments).
    m = alive.index(3) if 3 in alive else len(alive)
    if alive != [4] * m + [3] * (EPISODES - m) or not rows_at_fault <= m <= rows_at_lapse + 2:
        fail(f"alive UAVs at each episode's end: {alive}; expected 4 in the first m, then 3, "
             f"with {rows_at_fault} <= m <= {rows_at_lapse + 2}")
    if not os.path.isfile(os.path.join(run_dir, "policy.tagw")):
        fail("no policy.tagw in the run folder")
    print(f"kubernetes_test: the run finished ({EPISODES} episodes; 4 UAVs at the end of the first "
          f"{m}, 3 in the other {EPISODES - m})", flush=True)
    wait_for_log("learner-standby", "learner: standby: the run is finished; leaving", 30)
    for pod in ("learner-standby", "envsim"):
        code = wait_exited(pod, 60)
        if code != 0:
            fail(f"{pod} exited with {code}:\n" + logs(pod)[-2000:])
    print("kubernetes_test: the standby and envsim left with exit code 0", flush=True)
    # The liveness probe's script: true for a running actor, false for a stopped one.
    probe = ["exec", "actor-0-actor", "/opt/tag/deploy/alive.sh", "actor"]
    if podman(*probe, check=False).returncode != 0:
        fail("alive.sh: a running actor reported dead")
    pid = podman("exec", "actor-0-actor", "pgrep", "-f", "/opt/tag/bin/actor ").stdout.split()[0]
    podman("exec", "actor-0-actor", "kill", "-STOP", pid)
    try:
        stopped = podman(*probe, check=False)
    finally:
        podman("exec", "actor-0-actor", "kill", "-CONT", pid)
    if stopped.returncode != 1 or "actor is stopped" not in stopped.stdout:
        fail(f"alive.sh on a stopped actor: exit {stopped.returncode}, {stopped.stdout!r}")
    print("kubernetes_test: the liveness probe passes a running actor and fails a stopped one", flush=True)
    there = leftovers(names)
    want = sorted([n for n in names if n != "actor-2"] + ["network " + NETWORK, "volume " + VOLUME])
    if sorted(there) != want:
        fail(f"before the teardown: {there}, expected {want}")
    print(f"kubernetes_test: before the teardown {len(there)} things of the run were there", flush=True)


def main():
    if os.geteuid() != 0:
        fail("needs root (podman's bridge networks)")
    check_kustomization()
    docs = manifests()
    names = pod_names(docs)
    if sorted(names) != sorted(["discovery-pod-0", "learner", "learner-standby", "envsim"] +
                               [f"actor-{k}" for k in range(4)]):
        fail(f"the manifests make the pods {names}")
    taken = sorted(existing_pods() & set(names))
    if taken or podman("volume", "exists", VOLUME, check=False).returncode == 0:
        fail(f"pods {taken} or the volume {VOLUME} exist already on this machine: not touching them")
    subprocess.run(["/usr/bin/python3", os.path.join(CONTAINERS, "image.py"), "--tag", IMAGE], check=True)
    tmp = tempfile.mkdtemp(prefix="tagk")
    config_file = os.path.join(tmp, "config.yaml")
    with open(os.path.join(KUBE, "config.yaml")) as f:
        config = yaml.safe_load(f)
    if sorted(config["data"]) != sorted(TEST_CONFIG):
        fail(f"config.yaml's keys {sorted(config['data'])} are not the test's {sorted(TEST_CONFIG)}")
    config["data"] = TEST_CONFIG
    with open(config_file, "w") as f:
        yaml.safe_dump(config, f)
    try:
        podman("network", "create", "--internal", "--subnet", f"{SUBNET_PREFIX}.0/24", NETWORK)
        play(config_file)
        check_run(names)
    finally:
        for name in reversed(FILES):
            podman("kube", "down", os.path.join(KUBE, name), check=False)
        podman("volume", "rm", "-f", VOLUME, check=False)
        podman("network", "rm", "-f", NETWORK, check=False)
        shutil.rmtree(tmp, ignore_errors=True)
    left = leftovers(names)
    if left:
        fail(f"left after the teardown: {left}")
    print("kubernetes_test: every pod, the volume and the network removed", flush=True)
    print("1 passed, 0 failed")


if __name__ == "__main__":
    main()
