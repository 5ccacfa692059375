"""A rod stepped from Python, with a plot: the paper's bending rod (scenes/bending_rod.json) falls
under gravity; the segment centres at every tenth step are drawn as a side view into an SVG (no
plotting package needed), and the iterations per step are printed. With --trajectory the run is
also written as rodsim writes it (trajectory and summary JSON), for `rodsim view`. Run from the
build tree:
    PYTHONPATH=build/python /usr/bin/python3 examples/python/rod_from_python.py --out rod.svg \
        --trajectory rod.json && build/bin/rodsim view --trajectory rod.json --out rod.html
"""
import argparse
import pathlib

import numpy as np

import warmstart as ws

SCENES = pathlib.Path(__file__).resolve().parents[2] / "scenes"


def svg(polylines, width=640, height=400, margin=20):
    """The (x, y) polylines, scaled into one picture; later ones darker."""
    points = np.concatenate(polylines)
    low, high = points.min(axis=0), points.max(axis=0)
    scale = min((width - 2 * margin) / max(high[0] - low[0], 1e-9),
                (height - 2 * margin) / max(high[1] - low[1], 1e-9))
    lines = []
    for k, line in enumerate(polylines):
        shade = int(200 - 200 * k / max(len(polylines) - 1, 1))
        xy = " ".join(f"{margin + (x - low[0]) * scale:.1f},{height - margin - (y - low[1]) * scale:.1f}"
                      for x, y in line)
        lines.append(f'<polyline points="{xy}" fill="none" stroke="rgb({shade},{shade},255)" '
                     f'stroke-width="2"/>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}">'
            + "".join(lines) + "</svg>\n")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(SCENES / "bending_rod.json"))
    parser.add_argument("--out", default="rod_from_python.svg")
    parser.add_argument("--trajectory", help="also write the trajectory JSON (and next to it the "
                        "summary, .summary.json) of the run, as rodsim simulate writes them")
    args = parser.parse_args()
    # frame_every keeps every step's state for the trajectory (rodsim's --frame-every).
    sim = ws.rod.Simulator(args.scene, frame_every=1 if args.trajectory else None)
    positions = sim.positions  # a view: it follows the state, no copies
    shown = [positions[:, :2].copy()]
    iterations = []
    for step in range(sim.scene_steps):
        summary = sim.step()
        iterations.append(summary.num_inner_iterations)
        if (step + 1) % 10 == 0:
            shown.append(positions[:, :2].copy())
    pathlib.Path(args.out).write_text(svg(shown))
    if args.trajectory:
        sim.write_trajectory(args.trajectory)
        sim.write_summary(pathlib.Path(args.trajectory).with_suffix(".summary.json"))
    print(f"{sim.scene_steps} steps of {sim.num_segments} segments with {sim.solver_name}, "
          f"guess {sim.warm_start_name}: {sum(iterations)} inner iterations "
          f"(min {min(iterations)}, max {max(iterations)} per step); tip at "
          f"{np.array2string(positions[-1], precision=3)} m; plot in {args.out}")


if __name__ == "__main__":
    main()
