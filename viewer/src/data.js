// The page's data: the JSON header written by `rodsim view` and the frames in base64 chunks of a
// few frames each (float32 or quantised), which the page reads while the browser is still parsing
// the rest: a chunk is decoded into typed-array views the first time one of its frames is shown.
// Also the per-segment fields the rods can be coloured by.

export function readMeta() {
  return JSON.parse(document.getElementById('ws-meta').textContent);
}

function decodeBase64(text) {
  if (Uint8Array.fromBase64) return Uint8Array.fromBase64(text);
  const binary = atob(text);
  const bytes = new Uint8Array(binary.length);
  for (let i = 0; i < binary.length; ++i) bytes[i] = binary.charCodeAt(i);
  return bytes;
}

// Whether the parser is done with `element`: something follows it (view.cc ends the page with
// an element after the last chunk), or the whole document is parsed.
function parsed(element) {
  return element !== null && (element.nextSibling !== null || document.readyState !== 'loading');
}

// One run's frames. positions(f) and orientations(f) fill reusable arrays: centres (x, y, z) and
// quaternions in three.js order (x, y, z, w), one per segment. numLoaded() counts the frames
// whose chunks the browser has parsed so far, from the first on.
export class RunData {
  constructor(meta, run) {
    this.numSegments = meta.num_segments;
    this.numFrames = run.num_frames;
    this.times = meta.frame_times.slice(0, run.num_frames);
    this.quantised = meta.precision === 'quantised';
    this.boxMin = meta.position_box.min;
    this.boxStep = meta.position_box.step;
    this.framesPerChunk = meta.frames_per_chunk;
    this.chunks = run.chunks.map((chunk) => ({ ...chunk, positions: null, orientations: null }));
    this.numParsedChunks = 0;
    this.contacts = run.contacts;  // per frame: [a0, b0, a1, b1, ...], or null
  }

  numLoaded() {
    while (this.numParsedChunks < this.chunks.length &&
           parsed(document.getElementById(this.chunks[this.numParsedChunks].id))) {
      ++this.numParsedChunks;
    }
    if (this.numParsedChunks === this.chunks.length) return this.numFrames;
    const next = this.chunks[this.numParsedChunks];
    return next.first_frame;
  }

  // The chunk of `frame`, decoded on first use: views onto the decoded bytes, no copies. The
  // element's text is dropped then, to free the memory.
  chunk(frame) {
    const chunk = this.chunks[Math.floor(frame / this.framesPerChunk)];
    if (!chunk.positions) {
      const element = document.getElementById(chunk.id);
      if (!parsed(element)) throw new Error(`${chunk.id}: frame ${frame} is not loaded yet`);
      const bytes = decodeBase64(element.textContent);
      if (bytes.length !== chunk.bytes) {
        throw new Error(`${chunk.id}: ${bytes.length} bytes decoded, the header says ${chunk.bytes}`);
      }
      element.textContent = '';
      const values = chunk.num_frames * this.numSegments;
      if (this.quantised) {
        chunk.orientations = new Uint32Array(bytes.buffer, bytes.byteOffset, values);
        chunk.positions = new Uint16Array(bytes.buffer, bytes.byteOffset + 4 * values, 3 * values);
      } else {
        chunk.orientations = new Float32Array(bytes.buffer, bytes.byteOffset, 4 * values);
        chunk.positions = new Float32Array(bytes.buffer, bytes.byteOffset + 16 * values, 3 * values);
      }
    }
    return chunk;
  }

  positions(frame, out = new Float32Array(3 * this.numSegments)) {
    const chunk = this.chunk(frame), raw = chunk.positions;
    const n = 3 * this.numSegments, base = (frame - chunk.first_frame) * n;
    if (!this.quantised) {
      out.set(raw.subarray(base, base + n));
      return out;
    }
    const [mx, my, mz] = this.boxMin, [sx, sy, sz] = this.boxStep;
    for (let i = 0; i < n; i += 3) {
      out[i] = mx + raw[base + i] * sx;
      out[i + 1] = my + raw[base + i + 1] * sy;
      out[i + 2] = mz + raw[base + i + 2] * sz;
    }
    return out;
  }

