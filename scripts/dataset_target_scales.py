#!/usr/bin/env python3
"""Prints the scale of a rod data set's edge targets: the max-abs per channel over the whole set
(what the network's output normaliser divides by) against the median, over trajectories, of each
sample's own max-abs at chosen steps of a trajectory. Reads the WSROD02 format documented in
adapters/rod/data/include/rod/rod_dataset.h; standard library only.

usage: scripts/dataset_target_scales.py DATA.bin [STEP ...]   (default steps 0 1 2 5 10 20 and last)
"""
import array
import json
import statistics
import struct
import sys


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    with open(sys.argv[1], 'rb') as f:
        if f.read(8) != b'WSROD02\n':
            sys.exit(sys.argv[1] + ': not a WSROD02 rod data set')
        (length,) = struct.unpack('<Q', f.read(8))
        metadata = json.loads(f.read(length))
        blocks = metadata.get('system_blocks', False)
        couplings = metadata.get('system_couplings', False)
        steps = metadata['steps']
        (count,) = struct.unpack('<Q', f.read(8))
        per_step = {}
        overall = [0.0] * 6
        for k in range(count):
            n, m, e = struct.unpack('<iii', f.read(12))
            f.seek(4 * 14 * n + 4 * e * m + 8 * m + 4 * 6 * n, 1)  # inputs, indices, node targets
            targets = array.array('f')
            targets.frombytes(f.read(4 * 6 * m))
            channels = [max((abs(targets[6 * j + c]) for j in range(m)), default=0.0)
                        for c in range(6)]
            overall = [max(a, b) for a, b in zip(overall, channels)]
            per_step.setdefault(k % steps, []).append(channels)
            if blocks:
                f.seek(8 * 36 * m + 8 * 36 * max(m - 1, 0), 1)
                if couplings:
                    (c,) = struct.unpack('<i', f.read(4))
                    f.seek(8 * c + 8 * 36 * c, 1)
    chosen = [int(s) for s in sys.argv[2:]] or [0, 1, 2, 5, 10, 20, steps - 1]
    print('%s: %d samples, %d steps per trajectory' % (sys.argv[1], count, steps))
    print('max-abs over the set per channel (stretch x y z, bend-twist x y z):',
          ' '.join('%.2e' % x for x in overall))
    for step in chosen:
        rows = per_step.get(step, [])
        if rows:
            print('step %3d: median over trajectories of the sample max-abs:' % step,
                  ' '.join('%.2e' % statistics.median(r[c] for r in rows) for c in range(6)))


if __name__ == '__main__':
    main()
