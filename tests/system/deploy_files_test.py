#!/usr/bin/python3
"""Checks what can be checked here of the container deployment (no engine
runs on this machine): the compose file parses and its topology is the one
the namespace test runs, every service runs a role the entry point knows,
the image is built by the project's own setup script, and both generated
multi-host profiles are valid Fast DDS XML.

    deploy_files_test.py SOURCE_DIR
"""
import ipaddress
import os
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import yaml

SRC = sys.argv[1]
failures = []


checks = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    checks.append(what)
    if not cond:
        failures.append(what)


compose = yaml.safe_load(open(os.path.join(SRC, "deploy", "containers", "compose.yaml")))
services = compose["services"]
check(set(services) == {"discovery", "learner", "envsim", "actors"},
      "compose: discovery, learner, envsim and actors services")
entry = open(os.path.join(SRC, "deploy", "containers", "entry.sh")).read()
roles = set(re.findall(r"^\s+([a-z-]+)\)", entry, re.M)) | {"discovery-server"}
for name, svc in services.items():
    check(svc["command"][0] in roles, f"compose: {name} runs a known role ({svc['command'][0]})")
subnet = ipaddress.ip_network(compose["networks"]["tagnet"]["ipam"]["config"][0]["subnet"])
addrs = {n: ipaddress.ip_address(s["networks"]["tagnet"]["ipv4_address"]) for n, s in services.items()}
check(all(a in subnet for a in addrs.values()), "compose: every address is in the network")
# The network's first host address is its gateway: Docker and podman refuse
# it to a container ("requested ip ... is subnet's gateway").
check(all(a != next(subnet.hosts()) for a in addrs.values()),
      f"compose: no container is given the gateway {next(subnet.hosts())}")
check(len(set(addrs.values())) == len(addrs), "compose: every container has an address of its own")
server = services["learner"]["environment"]["TAG_DISCOVERY_SERVER"].split(":")[0]
check(ipaddress.ip_address(server) == addrs["discovery"], "compose: clients point at the discovery service")
check(services["discovery"]["command"][1] == server, "compose: the server listens on its address")
check(any("/runs" in v for v in services["learner"].get("volumes", [])), "compose: the run folder is a volume")

docker = open(os.path.join(SRC, "deploy", "containers", "Dockerfile")).read()
stages = re.split(r"^FROM ", docker, flags=re.M)[1:]
check(re.search(r"^ARG BASE=debian:12$", docker, re.M) is not None and len(stages) == 2
      and all(st.startswith("${BASE}") for st in stages),
      "Dockerfile: two stages, both on Debian 12 (or the base given)")
check("bash deploy/setup.sh services" in stages[0], "Dockerfile: the build stage builds with deploy/setup.sh")
check("bash deploy/setup.sh packages runtime" in stages[1] and "setup.sh services" not in stages[1]
      and "COPY . ." not in stages[1], "Dockerfile: the final stage has run-time packages and binaries only")
built = set(re.findall(r"/opt/tag/build/services/\w+/(\w+)", stages[1]))
check(built == {"learner", "envsim_node", "actor", "monitor"}, f"Dockerfile: the four services copied ({sorted(built)})")
check(os.access(os.path.join(SRC, "deploy", "containers", "entry.sh"), os.X_OK), "entry point is executable")
check(compose["services"]["discovery"]["build"]["dockerfile"] == "deploy/containers/Dockerfile"
      and os.path.normpath(os.path.join(SRC, "deploy", "containers",
                                        compose["services"]["discovery"]["build"]["context"])) == os.path.normpath(SRC),
      "compose: builds the Dockerfile from the repository's root")

# The Kubernetes manifests (played for real by CTest kubernetes_podman).
kube = os.path.join(SRC, "deploy", "kubernetes")
docs = [d for f in sorted(os.listdir(kube)) if f.endswith(".yaml")
        for d in yaml.safe_load_all(open(os.path.join(kube, f))) if d]
