#!/usr/bin/python3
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
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mimic_csv  # noqa: E402

STEPS = ("ms", "ms_pyramid", "ms_visibility", "ms_solve")


def run_medians(path):
    table = mimic_csv.read_stats(path)
    tracked = np.array([s == "ok" or s == "lost" for s in table["status"]]) & (table.frames > 0)
    if not tracked.any():
        raise mimic_csv.CsvError(f"{path}: no tracked frames")
    return {step: float(np.median(table[step][tracked])) for step in STEPS}, int(tracked.sum())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("stats", nargs="+", help="stats.csv of each run")
    parser.add_argument("--max-ms", type=float, help="fail when the median ms per frame exceeds this")
    args = parser.parse_args(argv)
    try:
        runs = [run_medians(p) for p in args.stats]
    except (OSError, mimic_csv.CsvError, KeyError) as e:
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
    if args.max_ms is not None and overall["ms"] > args.max_ms:
        print(f"FAIL median {overall['ms']:.2f} ms per frame > {args.max_ms} ms")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
