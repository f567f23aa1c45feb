#!/usr/bin/env python3
"""The convergence study of docs/RESULTS.md: trains Case 1 and Case 2 with several seeds,
serially and with 2 local workers, evaluates each exported table on 100 held-out runs of
the group and the full model, and prints one Markdown row per run.

  bench/convergence_study.py --hhadp build/hhadp --out runs/study [--seeds 1,2,3,4,5]
                             [--cases case1,case2] [--workers 0,2] [--iterations 200000]
                             [--distributed-iterations 100000]

A run already in --out (its summary.json present) is not trained again. Runs one job at
a time: on a 2-core machine compare nothing that ran concurrently."""
import argparse
import csv
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CASES = {
    "case1": ("scenarios/case1.toml", "scenarios/train/case1.train.toml"),
    "case2": ("scenarios/case2.toml", "scenarios/train/case2.train.toml"),
}
PENALIZED_KN2 = 1e8  # a lateness or rule penalty is ~1e9 kN²; a whole legal trip < 1e8


def run(cmd, log):
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}; see {log}")


def curve_figures(path):
    it, obj, ma = [], [], []
    with open(path) as f:
        for row in csv.DictReader(f):
            it.append(int(row["iteration"]))
            obj.append(float(row["objective_kN2"]))
            ma.append(float(row["moving_average_kN2"]))
    n = len(obj)
    penalized_after_tenth = sum(1 for i in range(n // 10, n) if obj[i] >= PENALIZED_KN2)
    half = ma[n // 2:]
    return n, penalized_after_tenth, max(half) / ma[-1]


def evaluation(hhadp, scenario, policy, model, out):
    run([hhadp, "--quiet", "evaluate", "--scenario", scenario, "--policies", f"adp:{policy}",
         "--runs", "100", "--model", model, "--out", out, "--no-plots"], out + ".log")
    with open(os.path.join(out, "evaluation.csv")) as f:
        return next(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hhadp", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument("--cases", default="case1,case2")
    ap.add_argument("--workers", default="0,2")
    ap.add_argument("--iterations", default="200000")
    ap.add_argument("--distributed-iterations", default="100000")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    print("| case | workers | seed | paths | penalized after 10 % | max MA / final (last half) "
          "| exported | greedy legal | converged at | group: mean kN² / late / over | "
          "full: mean kN² / late / over / rules / worst margin km/h |")
    print("|---|---:|---:|---:|---:|---:|---|---|---:|---|---|")
    for workers in a.workers.split(","):
        for case in a.cases.split(","):
            scenario, config = (os.path.join(ROOT, p) for p in CASES[case])
            for seed in a.seeds.split(","):
                d = os.path.join(a.out, f"{case}_w{workers}_s{seed}")
                if not os.path.exists(os.path.join(d, "summary.json")):
                    run([a.hhadp, "--quiet", "train", "--scenario", scenario, "--config", config,
                         "--workers", workers, "--seed", seed, "--iterations",
                         a.iterations if workers == "0" else a.distributed_iterations,
                         "--no-plots", "--out", d], d + ".log")
                with open(os.path.join(d, "summary.json")) as f:
                    s = json.load(f)
                n, penalized, ma_ratio = curve_figures(os.path.join(d, "convergence.csv"))
                c = s.get("convergence", {})
                g = s["greedy"]
                legal = g["rule_violations"] == 0 and g["speed_violation_epochs"] == 0
                conv = f"{c['converged_at_path']}" if c.get("converged") else "no"
                ev = {m: evaluation(a.hhadp, scenario, d, m, d + "_eval_" + m)
                      for m in ("group", "full")}
                gm, fm = ev["group"], ev["full"]
                print(f"| {case} | {workers} | {seed} | {n} | {penalized} | {ma_ratio:.4f} | "
                      f"{s['exported_table']['source']} | {'yes' if legal else 'NO'} | {conv} | "
                      f"{float(gm['mean_objective_kN2']):.4g} / {gm['late_runs']} / "
                      f"{gm['runs_with_speed_violation']} | {float(fm['mean_objective_kN2']):.4g} / "
                      f"{fm['late_runs']} / {fm['runs_with_speed_violation']} / {fm['rule_violations']} / "
                      f"{float(fm['min_speed_margin_kmh']):.2f} |", flush=True)


if __name__ == "__main__":
    main()
