"""Speed of tracker runs from their stats.csv files.

For each run: the median over its tracked frames (frame 0, the
initialisation, is left out) of the milliseconds per frame and of each step
(pyramid, visibility and point projection, solve). Then the median of those
medians over the runs, which is the figure to report. Exit status 1 when
--max-ms is given and the median exceeds it.

  for i in 1 2 3; do mimic-track build/sequences/seed_arm -o /tmp/run$i --quiet; done
  timing.py /tmp/run1/stats.csv /tmp/run2/stats.csv /tmp/run3/stats.csv
"""

import argparse
import sys

import numpy as np

from . import csv_files

STEPS = ("ms", "ms_pyramid", "ms_visibility", "ms_solve")


def run_medians(path):
    table = csv_files.read_stats(path)
    tracked = np.array([s != "skipped" for s in table["status"]]) & (table.frames > 0)
    if not tracked.any():
        raise csv_files.CsvError(f"{path}: no tracked frames")
    medians = {step: float(np.median(table[step][tracked])) for step in STEPS}
    if "latency_ms" in table.numeric and "dropped" in table.numeric:
        latency = table["latency_ms"][tracked]
        latency = latency[np.isfinite(latency)]
        if latency.size:
            medians["latency"] = (float(np.median(latency)), float(np.percentile(latency, 95)),
                                  float(np.max(latency)))
        medians["dropped"] = int(np.nansum(table["dropped"]))
        medians["handled"] = len(table)
    return medians, int(tracked.sum())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("stats", nargs="+", help="stats.csv of each run")
    parser.add_argument("--max-ms", type=float, help="fail when the median ms per frame exceeds this")
    parser.add_argument("--max-latency-ms", type=float,
                        help="fail when the median latency (capture to estimate) exceeds this")
    args = parser.parse_args(argv)
    try:
        runs = [run_medians(p) for p in args.stats]
    except (OSError, csv_files.CsvError, KeyError) as e:
        print(f"timing: error: {e}", file=sys.stderr)
        return 2
    print(f"{'run':>4} {'frames':>7} " + " ".join(f"{s:>14}" for s in STEPS))
    for i, (medians, frames) in enumerate(runs, 1):
        print(f"{i:>4} {frames:>7} " + " ".join(f"{medians[s]:>14.2f}" for s in STEPS))
    overall = {s: float(np.median([m[s] for m, _ in runs])) for s in STEPS}
    print(f"{'all':>4} {'':>7} " + " ".join(f"{overall[s]:>14.2f}" for s in STEPS))
    print(f"median ms per frame: {overall['ms']:.2f} (pyramid {overall['ms_pyramid']:.2f}, "
          f"visibility {overall['ms_visibility']:.2f}, solve {overall['ms_solve']:.2f}; "
          f"{len(runs)} runs)")
    failed = False
    for i, (medians, _) in enumerate(runs, 1):
        if "latency" in medians:
            median, p95, worst = medians["latency"]
            share = 100 * medians["dropped"] / (medians["dropped"] + medians["handled"])
            print(f"run {i}: latency median {median:.1f} ms, 95% {p95:.1f} ms, max {worst:.1f} ms; "
                  f"{medians['dropped']} frames dropped ({share:.1f} %)")
    latencies = [m["latency"][0] for m, _ in runs if "latency" in m]
    if args.max_latency_ms is not None:
        if not latencies:
            print("timing: error: --max-latency-ms: no latency_ms column", file=sys.stderr)
            return 2
        if np.median(latencies) > args.max_latency_ms:
            print(f"FAIL median latency {np.median(latencies):.1f} ms > {args.max_latency_ms} ms")
            failed = True
    if args.max_ms is not None and overall["ms"] > args.max_ms:
        print(f"FAIL median {overall['ms']:.2f} ms per frame > {args.max_ms} ms")
        failed = True
    return 1 if failed else 0

