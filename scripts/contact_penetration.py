#!/usr/bin/env python3
"""Penetrations and rod lengths over the last frames of a rodsim trajectory (docs/contacts.md).

usage: contact_penetration.py TRAJECTORY.json [--last K] [--against-rod R]

For each of the last K frames (default 10) of `rodsim simulate --trajectory`: the deepest
penetration of a segment's axis end point into the ground (relative to the segment's radius),
the deepest overlap of two segments of different rods (closest points of the axes against
r_a + r_b, relative to the smaller radius), and the relative length change of every rod against
frame 0, reported as its largest value and its 99th percentile over rods and frames. Axis points
are what the contacts constrain (docs/contacts.md, "Deviations"). `--against-rod R` counts only
the overlaps of rod R (0-based, the trajectory's order) with the others: the rods of a net or tree
cross at their junctions, which is no contact (rodsim skips such pairs; the trajectory does not
list the junctions). Standard library only.
"""
import argparse
import json
import math
import sys


def rotate(q, v):
    """Rotates v by the unit quaternion q = [w, x, y, z]."""
    w, x, y, z = q
    tx = 2 * (y * v[2] - z * v[1])
    ty = 2 * (z * v[0] - x * v[2])
    tz = 2 * (x * v[1] - y * v[0])
    return [v[0] + w * tx + (y * tz - z * ty),
            v[1] + w * ty + (z * tx - x * tz),
            v[2] + w * tz + (x * ty - y * tx)]


def closest_distance(p0, p1, q0, q1):
    """Distance between segments [p0, p1] and [q0, q1] (clamped parameters)."""
    d1 = [b - a for a, b in zip(p0, p1)]
    d2 = [b - a for a, b in zip(q0, q1)]
    r = [a - b for a, b in zip(p0, q0)]
    a = sum(c * c for c in d1)
    e = sum(c * c for c in d2)
    f = sum(x * y for x, y in zip(d2, r))
    c = sum(x * y for x, y in zip(d1, r))
    b = sum(x * y for x, y in zip(d1, d2))
    denom = a * e - b * b
    s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 1e-18 * a * e else 0.0
    t = (b * s + f) / e if e > 0 else 0.0
    if t < 0:
        t, s = 0.0, min(max(-c / a, 0.0), 1.0) if a > 0 else 0.0
    elif t > 1:
        t, s = 1.0, min(max((b - c) / a, 0.0), 1.0) if a > 0 else 0.0
    pa = [p + s * d for p, d in zip(p0, d1)]
    qb = [q + t * d for q, d in zip(q0, d2)]
    return math.dist(pa, qb)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("trajectory")
    parser.add_argument("--last", type=int, default=10)
    parser.add_argument("--against-rod", type=int, default=None, metavar="R",
                        help="only overlaps of rod R with the other rods")
    args = parser.parse_args()
    with open(args.trajectory) as f:
        data = json.load(f)
    frames, rods = data["frames"], data["rods"]
    if not frames or args.last < 1:
        sys.exit(f"{args.trajectory}: no frames to measure (or --last < 1)")
    if args.against_rod is not None and not 0 <= args.against_rod < len(rods):
        sys.exit(f"--against-rod {args.against_rod}: the trajectory has rods 0..{len(rods) - 1}")
    ground = data.get("ground")
    lengths0 = None
    ground_worst = rod_worst = 0.0
    length_changes = []
    for index, frame in enumerate(frames):
        if index != 0 and index < len(frames) - args.last:
            continue
        ends, radii, owner = [], [], []
        rod_lengths = []
        for r, rod in enumerate(rods):
            seg_length = rod["length"] / rod["segments"]
            points = []
            for x, q in zip(frame["positions"][r], frame["orientations"][r]):
                axis = rotate(q, [0.0, 0.0, 0.5 * seg_length])
                a = [c - d for c, d in zip(x, axis)]
                b = [c + d for c, d in zip(x, axis)]
                ends.append((a, b))
                radii.append(rod["radius"])
                owner.append(r)
                if not points:
                    points.append(a)
                points.append(b)
            # The polyline of rodsim's max_relative_length_change (rod::RodPolyline): the first
            # segment's start, then every segment's end, so that open joints lengthen it.
            rod_lengths.append(sum(math.dist(p, q) for p, q in zip(points, points[1:])))
        if index == 0:
            lengths0 = rod_lengths
            continue
        length_changes += [abs(l / l0 - 1) if l0 > 0 else 0.0
                           for l, l0 in zip(rod_lengths, lengths0)]
        if ground is not None:
            n, height = ground["normal"], ground["height"]
            for (a, b), radius in zip(ends, radii):
                gap = min(sum(c * m for c, m in zip(p, n)) for p in (a, b)) - height - radius
                ground_worst = max(ground_worst, -gap / radius)
        # Pairs of segments of different rods whose centres are close (a grid of cell size 2x the
        # largest reach), then the exact axis distance.
        reach = max(math.dist(a, b) / 2 + r for (a, b), r in zip(ends, radii))
        cell = 2 * reach
        grid = {}
        centres = [[(p + q) / 2 for p, q in zip(a, b)] for a, b in ends]
        for i, c in enumerate(centres):
            grid.setdefault(tuple(int(math.floor(v / cell)) for v in c), []).append(i)
        for key, members in grid.items():
            neighbours = []
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        neighbours += grid.get((key[0] + dx, key[1] + dy, key[2] + dz), [])
            for i in members:
                for j in neighbours:
                    if j <= i or owner[i] == owner[j]:
                        continue
                    if args.against_rod is not None and args.against_rod not in (owner[i], owner[j]):
                        continue
                    if math.dist(centres[i], centres[j]) > cell:
                        continue
                    d = closest_distance(ends[i][0], ends[i][1], ends[j][0], ends[j][1])
                    overlap = radii[i] + radii[j] - d
                    rod_worst = max(rod_worst, overlap / min(radii[i], radii[j]))
    length_changes.sort()
    p99 = length_changes[min(len(length_changes) - 1, int(0.99 * len(length_changes)))]
    print(f"{args.trajectory}: last {min(args.last, len(frames) - 1)} frames, t = "
          f"{frames[-min(args.last, len(frames) - 1)]['time']:.3g}..{frames[-1]['time']:.3g} s")
    print(f"  deepest ground penetration / r: {ground_worst:.3g}")
    print(f"  deepest rod-rod overlap / r:    {rod_worst:.3g}")
    print(f"  relative length change: max {length_changes[-1]:.3g}, 99th percentile {p99:.3g}")


if __name__ == "__main__":
    main()
