#!/usr/bin/python3
"""The attribution study's own steps (docs/results/attribution-2026-12-25/PROTOCOL.md).

    attribution.py select-plan TUNE_ROOT --tune-plan P --out PLAN.yaml
        the selection plan: for each learner of the tune plan, its search's
        two best trials (ranked by the highest rung reached, then the value
        there), as arms <learner>-t<N>
    attribution.py collect PLAN --runs-root R --out DIR
        each finished training run of PLAN (its training and every one of
        its evaluation runs complete) and each built-in controller's
        evaluation, as small files to commit: DIR/runs/<run>.evaluation.csv.gz
        (every evaluation episode), DIR/runs/<run>.slots.csv.gz (for every
        evaluation episode with failures at the last point, coverage and
        Jain's index per slot from 10 before its first failure to 30 after),
        DIR/data/<run>.{updates,episodes}.csv.gz (compact.py's curves) and
        DIR/plan.yaml; a run already collected is left as it is
    attribution.py final-plans SELECT_DIR --select-plan P --tune-plan T --out-dir D
        the final plans attribution-k16-f50 and -f0: each learner with its
        candidate of the higher mean final coverage over the selection seeds
        (from the collected selection part), the positive control at f50
    attribution.py report DIR [--out FILE.md]
        the protocol's tests from the collected files alone

A part is one plan's folder under the study's results folder, named after
the plan (attribution-k16-f50, attribution-select-k16, ...).
"""
import argparse
import json
import math
import os
import shutil
import sys

import numpy as np
import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import evaluation, seed_stats  # noqa: E402
from tagtools.methods import BASELINES, PHASES  # noqa: E402
from tagtools.runs import parse_run_name, read_csv_gz, read_rows, run_name, write_csv_gz  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

import compact  # noqa: E402  (deploy/study/compact.py)
import experiments  # noqa: E402

EVAL_COLUMNS = ["method", "scenario", "seed", "trained", "phase", "failure", "episode"] + \
    list(evaluation.METRICS)
SLOT_COLUMNS = ["episode", "phase", "first_failure_slot", "offset", "coverage", "jain", "alive_uavs"]
WINDOW = (-10, 30)  # slots around the first failure kept per episode
RECOVERY_SLOTS = 15  # the paper's "within 15 slots"
RECOVERY_SHARE = 0.9
FAMILY_ALPHA = 0.05


# ---------------------------------------------------------------- select-plan

