#!/usr/bin/env python3
"""Writes a copy of a rod data set without the first K steps of every trajectory (where the
projection base has little or no history, so its corrections are the data set's largest): an
experiment on the output scale (docs/learned_warm_start.md, section 9). Reads and writes the
WSROD02 format of adapters/rod/data/include/rod/rod_dataset.h; standard library only.

usage: scripts/filter_dataset_steps.py IN.bin OUT.bin K
"""
import json
import struct
import sys


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    source, target, first_step = sys.argv[1], sys.argv[2], int(sys.argv[3])
    with open(source, 'rb') as f:
        if f.read(8) != b'WSROD02\n':
            sys.exit(source + ': not a WSROD02 rod data set')
        (length,) = struct.unpack('<Q', f.read(8))
        metadata = json.loads(f.read(length))
        blocks = metadata.get('system_blocks', False)
        couplings = metadata.get('system_couplings', False)
        steps = metadata['steps']
        (count,) = struct.unpack('<Q', f.read(8))
        kept = []
        for k in range(count):
            header = f.read(12)
            n, m, e = struct.unpack('<iii', header)
            size = 4 * 14 * n + 4 * e * m + 8 * m + 4 * 6 * n + 4 * 6 * m
            if blocks:
                size += 8 * 36 * m + 8 * 36 * max(m - 1, 0)
            body = f.read(size)
            if blocks and couplings:
                count_bytes = f.read(4)
                (c,) = struct.unpack('<i', count_bytes)
                body += count_bytes + f.read(8 * c + 8 * 36 * c)
            if k % steps >= first_step:
                kept.append(header + body)
    metadata['samples'] = len(kept)
    metadata['filtered'] = 'steps %d..%d of each trajectory (scripts/filter_dataset_steps.py)' % (
        first_step, steps - 1)
    text = json.dumps(metadata).encode()
    with open(target, 'wb') as out:
        out.write(b'WSROD02\n')
        out.write(struct.pack('<Q', len(text)))
        out.write(text)
        out.write(struct.pack('<Q', len(kept)))
        for sample in kept:
            out.write(sample)
    print('%s: %d of %d samples (steps >= %d) -> %s' % (source, len(kept), count, first_step, target))


if __name__ == '__main__':
    main()
