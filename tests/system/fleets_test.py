#!/usr/bin/python3
"""Fleets of 8 and 16 UAVs (deploy/configs/fleets/) with several failures an
episode train and run with every method: TAG-MAPPO (critic over the in-range
neighbours; and the attention actor), MLP-MAPPO, masked QMIX, K-Means. With
failure.share 0.25 and probability 1, every episode ends with 3/4 of the
fleet alive: 12 of 16, 6 of 8 (the hand count of FailureCount).

    fleets_test.py BUILD_DIR SOURCE_DIR
"""
import csv
import os
import shutil
import subprocess
import sys
import tempfile

build, source = sys.argv[1], sys.argv[2]
learn = os.path.join(build, "services", "learner", "tag_learn")
envsim = os.path.join(build, "services", "envsim", "envsim")
fleets = os.path.join(source, "deploy", "configs", "fleets")
short = ["--set", "failure.share=0.25", "--set", "failure.probability=1", "--set", "episode.slots=40",
         "--set", "failure.earliest_slot=10", "--set", "failure.latest_slot=30"]
work = tempfile.mkdtemp(prefix="fleets-")
failures = []


def check(name, folder, episodes, alive_end):
    rows = list(csv.DictReader(open(os.path.join(folder, "metrics.csv"))))
    ends = sorted({r["alive_uavs_end"] for r in rows})
    ok = len(rows) == episodes and ends == [str(alive_end)]
    print(f"{'ok  ' if ok else 'FAIL'} {name}: {len(rows)} episodes, alive at the end {ends}")
    if not ok:
        failures.append(name)


try:
    for label, method in [("tag-mappo, critic over in-range neighbours",
                           ["tag-mappo", "--ppo", "critic_neighbours=in_range"]),
                          ("tag-mappo, attention actor", ["tag-mappo", "--ppo", "actor=attention"]),
                          ("mlp-mappo", ["mlp-mappo"]), ("qmix", ["qmix"])]:
        folder = os.path.join(work, method[0] + str(len(failures)) + label[-5:].strip())
        subprocess.run([learn, "train", "--method", *method, "--scenario", "urban",
                        "--config", os.path.join(fleets, "k16.yaml"), "--episodes", "8", "--envs", "4",
                        "--run-dir", folder, "--quiet", *short], check=True, stdout=subprocess.DEVNULL)
        check(f"K_U = 16, {label}", folder, 8, 12)
        if not os.path.getsize(os.path.join(folder, "policy.tagw")):
            failures.append(label + ": no policy")
    for scenario in ("urban", "suburban", "rural"):
        folder = os.path.join(work, "kmeans-" + scenario)
        subprocess.run([envsim, "run", "--controller", "kmeans", "--scenario", scenario,
                        "--config", os.path.join(fleets, "k8.yaml"), "--episodes", "2", "--quiet",
                        "--run-dir", folder, *short], check=True, stdout=subprocess.DEVNULL)
        check(f"K_U = 8, {scenario}, K-Means", folder, 2, 6)
        with open(os.path.join(folder, "config.yaml")) as f:
            text = f.read()
        if "count: 252" not in text or "size_m: 1342" not in text:
            failures.append(scenario + ": the fleet's sizes are not in config.yaml")
    # Zero-shot at another fleet size: an attention policy trained at K_U = 4
    # flies K_U = 8; an mlp policy is refused, saying why.
    for arch in ("attention", "mlp"):
        trained = os.path.join(work, "trained-" + arch)
        subprocess.run([learn, "train", "--method", "tag-mappo", "--ppo", f"actor={arch}", "--episodes", "8",
                        "--envs", "8", "--run-dir", trained, "--quiet", *short[:4]], check=True,
                       stdout=subprocess.DEVNULL)
        folder = os.path.join(work, "zero-shot-" + arch)
        r = subprocess.run([envsim, "run", "--policy", os.path.join(trained, "policy.tagw"), "--policy-arch", arch,
                            "--method", "tag-mappo", "--config", os.path.join(fleets, "k8.yaml"),
                            "--episodes", "2", "--quiet", "--run-dir", folder, *short],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if arch == "attention":
            check("zero-shot: an attention policy of K_U = 4 at K_U = 8", folder, 2, 6)
        else:
            want = ("an mlp policy trained on a fleet of 4 UAVs (mlp-tanh:40-64-64-11) cannot fly a fleet of 8")
            ok = r.returncode != 0 and want in r.stderr
            print(f"{'ok  ' if ok else 'FAIL'} zero-shot: an mlp policy of K_U = 4 at K_U = 8 refused: "
                  f"{r.stderr.strip()[:80]}...")
            if not ok:
                failures.append("mlp zero-shot not refused")
    # Training over varied fleet sizes (4..8 flying, k4-8.yaml), then the
    # attention actor zero-shot at 12, outside the range.
    varied = os.path.join(work, "varied")
    subprocess.run([learn, "train", "--method", "tag-mappo", "--ppo", "actor=attention", "--config",
                    os.path.join(fleets, "k4-8.yaml"), "--episodes", "16", "--envs", "8", "--run-dir", varied,
                    "--quiet", "--set", "failure.mode=none", "--set", "episode.slots=40"], check=True,
                   stdout=subprocess.DEVNULL)
    sizes = sorted({int(r["alive_uavs_end"]) for r in csv.DictReader(open(os.path.join(varied, "metrics.csv")))})
    ok = len(sizes) > 1 and all(4 <= x <= 8 for x in sizes)
    print(f"{'ok  ' if ok else 'FAIL'} varied fleet sizes in training: {sizes} (within 4..8, more than one)")
    if not ok:
        failures.append("varied sizes")
    folder = os.path.join(work, "zero-shot-12")
    subprocess.run([envsim, "run", "--policy", os.path.join(varied, "policy.tagw"), "--policy-arch", "attention",
                    "--method", "tag-mappo", "--config", os.path.join(fleets, "k12.yaml"), "--episodes", "2",
                    "--quiet", "--run-dir", folder, *short], check=True, stdout=subprocess.DEVNULL)
    check("zero-shot: trained on 4..8, flown at 12 (a quarter failing: 9 left)", folder, 2, 9)
finally:
    shutil.rmtree(work, ignore_errors=True)
if failures:
    print("failed:", ", ".join(failures))
    sys.exit(1)
print("all fleet runs as counted")