config = next(d for d in docs if d["kind"] == "ConfigMap")
alive = open(os.path.join(SRC, "deploy", "containers", "alive.sh")).read()
probed = set(re.findall(r"^\s+([a-z-]+)\) binary=", alive, re.M))
pods = {}
for d in docs:
    if d["kind"] in ("Pod", "Deployment"):
        spec = d["spec"] if d["kind"] == "Pod" else d["spec"]["template"]["spec"]
        pods[d["metadata"]["name"]] = spec
for name, spec in pods.items():
    (c,) = spec["containers"]
    role = c["args"][0]
    check(role in roles, f"kubernetes: {name} runs a known role ({role})")
    refs = [e["valueFrom"]["configMapKeyRef"] for e in c.get("env", []) if "valueFrom" in e]
    check(all(r["name"] == config["metadata"]["name"] and r["key"] in config["data"] for r in refs),
          f"kubernetes: {name} reads only keys of the ConfigMap {config['metadata']['name']}")
    probe = c.get("livenessProbe", {}).get("exec", {}).get("command", [])
    check(probe[:1] == ["/opt/tag/deploy/alive.sh"] and probe[1:] == [role] and role in probed,
          f"kubernetes: {name} has a liveness probe of its role ({probe})")
    check("requests" in c.get("resources", {}) and "memory" in c["resources"].get("limits", {}),
          f"kubernetes: {name} has resource requests and a memory limit")
    check(c["image"] == "localhost/tag-mappo:latest", f"kubernetes: {name} runs the project's image")
actors = sorted(n for n in pods if n.startswith("actor-"))
check([pods[n]["containers"][0]["args"] for n in actors] ==
      [["actor", str(k), str(len(actors))] for k in range(len(actors))],
      f"kubernetes: actor-k runs UAV k of {len(actors)}, one pod each")
check(all(pods[n]["restartPolicy"] == "Never" for n in ("learner", "learner-standby")),
      "kubernetes: no learner restarts in place (its standby takes over)")
claims = {d["metadata"]["name"] for d in docs if d["kind"] == "PersistentVolumeClaim"}
check(all(v["persistentVolumeClaim"]["claimName"] in claims
          for n in ("learner", "learner-standby") for v in pods[n]["volumes"]),
      "kubernetes: both learners mount the run folder's claim")
server = config["data"]["discovery_server"].split(":")[0]
service = next(d for d in docs if d["kind"] == "Service")
server_labels = next(d for d in docs if d["kind"] == "Deployment")["spec"]["template"]["metadata"]["labels"]
check(server == service["metadata"]["name"] and service["spec"].get("clusterIP") == "None"
      and service["spec"]["selector"].items() <= server_labels.items(),
      "kubernetes: clients find the server by its headless Service's name")
check(os.access(os.path.join(SRC, "deploy", "containers", "alive.sh"), os.X_OK)
      and "alive.sh" in docker, "alive.sh is executable and in the image")

with tempfile.TemporaryDirectory() as d:
    for args in (["--peers", "10.231.0.11,10.231.0.12,10.231.0.13"],
                 ["--discovery-server", "10.231.0.10:11811"]):
        out = os.path.join(d, "p.xml")
        rc = subprocess.run(["/usr/bin/python3", os.path.join(SRC, "deploy", "qos", "make_profile.py"),
                             *args, "-o", out]).returncode
        ok = rc == 0
        if ok:
            root = ET.parse(out).getroot()
            ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
            ok = root.find(".//f:participant[@profile_name='tag_participant']", ns) is not None
        check(ok, f"make_profile {args[0]}: valid profile with tag_participant")
    bad = subprocess.run(["/usr/bin/python3", os.path.join(SRC, "deploy", "qos", "make_profile.py"),
                          "--peers", "not-an-address", "-o", os.path.join(d, "x.xml")],
                         capture_output=True, text=True)
    check(bad.returncode != 0 and "not an IPv4 address" in bad.stderr,
          "make_profile: a bad address is refused by name")

print(f"{len(checks) - len(failures)} passed, {len(failures)} failed")
sys.exit(1 if failures else 0)
