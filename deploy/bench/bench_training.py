#!/usr/bin/python3
"""Training speed of two builds, or of one build with and without a watcher,
in the same run on the same machine (interleaved, so the machine's drift
falls on every variant alike).

    deploy/bench/bench_training.py --old BIN_DIR --new BIN_DIR [--runs 3] [--episodes 64]
                             [--envs 8] [--modes inprocess,distributed]
    deploy/bench/bench_training.py --new BIN_DIR --monitor [--runs 5] [--episodes 64]

ms/episode is the steady state of a run: from the end of its first iteration
to the end of its last (metrics.csv's wall_time_s), divided by the episodes
in between, so process start-up and the first weights' delivery are left
out. inprocess is `tag_learn train`; distributed is deploy/run_local.py
(learner, envsim, 4 actors over DDS on loopback). Both at each build's
defaults, seed 1, urban.

--monitor compares the distributed run without the live view against the
same run with the monitor started and a page connected to it (headless
chromium, as a user's browser, started on a blank page before the run so
that its own start-up is not counted): the cost of watching.

Prints one line per run, then per variant the median ms/episode and the
ratio old / new (or watched / unwatched).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.browser import open_browser  # noqa: E402
from tagtools.runs import steady_ms_per_episode  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402


def run_once(mode, bin_dir, args, run_dir, watch=False):
    if mode == "inprocess":
        cmd = [tp.binary(bin_dir, "tag_learn"), "train", "--episodes",
               str(args.episodes), "--envs", str(args.envs), "--seed", "1", "--run-dir", run_dir,
               "--quiet", "--checkpoint-every", "1000"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return steady_ms_per_episode(run_dir, args.envs)
    cmd = [sys.executable, tp.RUN_LOCAL, "--bin-dir", bin_dir, "--episodes",
           str(args.episodes), "--envs", str(args.envs), "--seed", "1", "--run-dir", run_dir,
           "--checkpoint-every", "1000"] + (["--live", "0"] if watch else [])
    # Started before the run: chromium's start-up (about 4 CPU-seconds here)
    # is not the page's cost and must not fall in the measured window.
    browser = open_browser() if watch else None
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, shown = [], False
    try:
        for line in proc.stdout:
            lines.append(line)
            if watch and not shown and line.startswith("[launcher] live view: "):
                browser.get(line.split()[-1])
                shown = True
        proc.wait()
    finally:
        if browser:
            browser.quit()
    if proc.returncode != 0:
        raise RuntimeError(f"run_local.py exit {proc.returncode}:\n" + "".join(lines[-20:]))
    if watch and not shown:
        raise RuntimeError("the monitor never said where it listens")
    return steady_ms_per_episode(run_dir, args.envs)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--old", help="the build to compare against")
    p.add_argument("--new", required=True)
    p.add_argument("--monitor", action="store_true", help="watched against unwatched, --new only")
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--modes", default="inprocess,distributed")
    args = p.parse_args()
    if args.monitor == bool(args.old):
        p.error("give --old BIN_DIR, or --monitor (then no --old)")
    if args.episodes < 3 * args.envs:
        p.error("--episodes must be at least 3 x --envs (the first iteration is left out)")
    if args.monitor:
        variants = [("distributed", "unwatched", args.new, False),
                    ("distributed", "watched", args.new, True)]
    else:
        variants = [(m, who, b, False) for m in args.modes.split(",")
                    for who, b in (("old", args.old), ("new", args.new))]
    tmp = tempfile.mkdtemp(prefix="tag_bench_training_")
    results = {}
    try:
        for r in range(args.runs):
            order = variants if r % 2 == 0 else variants[::-1]
            for mode, who, bin_dir, watch in order:
                run_dir = os.path.join(tmp, f"{mode}-{who}-{r}")
                ms = run_once(mode, bin_dir, args, run_dir, watch)
                results.setdefault((mode, who), []).append(ms)
                print(f"run {r + 1}/{args.runs}  {mode:11s} {who:9s} {ms:7.1f} ms/episode", flush=True)
                shutil.rmtree(run_dir, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print()
    modes = sorted({m for m, _ in results}, key=lambda m: [v[0] for v in variants].index(m))
    a, b = ("unwatched", "watched") if args.monitor else ("old", "new")
    rows = []
    for m in modes:
        x, y = statistics.median(results[(m, a)]), statistics.median(results[(m, b)])
        rows.append([m, f"{x:.1f}", f"{y:.1f}", f"{x / y:.2f}"])
    print("\n".join(markdown_table(["mode", f"{a} ms/episode", f"{b} ms/episode", f"{a} / {b}"],
                                   rows)))
    print(f"\n(medians of {args.runs} runs each, {args.episodes} episodes, E = {args.envs})")


if __name__ == "__main__":
    sys.exit(main())