def best_trials(tune_root, learner, count=2):
    """The `count` best trials of the learner's search, ranked by the highest
    rung each reached, then by its value there (a trial that reached the
    last rung before one pruned earlier): [(number, rung, value, settings)]."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.load_study(study_name=learner,
                              storage=f"sqlite:///{os.path.join(tune_root, 'optuna.db')}")
    ranked = []
    for t in study.trials:
        if not t.intermediate_values or "settings" not in t.user_attrs:
            continue
        rung = max(t.intermediate_values)
        ranked.append((t.number, rung, t.intermediate_values[rung], t.user_attrs["settings"]))
    return sorted(ranked, key=lambda x: (-x[1], -x[2]))[:count]


def cmd_select_plan(a):
    tune_plan = experiments.load_plan(a.tune_plan)
    arms, lines = {}, []
    learners = tune_plan["tune"]["methods"]
    if a.learners:
        wanted = [x.strip() for x in a.learners.split(",") if x.strip()]
        bad = [x for x in wanted if x not in learners]
        if bad or not wanted:
            raise ValueError(f"--learners {bad or a.learners!r}: the tune plan's are {learners}")
        learners = wanted
    for learner in learners:
        fixed = tune_plan["arms"].get(learner, {}).get("ppo", [])
        base = experiments.base_method(tune_plan, learner)
        for number, rung, value, settings in best_trials(a.tune_root, learner):
            name = f"{learner}-t{number}"
            arms[name] = {"method": base, "ppo": list(settings) + list(fixed),
                          "description": f"{learner}, trial {number} of its search "
                                         f"(objective {value:.1f} at {rung} episodes)"}
            lines.append(f"#   {name}: objective {value:.1f} at {rung} episodes")
    plan = {"name": os.path.splitext(os.path.basename(a.out))[0],
            "description": "the attribution study's selection at K_U = 16: each learner's two "
                           "best trials, 5000 episodes on the selection seeds, the tuning task",
            "methods": list(arms), "scenarios": ["urban"], "seeds": [201, 202],
            "episodes": 5000, "envs": 8, "checkpoint_every": 10,
            "config": tune_plan["config"],
            "set": [s for s in tune_plan["set"] if not s.startswith("phase.")],
            "arms": arms, "resilience": {"methods": []},
            "evaluation": {"episodes": 4, "slots": 200, "phases": list(PHASES),
                           "failures": ["none", "one"], "points": "final",
                           "failure_set": ["failure.share=0.5", "failure.staggered=true"]}}
    header = ["# Generated by deploy/study/attribution.py select-plan from the searches in",
              f"# {a.tune_root} (plan {tune_plan['name']}); the candidates:"] + lines + [
              "#   /usr/bin/python3 deploy/study/experiments.py run " + plan["name"] + " --jobs 2"]
    with open(a.out, "w") as f:
        f.write("\n".join(header) + "\n")
        yaml.safe_dump(plan, f, sort_keys=False, width=100)
    print(f"wrote {a.out}: {len(arms)} candidates")
    return 0


# ---------------------------------------------------------------- final-plans

FINAL_SEEDS = list(range(1001, 1011))
BASELINE_ENTRIES = ["kmeans", "greedy", "hover", "random"]
ARM_SETS = {"f50": ["failure.share=0.5", "failure.staggered=true"], "f0": ["failure.mode=none"]}
EVALUATION = {"episodes": 4, "slots": 200, "phases": list(PHASES), "failures": ["none", "one"],
              "failure_set": ["failure.share=0.5", "failure.staggered=true"],
              "trace_failures": True}


def picks(select_dir, select_plan):
    """{learner: (candidate arm, its settings, mean final coverage, seeds)}:
    each learner's candidate with the higher mean primary endpoint over the
    selection seeds (a candidate without every selection seed is no pick)."""
    ev, _ = load_part(select_dir)
    out = {}
    for arm, spec in select_plan["arms"].items():
        learner = arm.rsplit("-t", 1)[0]
        final = by_seed(ev, arm)
        if sorted(final) != sorted(select_plan["seeds"]):
            raise ValueError(f"{select_dir}: candidate {arm} has seeds {sorted(final)}, not "
                             f"{select_plan['seeds']}: the selection is not finished")
        score = float(np.mean(list(final.values())))
        if learner not in out or score > out[learner][2]:
            out[learner] = (arm, spec["ppo"], score, sorted(final))
    return out


def cmd_final_plans(a):
    select_plan = experiments.load_plan(a.select_plan)
    chosen = picks(a.select_dir, select_plan)
    tune_plan = experiments.load_plan(a.tune_plan)
    fixed_of = {name: arm["ppo"] for name, arm in tune_plan["arms"].items()}
    for name, sets in ARM_SETS.items():
        learners = ["tag-mappo", "tag-mappo-mean", "mlp-mappo", "mlp-mappo-as", "mlp-mappo-as-narrow"]
        missing = [x for x in learners if x not in chosen]
        if missing:
            raise ValueError(f"no pick for {missing} in {a.select_dir}")
        arms, method_ppo = {}, {}
        for learner in learners:
            arm, settings, score, _ = chosen[learner]
            searched = [x for x in settings if x not in fixed_of.get(learner, [])]
            if learner in ("tag-mappo", "mlp-mappo"):
                method_ppo[learner] = searched
            else:
                arms[learner] = {"method": experiments.base_method(tune_plan, learner),
                                 "ppo": searched + fixed_of[learner],
                                 "description": f"{tune_plan['arms'][learner]['description']}; "
                                                f"settings of {arm} (selection: {score:.3f})"}
        methods = learners.copy()
        if name == "f50":  # the positive control: tag-mappo's pick, its critic never learns
            arms["tag-mappo-frozen-critic"] = {
                "method": "tag-mappo", "ppo": method_ppo["tag-mappo"] + ["critic_lr=0"],
                "description": "the positive control: TA-GAT with critic learning rate 0"}
            methods.append("tag-mappo-frozen-critic")
        plan = {"name": f"attribution-k16-{name}",
                "description": f"the attribution study at K_U = 16, {name}: five critics "
                               "(and at f50 the positive control), each with its selected settings",
                "methods": methods + BASELINE_ENTRIES, "scenarios": ["urban"],
                "seeds": FINAL_SEEDS, "episodes": 5000, "envs": 8, "checkpoint_every": 10,
                "config": tune_plan["config"],
                "set": sets + ["reward.handoff_weight=0.0294118"],
                "method_ppo": method_ppo, "arms": arms, "resilience": {"methods": []},
                "evaluation": EVALUATION}
        out = os.path.join(a.out_dir, f"attribution-k16-{name}.yaml")
        header = [f"# Generated by deploy/study/attribution.py final-plans from the selection in",
                  f"# {a.select_dir}; the picks: " + ", ".join(
                      f"{x} {chosen[x][0]} ({chosen[x][2]:.3f})" for x in learners),
                  "# Run seed by seed (PROTOCOL.md, \"Order and resumption\"):",
                  f"#   /usr/bin/python3 deploy/study/experiments.py run attribution-k16-{name} "
                  "--jobs 2 --seeds 1001"]
        with open(out, "w") as f:
            f.write("\n".join(header) + "\n")
            yaml.safe_dump(plan, f, sort_keys=False, width=100)
        print(f"wrote {out}")
    return 0


# ---------------------------------------------------------------- collect

def is_complete(folder):
    return os.path.isfile(os.path.join(folder, "complete.json"))


def first_failure_windows(trace_rows, phase):
    """SLOT_COLUMNS rows of each episode of a trace with a failure: the
    window around the slot of its first failure (alive UAVs below the
    episode's first slot's)."""
    by_episode = {}
    for r in trace_rows:
        by_episode.setdefault(int(r["episode"]), []).append(r)
    out = []
    for episode, rows in sorted(by_episode.items()):
        rows.sort(key=lambda r: int(r["slot"]))
        start = int(rows[0]["alive_uavs"])
        f = next((int(r["slot"]) for r in rows if int(r["alive_uavs"]) < start), None)
        if f is None:
            continue
        for r in rows:
            offset = int(r["slot"]) - f
            if WINDOW[0] <= offset <= WINDOW[1]:
                out.append([episode, phase, f, offset, r["coverage"], r["jain"], r["alive_uavs"]])
    return out


def collect_run(plan, root, name, scenario, seed, out):
    """Collects one entry's run; returns what it wrote ([] if not finished
    or already collected)."""
    method = experiments.base_method(plan, name)
    ev = plan["evaluation"]
    run = run_name(name, scenario, seed)
    target = os.path.join(out, "runs", f"{run}.evaluation.csv.gz")
    if os.path.exists(target):
        return []
    train = os.path.join(root, "train", run)
    learned = method not in BASELINES
    if learned and not is_complete(train):
        return []
    pts = evaluation.points(plan["episodes"], plan["envs"], ev["snapshots"])
    if ev["points"] == "final":
        pts = pts[-1:]
    names = [n for pt in (pts if learned else [0])
             for n, _ in evaluation.runs_of_one_policy(
                 ev, "envsim", [], seed, method, "p" if learned else None, trained=pt)]
    folders = [os.path.join(root, "evaluation", run, n) for n in names]
    if not all(is_complete(f) for f in folders):
        return []
    rows, slots = [], []
    last = max(pts) if learned else 0
    for n, folder in zip(names, folders):
        trained, phase, failure = evaluation.parse_point(n)
        for r in read_rows(os.path.join(folder, "metrics.csv")):
            rows.append([name, scenario, seed, trained, phase, failure, r["episode"]] +
                        [r[m] for m in evaluation.METRICS])
        if failure != "none" and trained == last and ev.get("trace_failures"):
            trace = os.path.join(folder, "trace.csv")
            if not os.path.isfile(trace):
                raise ValueError(f"{trace}: missing, though the plan's evaluation keeps traces")
            slots += first_failure_windows(read_rows(trace), phase)
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    written = []
    if ev.get("trace_failures"):  # the per-slot windows (a selection plan keeps none)
        slots_path = os.path.join(out, "runs", f"{run}.slots.csv.gz")
        write_csv_gz(slots_path, SLOT_COLUMNS, slots)
        written.append(slots_path)
    if learned:
        os.makedirs(os.path.join(out, "data"), exist_ok=True)
        written += compact.compact_run(train, run, os.path.join(out, "data"), 50)
    write_csv_gz(target, EVAL_COLUMNS, rows)  # last: its presence marks the run collected
    return written + [target]


def cmd_collect(a):
    plan = experiments.load_plan(a.plan)
    root = os.path.join(a.runs_root, plan["name"])
    os.makedirs(a.out, exist_ok=True)
    src = a.plan if os.path.exists(a.plan) else os.path.join(experiments.tp.PLANS, a.plan + ".yaml")
    shutil.copyfile(src, os.path.join(a.out, "plan.yaml"))
    done = 0
    for scenario in plan["scenarios"]:
        for name in plan["methods"]:
            for seed in plan["seeds"]:
                written = collect_run(plan, root, name, scenario, seed, a.out)
                if written:
                    done += 1
                    print(f"collected {run_name(name, scenario, seed)}")
    print(f"{done} run(s) newly collected into {a.out}")
    return 0


# ---------------------------------------------------------------- report

def load_part(folder):
    """{(method, seed): rows} of a part's collected evaluation files, and
    {(method, seed): slot rows}."""
    ev, sl = {}, {}
    base = os.path.join(folder, "runs")
    for f in sorted(os.listdir(base)) if os.path.isdir(base) else []:
        path = os.path.join(base, f)
        if f.endswith(".evaluation.csv.gz"):
            for r in evaluation.read_csv_gz(path):
                ev.setdefault((r["method"], r["seed"]), []).append(r)
        elif f.endswith(".slots.csv.gz"):
            method, _, seed = parse_run_name(f[:-len(".slots.csv.gz")])
            sl[(method, seed)] = read_csv_gz(path)
    return ev, sl


def endpoint(rows, failure=None, point=None):
    """The mean coverage over a run's evaluation episodes at its last point
    (or at `point`), optionally of one failure setting only."""
    last = point if point is not None else max(r["trained"] for r in rows)
    keep = [r["coverage"] for r in rows
            if r["trained"] == last and (failure is None or r["failure"] == failure)]
    return float(np.mean(keep)) if keep else float("nan")


def by_seed(ev, method, **kw):
    return {s: endpoint(rows, **kw) for (m, s), rows in ev.items() if m == method}


def recovery(slot_rows):
    """(share recovered within 15 slots, median slots to 90 %, mean over
    [f+11, f+15] / pre-failure) over a run's failure episodes."""
    by_ep = {}
    for r in slot_rows:
        by_ep.setdefault((r["phase"], r["episode"]), {})[int(r["offset"])] = float(r["coverage"])
    recovered, to90, restored = [], [], []
    for cov in by_ep.values():
        pre = [cov[o] for o in range(WINDOW[0], 0) if o in cov]
        if not pre or np.mean(pre) <= 0:
            continue
        p = float(np.mean(pre))
        reach = [o for o in range(0, WINDOW[1] + 1) if o in cov and cov[o] >= RECOVERY_SHARE * p]
        recovered.append(any(1 <= o <= RECOVERY_SLOTS for o in reach))
        to90.append(reach[0] if reach else WINDOW[1])
        late = [cov[o] for o in range(11, 16) if o in cov]
        if late:
            restored.append(float(np.mean(late)) / p)
    if not recovered:
        return None
    return float(np.mean(recovered)), float(np.median(to90)), float(np.mean(restored))


