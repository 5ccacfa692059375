#!/usr/bin/env python3
"""The table of repeated `rodsim evaluate --study heldout` runs (scripts/residual_input.sh,
scripts/outer_iterations.sh, scripts/whole_step.sh; docs/learned_warm_start.md).

usage: heldout_table.py TIMING.md [--later]

TIMING.md holds the repeats' per_step tables with `uptime` lines between them. Per tolerance and
guess: the iteration counts (exact: the same in every repeat, checked), the first guess's energy
error, the minimum guess time (noise only adds time) and the median (range) of the projection time
(guess and inference included) relative to zero's. `--later` adds the iterations of the later outer
iterations (all but the first) and their ratio to projection(4)'s. The previous and extrapolation
guesses, the Galerkin rows and the rows with zero in the later outer iterations are left out.
Standard library only.
"""
import argparse
import re
import statistics


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("timing")
    parser.add_argument("--later", action="store_true",
                        help="split the iterations into the first and the later outer iterations")
    args = parser.parse_args()
    text = open(args.timing).read()
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 13 and cells[1] == "per_step":
            rows.setdefault((cells[0], cells[2]), []).append(cells)
    loads = [float(m) for m in re.findall(r"load average: ([0-9.]+)", text)]
    print("%d repeats, load average (1 min) %.1f-%.1f\n" % (
        len(rows[next(iter(rows))]), min(loads), max(loads)))
    if args.later:
        print("| rtol | guess | CG it / step | 1st outer it | later outer it | vs zero "
              "| vs projection(4) | later vs projection(4) | energy error (1st) | guess ms (min) "
              "| projection ratio to zero (median, range) |")
        print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    else:
        print("| rtol | guess | CG it / step | 1st outer it | vs zero | vs projection(4) "
              "| energy error | guess ms (min) | projection ratio to zero (median, range) |")
        print("|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    for (rtol, label), runs in rows.items():
        if label in ("previous", "extrapolation(1)") or label.startswith("galerkin") \
                or "outer iterations: zero" in label or "+ recycled" in label:
            continue
        assert len({r[3] for r in runs}) == 1, "iterations differ between repeats: " + label
        projection = rows[(rtol, "projection(4)")][0]
        ratios = [float(r[11]) for r in runs]
        timing = "%.4f | %.2f (%.2f-%.2f)" % (min(float(r[9]) for r in runs),
                                             statistics.median(ratios), min(ratios), max(ratios))
        if args.later:
            total, first = float(runs[0][3]), float(runs[0][4])
            projection_later = float(projection[3]) - float(projection[4])
            print("| %s | %s | %.1f | %.1f | %.1f | %s | %.3f | %.3f | %s | %s |" % (
                rtol, label, total, first, total - first, runs[0][5], total / float(projection[3]),
                (total - first) / projection_later, runs[0][6], timing))
        else:
            print("| %s | %s | %s | %s | %s | %.3f | %s | %s |" % (
                rtol, label, runs[0][3], runs[0][4], runs[0][5],
                float(runs[0][3]) / float(projection[3]), runs[0][6], timing))


if __name__ == "__main__":
    main()