  orientations(frame, out = new Float32Array(4 * this.numSegments)) {
    const chunk = this.chunk(frame), raw = chunk.orientations;
    const n = this.numSegments, base = (frame - chunk.first_frame) * n;
    if (!this.quantised) {
      // Stored w, x, y, z.
      for (let s = 0, i = 4 * base; s < n; ++s, i += 4) {
        out[4 * s] = raw[i + 1]; out[4 * s + 1] = raw[i + 2];
        out[4 * s + 2] = raw[i + 3]; out[4 * s + 3] = raw[i];
      }
      return out;
    }
    // "Smallest three" (view.cc): the index of the largest of w, x, y, z in 2 bits, the other
    // three in 10 bits each over [-1/sqrt 2, 1/sqrt 2].
    const q = [0, 0, 0, 0];
    for (let s = 0; s < n; ++s) {
      const packed = raw[base + s];
      const largest = packed >>> 30;
      let sum = 0;
      for (let c = 0, shift = 20; c < 4; ++c) {
        if (c === largest) continue;
        const v = (((packed >>> shift) & 1023) / 1023 * 2 - 1) / Math.SQRT2;
        q[c] = v;
        sum += v * v;
        shift -= 10;
      }
      q[largest] = Math.sqrt(Math.max(0, 1 - sum));
      out[4 * s] = q[1]; out[4 * s + 1] = q[2]; out[4 * s + 2] = q[3]; out[4 * s + 3] = q[0];
    }
    return out;
  }
}

// What the rods can be coloured by. value(...) fills one number per segment of a frame.
export const FIELDS = {
  rod: { label: 'rod', unit: '', categorical: true },
  stretch: { label: 'stretch (length / rest length - 1)', unit: '' },
  curvature: { label: 'curvature', unit: '1/m' },
  speed: { label: 'speed', unit: 'm/s' },
};

// Per-segment values of `field` at `frame`: stretch and curvature from the distances and angles
// between neighbouring centres (rest segment length = length / segments), speed from the
// centres' displacement to the previous frame (to the next one at frame 0).
export function fieldValues(field, meta, data, frame, out, scratch) {
  const p = data.positions(frame, scratch.a);
  let q = null, dt = 1;
  if (field === 'speed' && data.numFrames > 1) {
    const other = frame > 0 ? frame - 1 : 1;
    q = data.positions(other, scratch.b);
    dt = Math.abs(data.times[frame] - data.times[other]);
  }
  for (let r = 0; r < meta.rods.length; ++r) {
    const rod = meta.rods[r], first = rod.first_segment, n = rod.segments;
    const rest = rod.length / n;
    for (let i = 0; i < n; ++i) {
      const s = first + i;
      if (field === 'rod') {
        out[s] = r;
      } else if (field === 'speed') {
        out[s] = q ? Math.hypot(p[3 * s] - q[3 * s], p[3 * s + 1] - q[3 * s + 1], p[3 * s + 2] - q[3 * s + 2]) / dt : 0;
      } else if (field === 'stretch') {
        const joint = (j) => distance(p, first + j, first + j + 1) / rest - 1;
        out[s] = n < 2 ? 0 : i === 0 ? joint(0) : i === n - 1 ? joint(n - 2) : (joint(i - 1) + joint(i)) / 2;
      } else {
        const c = Math.min(Math.max(i, 1), n - 2) + first;  // ends take their neighbour's value
        out[s] = n < 3 ? 0 : angle(p, c - 1, c, c + 1) / rest;
      }
    }
  }
  return out;
}

function distance(p, a, b) {
  return Math.hypot(p[3 * b] - p[3 * a], p[3 * b + 1] - p[3 * a + 1], p[3 * b + 2] - p[3 * a + 2]);
}

// The turning angle at centre b of the polyline a-b-c (radians).
function angle(p, a, b, c) {
  const ux = p[3 * b] - p[3 * a], uy = p[3 * b + 1] - p[3 * a + 1], uz = p[3 * b + 2] - p[3 * a + 2];
  const vx = p[3 * c] - p[3 * b], vy = p[3 * c + 1] - p[3 * b + 1], vz = p[3 * c + 2] - p[3 * b + 2];
  const cross = Math.hypot(uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx);
  return Math.atan2(cross, ux * vx + uy * vy + uz * vz);
}
