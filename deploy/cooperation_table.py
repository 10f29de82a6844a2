#!/usr/bin/env python3
"""Runs every shipped scenario with its solo twins (--solo --deterministic), and office,
two_robots and corridor again with 20 % of the matches corrupted (initializer.corrupt_fraction),
then prints the cooperation table of docs/results.md ("Cooperation gain") as Markdown.

Usage: deploy/cooperation_table.py [--bin build/release/bin] [--out DIR] [--domain D] [--jobs N] [--reuse]
Each run gets its own DDS domain (D, D+1, ...) and folder under --out; --jobs (2) run at a time.
Uses deploy/cyclonedds/loopback.xml like every agent (CYCLONEDDS_URI unset).
"""
import argparse
import concurrent.futures
import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCENARIOS = ["office", "two_robots", "four_robots", "marker_wall", "corridor", "no_target", "turn_in_place"]
CORRUPTED = ["office", "two_robots", "corridor"]


def run(binary, scenario, out, domain, config, reuse):
    if reuse and (out / "report.json").exists():
        return json.loads((out / "report.json").read_text())
    if out.exists():
        subprocess.run(["rm", "-rf", str(out)], check=True)
    cmd = [str(binary / "parallax"), "run", str(ROOT / "deploy/scenarios" / (scenario + ".pbtxt")), "--solo",
           "--deterministic", "--domain", str(domain), "--out", str(out)]
    if config:
        cmd += ["--config", str(config)]
    with open(str(out) + ".log", "w") as log:
        subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=True)
    return json.loads((out / "report.json").read_text())


def mm(x):
    return "%.1f" % (1000 * x)


def rows(name, report):
    precision = {q.get("robot_id"): q for q in report.get("matches", {}).get("per_robot", [])}
    for c in report.get("comparisons", []):
        rid = c["robot_id"]
        q = precision.get(rid, {})
        pr = "%.1f %% (%d/%d)" % (100 * q.get("precision", 0), int(q.get("correct", 0)), int(q.get("judged", 0))) if q else "—"
        final = (mm(c["coop_final_map_depth_error_m"]) + " / " + mm(c["solo_final_map_depth_error_m"])
                 if c.get("final_map_pairs", 0) > 0 else "—")
        yield "| %s | %d | %s / %s | %s | %.3f / %.3f | %.3f / %.3f | %s | %d / %d / %d |" % (
            name, rid, mm(c["coop_paired_depth_error_m"]), mm(c["solo_paired_depth_error_m"]), final,
            c["coop_ate_m"], c["solo_ate_m"], c.get("coop_length_ratio", float("nan")),
            c.get("solo_length_ratio", float("nan")), pr, int(c.get("coop_updates_applied", 0)),
            int(c.get("coop_updates_reverted", 0)), int(c.get("coop_updates_refused", 0)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default=str(ROOT / "build/release/bin"))
    ap.add_argument("--out", default=str(ROOT / "runs/cooperation_table"))
    ap.add_argument("--domain", type=int, default=60)
    ap.add_argument("--jobs", type=int, default=2, help="runs at a time")
    ap.add_argument("--reuse", action="store_true", help="print the table of the runs already in --out")
    a = ap.parse_args()
    binary, out = pathlib.Path(a.bin), pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    corrupt = out / "corrupt.pbtxt"
    corrupt.write_text("initializer { corrupt_fraction: 0.2 }\n")
    jobs = [(s, s, None) for s in SCENARIOS] + [(s + " (20 % corrupted)", s, corrupt) for s in CORRUPTED]
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        futures = [pool.submit(run, binary, s, out / ("run%02d_%s" % (i, s)), a.domain + i, cfg, a.reuse)
                   for i, (_, s, cfg) in enumerate(jobs)]
        reports = [f.result() for f in futures]
    print("| scenario | robot | paired depth error [mm], coop / solo | final map [mm] | trajectory error [m] |"
          " path length / true | live match precision | updates applied / reverted / refused |")
    print("|---|---|---|---|---|---|---|---|")
    for (name, _, _), r in zip(jobs, reports):
        for line in rows(name, r):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