CONTRASTS = [  # id, a, b, what
    ("C1", "tag-mappo", "mlp-mappo", "TA-GAT against the MLP critic"),
    ("C2", "tag-mappo", "tag-mappo-mean", "attention against a mean"),
    ("C3", "mlp-mappo-as", "mlp-mappo", "the agent-specific, normalised input"),
    ("C4", "tag-mappo", "mlp-mappo-as", "the graph critic against a well-posed MLP critic"),
    ("C5", "mlp-mappo-as", "mlp-mappo-as-narrow", "the parameter count"),
]
ARMS = {"f50": "attribution-k16-f50", "f0": "attribution-k16-f0"}
SIZES = {4: "attribution-k4-f50", 8: "attribution-k8-f50", 16: "attribution-k16-f50"}
FAMILY_SIZE = 14


def family_tests(parts):
    """The primary family's tests that have data: [(id, what, Bootstrap)]."""
    tests = []

    def pair(ev, a, b):
        x, y = by_seed(ev, a), by_seed(ev, b)
        if len(set(x) & set(y)) >= 2:
            return seed_stats.paired(x, y)
        return None

    for arm, part in ARMS.items():
        ev = parts.get(part, ({}, {}))[0]
        for cid, a, b, what in CONTRASTS:
            d = pair(ev, a, b)
            if d:
                tests.append((f"{cid}-{arm}", f"{a} − {b} ({what}), {arm}", d))
    def tag_minus_mlp(ev, **kw):
        """{seed: tag-mappo - mlp-mappo} of a part, or None with fewer than 2 common seeds."""
        x, y = by_seed(ev, "tag-mappo", **kw), by_seed(ev, "mlp-mappo", **kw)
        return seed_stats.differences(x, y) if len(set(x) & set(y)) >= 2 else None

    diffs = {arm: tag_minus_mlp(parts[p][0]) for arm, p in ARMS.items() if p in parts}
    if diffs.get("f50") and diffs.get("f0"):
        tests.append(("F1", "(tag-mappo − mlp-mappo) at f50 − at f0",
                      seed_stats.independent(diffs["f50"], diffs["f0"])))
    if diffs.get("f50"):
        ev = parts[ARMS["f50"]][0]
        tests.append(("F2", "at f50, (tag-mappo − mlp-mappo) with failures − without",
                      seed_stats.paired(tag_minus_mlp(ev, failure="one"),
                                        tag_minus_mlp(ev, failure="none"))))
    size_diff = {k: tag_minus_mlp(parts[p][0]) for k, p in SIZES.items() if p in parts}
    for sid, k in (("S1", 16), ("S2", 8)):
        if size_diff.get(k) and size_diff.get(4):
            tests.append((sid, f"(tag-mappo − mlp-mappo) at K_U = {k} − at 4, f50",
                          seed_stats.independent(size_diff[k], size_diff[4])))
    return tests


