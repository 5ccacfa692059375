#!/usr/bin/env python3
"""Draws what rodsim evaluate writes with --csv as SVG charts (standard library only).

  scripts/plots.py series IN.csv OUT.svg --title T --ylabel Y [--log] [--window K]
      per-step series (studies temporal, stability): the first column is the step, every other
      column one line; --window K plots means over K steps, --log a log10 y axis.
  scripts/plots.py pareto IN.csv OUT.svg --title T [--y max_deviation|max_violation]
      the pareto study: time per step (log x) against the error (log y), one line per solver and
      guess through its tolerances or budgets.
"""
import argparse
import csv
import math

COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2"]


def chart(lines, title, xlabel, ylabel, log_x, log_y):
    """lines: list of (name, [(x, y)]). Returns the SVG text."""
    def tx(v):
        return math.log10(v) if log_x else v

    def ty(v):
        return math.log10(v) if log_y else v

    def usable(x, y):
        return (not log_x or x > 0) and (not log_y or y > 0) and math.isfinite(x) and math.isfinite(y)

    xs = [tx(x) for _, pts in lines for x, y in pts if usable(x, y)]
    ys = [ty(y) for _, pts in lines for x, y in pts if usable(x, y)]
    x_min, x_max, y_min, y_max = min(xs), max(xs), min(ys), max(ys)
    if x_max == x_min:
        x_max = x_min + 1
    if y_max == y_min:
        y_max = y_min + 1
    pad = 0.05 * (y_max - y_min)
    y_min, y_max = y_min - pad, y_max + pad
    rows = (len(lines) + 1) // 2
    width, height, left, right, top = 820, 380 + 18 * rows, 70, 20, 40
    bottom = 70 + 18 * rows

    def px(v):
        return left + (v - x_min) / (x_max - x_min) * (width - left - right)

    def py(v):
        return top + (y_max - v) / (y_max - y_min) * (height - top - bottom)

    def label(v, log):
        return f"1e{v:.1f}" if log else f"{v:.3g}"

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{width / 2}" y="22" text-anchor="middle" font-size="14">{title}</text>']
    for k in range(6):
        v = y_min + k * (y_max - y_min) / 5
        out.append(f'<line x1="{left}" x2="{width - right}" y1="{py(v):.1f}" y2="{py(v):.1f}" '
                   f'stroke="#ddd"/>')
        out.append(f'<text x="{left - 6}" y="{py(v) + 4:.1f}" text-anchor="end">{label(v, log_y)}</text>')
        u = x_min + k * (x_max - x_min) / 5
        out.append(f'<text x="{px(u):.1f}" y="{height - bottom + 18}" text-anchor="middle">'
                   f'{label(u, log_x)}</text>')
    out.append(f'<text x="{(left + width - right) / 2}" y="{height - bottom + 36}" '
               f'text-anchor="middle">{xlabel}</text>')
    middle = (top + height - bottom) / 2
    out.append(f'<text x="16" y="{middle}" text-anchor="middle" '
               f'transform="rotate(-90 16 {middle})">{ylabel}</text>')
    out.append(f'<rect x="{left}" y="{top}" width="{width - left - right}" '
               f'height="{height - top - bottom}" fill="none" stroke="#444"/>')
    for index, (name, pts) in enumerate(lines):
        colour = COLOURS[index % len(COLOURS)]
        dash = "" if index < len(COLOURS) else ' stroke-dasharray="5,3"'
        path = " ".join(f"{px(tx(x)):.1f},{py(ty(y)):.1f}" for x, y in pts if usable(x, y))
        out.append(f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="1.5"{dash}/>')
        if log_x:  # pareto: mark the points
            for x, y in pts:
                if usable(x, y):
                    out.append(f'<circle cx="{px(tx(x)):.1f}" cy="{py(ty(y)):.1f}" r="2.5" '
                               f'fill="{colour}"/>')
        lx = left + (index % 2) * 390
        ly = height - bottom + 58 + (index // 2) * 18
        out.append(f'<line x1="{lx}" x2="{lx + 24}" y1="{ly - 4}" y2="{ly - 4}" stroke="{colour}" '
                   f'stroke-width="2"{dash}/>')
        out.append(f'<text x="{lx + 30}" y="{ly}">{name}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def series(args):
    with open(args.csv_path) as handle:
        rows = list(csv.reader(handle))
    names = rows[0][1:]
    points = {name: [] for name in names}
    for row in rows[1:]:
        for name, value in zip(names, row[1:]):
            if value != "":
                points[name].append((int(row[0]), float(value)))
    if args.window > 1:
        for name, pts in points.items():
            points[name] = [(pts[min(k + args.window, len(pts)) - 1][0],
                             sum(v for _, v in pts[k:k + args.window]) / len(pts[k:k + args.window]))
                            for k in range(0, len(pts), args.window)]
    return chart(list(points.items()), args.title, "time step", args.ylabel, False, args.log)


def pareto(args):
    lines = {}
    with open(args.csv_path) as handle:
        for row in csv.DictReader(handle):
            if row["solver"] == "direct":
                continue
            lines.setdefault(row["solver"] + " / " + row["guess"], []).append(
                (float(row["ms_per_step"]), float(row[args.y])))
    ylabel = "max deviation from the direct solver (m)" if args.y == "max_deviation" \
        else "max constraint violation"
    return chart(list(lines.items()), args.title, "ms per step", ylabel, True, True)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("kind", choices=["series", "pareto"])
    parser.add_argument("csv_path")
    parser.add_argument("svg_path")
    parser.add_argument("--title", default="")
    parser.add_argument("--ylabel", default="")
    parser.add_argument("--log", action="store_true")
    parser.add_argument("--window", type=int, default=1)
    parser.add_argument("--y", default="max_deviation", choices=["max_deviation", "max_violation"])
    args = parser.parse_args()
    svg = series(args) if args.kind == "series" else pareto(args)
    with open(args.svg_path, "w") as handle:
        handle.write(svg)


if __name__ == "__main__":
    main()
