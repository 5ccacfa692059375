#!/usr/bin/env python3
"""Tables of scripts/pile_scaling.sh from its runs' summaries (docs/contacts.md, "Pile scaling").

usage: pile_scaling.py OUT_DIR LABEL [LABEL ...]

For each LABEL, OUT_DIR holds LABEL.json (the rodsim summary), LABEL.time (`/usr/bin/time -f
"%e %U"`: wall and user seconds of the whole run, output included) and LABEL.pen (contact_penetration.py's output).
Prints three markdown tables: the guarantees and the cost of each pile; the time per stage; and
the cost per step against the number of active contacts, over every step of every run.
"""
import json
import os
import sys

# The summary's stages (rodsim's "seconds"), without "contacts", which is detect +
# contact_projection.
STAGES = ["predict", "detect", "guess", "assemble", "solve", "contact_projection", "measure",
          "post_stabilize", "velocity"]
FRAME = 1.0 / 30.0  # the budget: 33 ms of wall time per 1/30 s of simulated time


def percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def load(out, label):
    with open(os.path.join(out, label + ".json")) as f:
        summary = json.load(f)
    with open(os.path.join(out, label + ".time")) as f:
        wall, user = (float(v) for v in f.read().split()[-2:])
    pen = {}
    with open(os.path.join(out, label + ".pen")) as f:
        for line in f:
            if ":" in line:
                key, value = line.split(":", 1)
                pen[key.strip()] = value.strip()
    return summary, wall, user, pen


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, labels = sys.argv[1], sys.argv[2:]
    runs = [(label,) + load(out, label) for label in labels]

    print("| pile | segments | steps | unconverged | mean outer it. | peak contacts | "
          "max length change | length change p99 (end) | ground pen. / r (end) | "
          "rod-rod overlap / r (end) | "
          "wall ms / step | CPU ms / step (whole run) | wall ms per 1/30 s | x the 33 ms budget |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, s, wall, user, pen in runs:
        steps, h = s["steps"], s["time_step"]
        outer = s["series"]["outer_iterations"]
        # The stepping loop's wall time (the summary's seconds.total: no scene set-up, no output).
        loop = s["seconds"]["total"]
        per_frame = loop / steps * FRAME / h * 1e3
        p99 = pen.get("relative length change", "").rsplit(" ", 1)[-1] or "-"
        print("| %s | %d | %d | %d | %.1f | %d | %.2g | %s | %s | %s | %.1f | %.1f | %.0f | %.1f |" % (
            label, s["num_segments"], steps, s["convergence"]["unconverged_steps"],
            sum(outer) / len(outer), max(s["series"]["active_contacts"]),
            max(s["max_relative_length_change"]), p99,
            pen.get("deepest ground penetration / r", "-"),
            pen.get("deepest rod-rod overlap / r", "-"), loop / steps * 1e3, user / steps * 1e3,
            per_frame, per_frame / (FRAME * 1e3)))
    print()

    print("| pile | " + " | ".join(STAGES) + " | stages' sum | stepping loop |")
    print("|---|" + "---:|" * (len(STAGES) + 2))
    for label, s, wall, user, pen in runs:
        steps = s["steps"]
        parts = [s["seconds"].get(stage, 0.0) / steps * 1e3 for stage in STAGES]
        print("| %s ms/step | " % label + " | ".join("%.2f" % p for p in parts) +
              " | %.1f | %.1f |" % (sum(parts), s["seconds"]["total"] / steps * 1e3))
    print()

    # Every step of every run, binned by its active contacts (ground and rod-rod), with the
    # stages' sum as the step's time (the run wall adds set-up and output).
    bins = [0, 1, 100, 200, 400, 800, 1600, 3200, 6400, 12800, 1 << 30]
    print("| active contacts | steps | segments | ms / step, median | ms / step, p90 | "
          "outer it. / step | us per contact and outer iteration |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for label, s, wall, user, pen in runs:
        series = s["series"]
        contacts = series["active_contacts"]
        step_ms = [1e3 * sum(series["seconds"][stage][i] for stage in STAGES
                             if stage in series["seconds"]) for i in range(len(contacts))]
        for lo, hi in zip(bins, bins[1:]):
            chosen = [i for i, c in enumerate(contacts) if lo <= c < hi]
            if not chosen:
                continue
            times = [step_ms[i] for i in chosen]
            outer = [series["outer_iterations"][i] for i in chosen]
            work = sum(contacts[i] * max(1, series["outer_iterations"][i]) for i in chosen)
            print("| %s | %d | %d (%s) | %.1f | %.1f | %.1f | %s |" % (
                "%d..%d" % (lo, hi - 1) if hi < (1 << 30) else ">= %d" % lo, len(chosen),
                s["num_segments"], label, percentile(times, 0.5), percentile(times, 0.9),
                sum(outer) / len(outer),
                "%.2f" % (1e3 * sum(times) / work) if work else "-"))


if __name__ == "__main__":
    main()