def fmt(x, digits=3):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:+.{digits}f}"


def cmd_report(a):
    parts = {}
    for name in sorted(os.listdir(a.dir)):
        folder = os.path.join(a.dir, name)
        if os.path.isdir(os.path.join(folder, "runs")):
            parts[name] = load_part(folder)
    lines = ["# The attribution study: results so far", "",
             "Made by `deploy/study/attribution.py report` from the collected files alone. "
             "The primary endpoint: a seed's mean greedy coverage over the 6 evaluation tasks at "
             "its last point ([PROTOCOL.md](PROTOCOL.md)).", ""]
    out = {"parts": {}, "family": [], "control": None}
    # Per part: each method's endpoint, seeds, plateau, recovery.
    for name, (ev, sl) in parts.items():
        methods = sorted({m for m, _ in ev})
        rows = []
        out["parts"][name] = {}
        for m in methods:
            final = by_seed(ev, m)
            seeds = sorted(final)
            cells = [m, str(len(seeds)), f"{np.mean(list(final.values())):.3f}"]
            pts = sorted({r["trained"] for (mm, _), rr in ev.items() if mm == m for r in rr})
            plateau = "-"
            if len(pts) >= 3 and len(seeds) >= 2:
                before = by_seed(ev, m, point=pts[-3])
                gain = seed_stats.paired(final, before)
                lo, hi = gain.interval()
                plateau = f"{gain.mean:+.3f} [{lo:+.3f}, {hi:+.3f}]: " + (
                    "plateaued" if hi < 0.02 else "**not plateaued**")
            cells.append(plateau)
            rec = [recovery(sl[(m, s)]) for s in seeds if (m, s) in sl]
            rec = [r for r in rec if r]
            cells.append("{:.2f} / {:.1f} / {:.2f}".format(*np.mean(rec, axis=0)) if rec else "-")
            rows.append(cells)
            out["parts"][name][m] = {"seeds": seeds, "final_coverage": final}
        lines += [f"## {name}", ""] + markdown_table(
            ["method", "seeds", "final coverage (mean)", "gain over the last 1000 episodes [95 %]",
             "recovered within 15 slots / median slots to 90 % / coverage f+11..f+15 over before"],
            rows) + [""]
    # The positive control.
    if ARMS["f50"] in parts:
        ev = parts[ARMS["f50"]][0]
        x, y = by_seed(ev, "tag-mappo"), by_seed(ev, "tag-mappo-frozen-critic")
        if len(set(x) & set(y)) >= 2:
            d = seed_stats.paired(x, y)
            lo, hi = d.interval()
            out["control"] = {"mean": d.mean, "interval": [lo, hi], "p": d.p, "n": d.n}
            lines += ["## The positive control", "",
                      f"tag-mappo − tag-mappo-frozen-critic at f50: {fmt(d.mean)} [{lo:+.3f}, {hi:+.3f}], "
                      f"p {d.p:.2g} (n = {d.n}): " +
                      ("**detected**" if d.p < 0.05 and d.mean > 0 else "**not detected**"), ""]
    # The primary family.
    tests = family_tests(parts)
    if tests:
        holm = seed_stats.holm([t[2].p for t in tests] + [1.0] * (FAMILY_SIZE - len(tests)))
        level = 1 - FAMILY_ALPHA / FAMILY_SIZE
        rows = []
        for (tid, what, d), hp in zip(tests, holm):
            lo, hi = d.interval(level)
            v = seed_stats.verdict(d.mean, hp, (lo, hi))
            rows.append([tid, what, str(d.n), f"{d.mean:+.3f}", f"[{lo:+.3f}, {hi:+.3f}]",
                         f"{d.p:.2g}", f"{hp:.2g}", v])
            out["family"].append({"id": tid, "contrast": what, "n": d.n, "mean": d.mean,
                                  "interval": [lo, hi], "p": d.p, "holm_p": hp, "verdict": v})
        lines += ["## The primary family", "",
                  f"{len(tests)} of the {FAMILY_SIZE} tests have data; Holm over all "
                  f"{FAMILY_SIZE} (a test without data yet counts as p = 1, which gives the "
                  f"others the largest Holm factors they can have); intervals at {level:.4f} "
                  f"(Bonferroni).", ""] + \
            markdown_table(["test", "contrast", "seeds", "difference", "adjusted interval", "p",
                            "Holm p", "verdict"], rows) + [""]
    text = "\n".join(lines) + "\n"
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
        with open(os.path.splitext(a.out)[0] + ".json", "w") as f:
            json.dump(out, f, indent=1, sort_keys=True, default=float)
    else:
        print(text)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("select-plan")
    s.add_argument("tune_root")
    s.add_argument("--tune-plan", required=True)
    s.add_argument("--out", required=True)
    s.add_argument("--learners", help="only these learners (comma-separated; default: the tune "
                                      "plan's): a search not finished yet is left out")
    c = sub.add_parser("collect")
    c.add_argument("plan")
    c.add_argument("--runs-root", required=True)
    c.add_argument("--out", required=True)
    fp = sub.add_parser("final-plans")
    fp.add_argument("select_dir")
    fp.add_argument("--select-plan", required=True)
    fp.add_argument("--tune-plan", required=True)
    fp.add_argument("--out-dir", required=True)
    r = sub.add_parser("report")
    r.add_argument("dir")
    r.add_argument("--out")
    a = p.parse_args()
    try:
        return {"select-plan": cmd_select_plan, "collect": cmd_collect, "final-plans": cmd_final_plans,
                "report": cmd_report}[a.command](a)
    except (ValueError, OSError, experiments.PlanError) as e:
        print(f"attribution: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
