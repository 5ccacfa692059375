#!/usr/bin/env python3
"""Writes a rod pile scene of any size: crossed layers of straight rods dropped onto the ground.

The layout is scenes/rod_pile.json's, scaled: layer k (from 0) is at height 0.2 + 0.15 k m, its
rods lie along x when k is even and along z when k is odd, `--rods-per-layer` of them spread over
the rod length at equal spacing. With the defaults (5 rods per layer, 8 layers, N = 20, L = 1 m)
the rods are exactly the shipped pile's; rod_pile_resting.json's solver, friction and step count
are the defaults of the other keys. Used by scripts/pile_scaling.sh (docs/contacts.md).

  python3 scripts/make_pile.py --layers 10 --rods-per-layer 10 --length 2 --segments 40 > pile.json
"""
import argparse
import json
import sys


def positive(kind):
    def parse(text):
        value = kind(text)
        if value <= 0:
            raise argparse.ArgumentTypeError("must be > 0, got %s" % text)
        return value
    return parse


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--layers", type=positive(int), default=8)
    parser.add_argument("--rods-per-layer", type=positive(int), default=5)
    parser.add_argument("--length", type=positive(float), default=1.0, help="rod length, m")
    parser.add_argument("--segments", type=positive(int), default=20, help="segments per rod")
    parser.add_argument("--radius", type=positive(float), default=0.02, help="m")
    parser.add_argument("--young-modulus", type=positive(float), default=1e6, help="Pa")
    parser.add_argument("--friction", type=float, default=1.0, help="ground and rod-rod mu")
    parser.add_argument("--steps", type=positive(int), default=600)
    parser.add_argument("--time-step", type=positive(float), default=0.01, help="s")
    parser.add_argument("--multiplier-warm-start", default="all",
                        choices=["none", "contacts", "all"])
    args = parser.parse_args()
    if args.friction < 0:
        parser.error("--friction must be >= 0, got %g" % args.friction)
    spacing = args.length / args.rods_per_layer
    if spacing <= 2 * args.radius:
        parser.error("--rods-per-layer %d: rods %.3g m apart would overlap (radius %g m)"
                     % (args.rods_per_layer, spacing, args.radius))

    half = args.length / 2
    rods = []
    for layer in range(args.layers):
        height = round(0.2 + 0.15 * layer, 10)
        for i in range(args.rods_per_layer):
            across = round(-half + (i + 0.5) * spacing, 10)
            if layer % 2 == 0:
                origin, direction = [-half, height, across], [1, 0, 0]
            else:
                origin, direction = [across, height, -half], [0, 0, 1]
            rods.append({"shape": "straight", "segments": args.segments, "length": args.length,
                         "radius": args.radius, "young_modulus": args.young_modulus,
                         "fixed": "none", "origin": origin, "direction": direction})
    segments = args.layers * args.rods_per_layer * args.segments
    scene = {
        "description": "A rod pile from scripts/make_pile.py: %d layers of %d rods (N = %d, "
                       "L = %g m, r = %g m, E = %g Pa; %d segments), mu = %g, dropped onto the "
                       "ground." % (args.layers, args.rods_per_layer, args.segments, args.length,
                                    args.radius, args.young_modulus, segments, args.friction),
        "time_step": args.time_step,
        "steps": args.steps,
        "gravity": [0, -9.81, 0],
        "solver": {"type": "direct", "contact_projection": "coupled",
                   "multiplier_warm_start": args.multiplier_warm_start},
        "ground": {"height": 0.0, "normal": [0, 1, 0], "friction": args.friction,
                   "restitution": 0.0},
        "rod_contacts": {"friction": args.friction, "thickness_margin": 0.01, "sweeps": 4},
        "rods": rods,
    }
    json.dump(scene, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
