#!/usr/bin/python3
"""Independent reference of `envsim evaluate`, written from
docs/model.md ("Channel" to "Reward", and "One slot, deterministic") in
the model's own terms (powers in dBm, path
losses in dB), with numpy.  Used by tests to check the C++ simulator.

    spec_reference.py SNAPSHOT.json      -> prints the spec's output keys as JSON
    spec_reference.py --make-cases DIR N -> writes N random snapshots into DIR
"""
import json
import math
import sys

import numpy as np

SCENARIOS = {
    #            a      b     eta_los eta_nlos
    "urban":    (12.08, 0.11, 1.6, 23.0),
    "suburban": (9.61, 0.16, 1.0, 20.0),
    "rural":    (4.88, 0.43, 0.1, 21.0),
}
FC, C, B = 2.0e9, 3.0e8, 20e6
NOISE_DBM = -174 + 10 * math.log10(B) + 7
GBS = np.array([500.0, 500.0, 25.0])
GBS_TX_DBM, UAV_TX_DBM = 43.0, 23.0
KAPPA, D0 = 3.5, 1.0
G_MAIN, G_SIDE, THETA_B = 10.0, -10.0, 45.0
R_TH = 1e6
P0, PI, UTIP, V0, DF, RHO, S, A = 79.8563, 88.6279, 120.0, 4.03, 0.6, 1.225, 0.05, 0.503
P_COMM, P_GBS = 5.0, 20.0


def fly_power(v):
    return (P0 * (1 + 3 * v**2 / UTIP**2)
            + PI * math.sqrt(math.sqrt(1 + v**4 / (4 * V0**4)) - v**2 / (2 * V0**2))
            + 0.5 * DF * RHO * S * A * v**3)


def evaluate(snap):
    a, b, eta_los, eta_nlos = SCENARIOS[snap["scenario"]]
    users = np.array(snap["users"], dtype=float).reshape(-1, 2)
    m = len(users)
    uavs = snap["uavs"]
    k = len(uavs)
    prx_dbm = np.zeros((k + 1, m))
    # GBS: log-distance, no shadowing.
    d = np.sqrt((users[:, 0] - GBS[0])**2 + (users[:, 1] - GBS[1])**2 + GBS[2]**2)
    pl0 = 20 * math.log10(4 * math.pi * D0 * FC / C)
    prx_dbm[0] = GBS_TX_DBM + 0.0 - (pl0 + 10 * KAPPA * np.log10(d / D0))
    for j, u in enumerate(uavs):
        x, y, z = u["pos"]
        d = np.sqrt((users[:, 0] - x)**2 + (users[:, 1] - y)**2 + z**2)
        theta = np.degrees(np.arcsin(z / d))
        plos = 1 / (1 + a * np.exp(-b * (theta - a)))
        pl = plos * eta_los + (1 - plos) * eta_nlos + 20 * np.log10(4 * math.pi * FC * d / C)
        phi = 90 - theta
        g = np.where(phi <= THETA_B, G_MAIN, G_SIDE)
        prx_dbm[j + 1] = UAV_TX_DBM + g - pl
    active = np.array([True] + [bool(u["alive"]) for u in uavs])
    masked = np.where(active[:, None], prx_dbm, -np.inf)
    serving = np.argmax(masked, axis=0)  # first maximum: lowest index on ties
    prx_mw = np.where(active[:, None], 10 ** (prx_dbm / 10), 0.0)
    signal = prx_mw[serving, np.arange(m)]
    interference = prx_mw.sum(axis=0) - signal
    sinr = signal / (10 ** (NOISE_DBM / 10) + interference)
    load = np.bincount(serving, minlength=k + 1)
    rate = B / load[serving] * np.log2(1 + sinr)
    sum_rate = rate.sum()
    cov = float(np.mean(rate >= R_TH))
    jain = sum_rate**2 / (m * np.sum(rate**2) + 1e-12)
    prev = snap.get("prev_serving")
    handoffs = int(np.sum(serving != np.array(prev))) if prev is not None else 0
    fly = [fly_power(float(np.linalg.norm(u["vel"]))) if u["alive"] else 0.0 for u in uavs]
    total = sum(f + P_COMM for f, u in zip(fly, uavs) if u["alive"]) + P_GBS
    ee = sum_rate / total
    reward = (3.5 * cov + 0.1 * min(ee / 2e6, 1) + 0.5 * jain + 0.5 * min(rate.min() / R_TH, 1)
              - 0.1 * handoffs)  # the raw count (spec revised 2026-12-16)
    return {
        "serving": serving.tolist(), "sinr_db": (10 * np.log10(sinr)).tolist(),
        "rate_bps": rate.tolist(), "load": load.tolist(), "sum_rate_bps": float(sum_rate),
        "coverage": cov, "jain": float(jain), "min_rate_bps": float(rate.min()),
        "handoffs": handoffs, "uav_fly_power_w": fly, "total_power_w": float(total),
        "energy_efficiency_bps_per_w": float(ee), "reward": float(reward),
    }


def make_cases(directory, n, seed=12345):
    rng = np.random.default_rng(seed)
    names = list(SCENARIOS)
    for i in range(n):
        k = int(rng.integers(0, 7))
        m = int(rng.integers(1, 200))
        clustered = rng.random() < 0.5
        if clustered:
            centres = rng.uniform(100, 900, size=(5, 2))
            users = np.clip(centres[rng.integers(0, 5, m)] + rng.normal(0, 60, (m, 2)), 0, 1000)
        else:
            users = rng.uniform(0, 1000, (m, 2))
        uavs = [{"pos": [float(rng.uniform(0, 1000)), float(rng.uniform(0, 1000)),
                         float(rng.uniform(80, 120))],
                 "vel": rng.normal(0, 10, 3).tolist(),
                 "alive": bool(rng.random() < 0.8)} for _ in range(k)]
        snap = {"scenario": names[i % 3], "uavs": uavs, "users": users.tolist()}
        if rng.random() < 0.6:
            snap["prev_serving"] = rng.integers(0, k + 1, m).tolist()
        with open(f"{directory}/case{i:03d}.json", "w") as f:
            json.dump(snap, f)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--make-cases":
        make_cases(sys.argv[2], int(sys.argv[3]))
    elif len(sys.argv) == 2:
        with open(sys.argv[1]) as f:
            print(json.dumps(evaluate(json.load(f))))
    else:
        sys.exit(__doc__)
