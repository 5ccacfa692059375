// One run as a three.js scene: every segment a capsule of the rod's radius and segment length,
// placed by its centre and orientation (local z = tangent) with two dark stripes along its local
// +x and -x axes, so that twist shows from every side; or, for large scenes, every segment a line
// (see DRAW_MODES); boxes around fixed segments, red beads at active contacts, and the ground
// plane with a grid (or, without a ground, a reference grid below the rods).
import * as THREE from 'three';

export const ROD_COLOURS = ['#d9622b', '#2f7fd8', '#2ea86b', '#a04fd0', '#c9a227', '#d8437f',
                            '#1aa3b8', '#7a8c1f'];
export const CONTACT_COLOUR = '#ff2020';
export const BACKGROUND = '#eef1f5';
const GROUND_COLOUR = '#a9aaa4';
const FIXED_COLOUR = '#303030';
const STRIPE_BRIGHTNESS = 0.3;  // the stripe's colour relative to the rod's
const STRIPE_HALF_WIDTH = Math.PI / 9;  // rad, around the local +x and -x axes

// Above this many segments, drawing is what playback costs: the automatic draw mode is lines,
// and as a tube each segment is an open hexagonal prism (24 vertices) with cheaper lighting and
// no multisampling instead of a capsule (about 1,000 vertices). Chosen from measure_load.mjs in
// software WebGL (docs/viewer.md): capsules take about 0.45 ms per segment and frame (0.9 s per
// frame at 2,000), prisms 0.1 to 0.4 s and lines under 0.1 s per frame at 2,500 to 20,000
// segments; the shipped scenes up to the tree's 1,008 segments keep their tubes.
export const MANY_SEGMENTS = 2000;

// How the segments are drawn: 'tubes' (capsules, or prisms above MANY_SEGMENTS), 'lines' (each
// segment a 1 px line from joint to joint, in its colour, unlit: no radius and no twist shown, a
// few vertices per segment) or 'auto' (lines above MANY_SEGMENTS, else tubes).
export const DRAW_MODES = ['auto', 'tubes', 'lines'];
export function resolveDrawMode(mode, numSegments) {
  if (mode !== 'auto') return mode;
  return numSegments > MANY_SEGMENTS ? 'lines' : 'tubes';
}

// An open hexagonal prism along z of the given radius and length: a face centred on +x and one
// on -x drawn dark (the stripes), normals pointing away from the axis so that it shades round.
function stripedPrism(radius, length) {
  const positions = [], normals = [], colours = [], indices = [];
  for (let face = 0; face < 6; ++face) {
    const centre = (face * Math.PI) / 3, brightness = face % 3 === 0 ? STRIPE_BRIGHTNESS : 1;
    const base = positions.length / 3;
    for (const a of [centre - Math.PI / 6, centre + Math.PI / 6]) {
      for (const z of [-length / 2, length / 2]) {
        positions.push(radius * Math.cos(a), radius * Math.sin(a), z);
        normals.push(Math.cos(a), Math.sin(a), 0);
        colours.push(brightness, brightness, brightness);
      }
    }
    indices.push(base, base + 2, base + 1, base + 1, base + 2, base + 3);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute('normal', new THREE.Float32BufferAttribute(normals, 3));
  geometry.setAttribute('color', new THREE.Float32BufferAttribute(colours, 3));
  geometry.setIndex(indices);
  return geometry;
}

// A segment's shape along z, of the given radius and length. Few segments: a capsule,
// non-indexed so that each triangle can carry its own colour, dark where it faces the local +x
// or -x axis (the stripes); many: stripedPrism.
function stripedSegment(radius, length, many) {
  if (many) return stripedPrism(radius, length);
  const geometry = new THREE.CapsuleGeometry(radius, length, 3, 16).rotateX(Math.PI / 2).toNonIndexed();
  const position = geometry.getAttribute('position');
  const colours = new Float32Array(position.count * 3);
  for (let t = 0; t < position.count; t += 3) {
    let x = 0, y = 0;
    for (let v = t; v < t + 3; ++v) { x += position.getX(v); y += position.getY(v); }
    const angle = Math.abs(Math.atan2(y, x));
    const inStripe = Math.hypot(x, y) > 1e-9 && (angle < STRIPE_HALF_WIDTH || angle > Math.PI - STRIPE_HALF_WIDTH);
    colours.fill(inStripe ? STRIPE_BRIGHTNESS : 1, 3 * t, 3 * t + 9);
  }
  geometry.setAttribute('color', new THREE.BufferAttribute(colours, 3));
  return geometry;
}

// A round grid spacing: 1, 2 or 5 times a power of ten, about a tenth of `extent`.
export function niceStep(extent) {
  const raw = Math.max(extent, 1e-9) / 10, power = 10 ** Math.floor(Math.log10(raw));
  const m = raw / power;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * power;
}

// The scene's up direction: the ground normal, else +y.
export function upDirection(meta) {
  return meta.ground ? new THREE.Vector3(...meta.ground.normal).normalize() : new THREE.Vector3(0, 1, 0);
}

// The box of every position of every run (from the header), grown by the largest radius.
export function sceneBox(meta) {
  const { min, step } = meta.position_box;
  const radius = meta.rods.reduce((m, r) => Math.max(m, r.radius), 0);
  const lo = new THREE.Vector3(...min).subScalar(radius);
  const hi = new THREE.Vector3(min[0] + 65535 * step[0], min[1] + 65535 * step[1], min[2] + 65535 * step[2])
    .addScalar(radius);
  return new THREE.Box3(lo, hi);
}

// The column-major 4x4 matrix of segment s (rotation from its quaternion x, y, z, w in q, then
// its centre from p) into array at offset: the same as Matrix4.compose with unit scale, without
// objects, since it runs for every segment of every frame.
function writeRigidMatrix(array, offset, p, q, s) {
  const x = q[4 * s], y = q[4 * s + 1], z = q[4 * s + 2], w = q[4 * s + 3];
  const x2 = x + x, y2 = y + y, z2 = z + z;
  const xx = x * x2, xy = x * y2, xz = x * z2, yy = y * y2, yz = y * z2, zz = z * z2;
  const wx = w * x2, wy = w * y2, wz = w * z2;
  array[offset] = 1 - (yy + zz); array[offset + 1] = xy + wz; array[offset + 2] = xz - wy; array[offset + 3] = 0;
  array[offset + 4] = xy - wz; array[offset + 5] = 1 - (xx + zz); array[offset + 6] = yz + wx; array[offset + 7] = 0;
  array[offset + 8] = xz + wy; array[offset + 9] = yz - wx; array[offset + 10] = 1 - (xx + yy); array[offset + 11] = 0;
  array[offset + 12] = p[3 * s]; array[offset + 13] = p[3 * s + 1]; array[offset + 14] = p[3 * s + 2]; array[offset + 15] = 1;
}

// The tangent (local z axis) of segment s from its quaternion x, y, z, w in q, times `scale`,
// into out[0..2]: the third column of writeRigidMatrix's rotation.
function writeTangent(out, q, s, scale) {
  const x = q[4 * s], y = q[4 * s + 1], z = q[4 * s + 2], w = q[4 * s + 3];
  out[0] = 2 * (x * z + w * y) * scale;
  out[1] = 2 * (y * z - w * x) * scale;
  out[2] = (1 - 2 * (x * x + y * y)) * scale;
}

export class RodScene {
  // `drawMode`: one of DRAW_MODES.
  constructor(meta, data, drawMode = 'auto') {
    this.meta = meta;
    this.data = data;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(BACKGROUND);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a80, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.copy(upDirection(meta)).multiplyScalar(3).add(new THREE.Vector3(1.5, 0, 2));
    this.scene.add(sun);

    const many = meta.num_segments > MANY_SEGMENTS;
    this.tubeShape = many ? 'prism' : 'capsule';
    const material = many ? new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide })
                          : new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.55, metalness: 0 });
    // One instanced mesh, so one draw call, per shape: the segments of all rods of one radius and
    // segment length; segments[i] is the segment of instance i.
    const shapes = new Map();
    meta.rods.forEach((rod) => {
      const key = `${rod.radius} ${rod.length / rod.segments}`;
      if (!shapes.has(key)) shapes.set(key, { rod, segments: [] });
      for (let i = 0; i < rod.segments; ++i) shapes.get(key).segments.push(rod.first_segment + i);
    });
    this.tubes = new THREE.Group();
    this.scene.add(this.tubes);
    this.segmentMeshes = [...shapes.values()].map(({ rod, segments }) => {
      const mesh = new THREE.InstancedMesh(stripedSegment(rod.radius, rod.length / rod.segments, many),
                                           material, segments.length);
      mesh.frustumCulled = false;  // instances move every frame; their bounds are not tracked
      mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
      mesh.setColorAt(0, new THREE.Color());  // creates the per-instance colour buffer
      this.tubes.add(mesh);
      return { mesh, segments: Int32Array.from(segments) };
    });

    // The same segments as lines, all rods in one draw call: segment s is vertices 2s and 2s + 1,
    // its two ends at half the rest segment length along the tangent (the joints when nothing
    // stretches, as the tubes are drawn), both in the segment's colour.
    this.halfLengths = new Float32Array(meta.num_segments);
    meta.rods.forEach((rod) => this.halfLengths.fill(rod.length / rod.segments / 2, rod.first_segment,
                                                     rod.first_segment + rod.segments));
    const lineGeometry = new THREE.BufferGeometry();
    lineGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(6 * meta.num_segments), 3)
      .setUsage(THREE.DynamicDrawUsage));
    lineGeometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(6 * meta.num_segments), 3)
      .setUsage(THREE.DynamicDrawUsage));
    this.lines = new THREE.LineSegments(lineGeometry, new THREE.LineBasicMaterial({ vertexColors: true }));
    this.lines.frustumCulled = false;  // the vertices move every frame; their bounds are not tracked
    this.scene.add(this.lines);
    this.tangent = new Float32Array(3);

    // Fixed segments: a dark box around each.
    this.fixed = [];
    meta.rods.forEach((rod, r) => rod.fixed_segments.forEach((i) => this.fixed.push({ rod: r, segment: rod.first_segment + i })));
    this.fixedMesh = new THREE.InstancedMesh(new THREE.BoxGeometry(1, 1, 1),
      new THREE.MeshStandardMaterial({ color: FIXED_COLOUR, roughness: 0.8 }), Math.max(1, this.fixed.length));
    this.fixedMesh.count = this.fixed.length;
    this.fixedMesh.frustumCulled = false;
    this.scene.add(this.fixedMesh);

    // Active contacts: a red bead at the touching point, half the rod's radius, so that it shows
    // between touching rods and under a rod on the ground without hiding them.
    this.rodOfSegment = new Int32Array(meta.num_segments);
    meta.rods.forEach((rod, r) => this.rodOfSegment.fill(r, rod.first_segment, rod.first_segment + rod.segments));
    const maxContacts = data.contacts ? data.contacts.reduce((m, c) => Math.max(m, c.length / 2), 1) : 1;
    this.contactMesh = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 12, 8),
      new THREE.MeshStandardMaterial({ color: CONTACT_COLOUR, roughness: 0.4, emissive: '#600000' }), maxContacts);
    this.contactMesh.count = 0;
    this.contactMesh.frustumCulled = false;
    this.scene.add(this.contactMesh);
    this.showContacts = true;

    this.addGround();
    this.positions = new Float32Array(3 * meta.num_segments);
    this.orientations = new Float32Array(4 * meta.num_segments);
    this.frame = -1;
    this.setDrawMode(drawMode);
  }

  // Shows the tubes or the lines (`mode` one of DRAW_MODES); only the shown ones are placed each
  // frame, so the others are placed again here. segmentShape says what is drawn: 'capsule',
  // 'prism' or 'line'.
  setDrawMode(mode) {
    const lines = resolveDrawMode(mode, this.meta.num_segments) === 'lines';
    this.drawMode = mode;
    this.segmentShape = lines ? 'line' : this.tubeShape;
    this.lines.visible = lines;
    this.tubes.visible = !lines;
    const frame = this.frame;
    this.frame = -1;
    if (frame >= 0) this.setFrame(frame);
  }

  // The ground (a plane with a grid) or, without one, a faint reference grid under the rods.
  addGround() {
    const meta = this.meta, box = sceneBox(meta), up = upDirection(meta);
    const size = box.getSize(new THREE.Vector3()), centre = box.getCenter(new THREE.Vector3());
    const extent = Math.max(size.x, size.y, size.z);
    this.gridStep = niceStep(extent);
    const divisions = 2 * Math.ceil(1.5 * extent / this.gridStep);
    const span = divisions * this.gridStep;
    let height;
    if (meta.ground) {
      height = meta.ground.height;
    } else {
      // Just below the lowest point of the motion along up.
      height = Math.min(...[0, 1].flatMap((i) => [0, 1].flatMap((j) => [0, 1].map((k) =>
        new THREE.Vector3(i ? box.max.x : box.min.x, j ? box.max.y : box.min.y, k ? box.max.z : box.min.z).dot(up)))));
    }
    this.groundHeight = height;
    // Centre the plane under the rods: the box centre projected onto the plane.
    const origin = centre.clone().addScaledVector(up, height - centre.dot(up));
    const rotation = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
    const grid = new THREE.GridHelper(span, divisions, meta.ground ? 0x6f706b : 0xb5bac2,
                                      meta.ground ? 0x8e8f89 : 0xd3d7dd);
    grid.quaternion.copy(rotation);
    grid.position.copy(origin).addScaledVector(up, meta.ground ? 1e-4 * extent : 0);
    this.scene.add(grid);
    if (meta.ground) {
      const plane = new THREE.Mesh(new THREE.PlaneGeometry(span, span).rotateX(-Math.PI / 2),
        new THREE.MeshStandardMaterial({ color: GROUND_COLOUR, roughness: 1, side: THREE.DoubleSide }));
      plane.quaternion.copy(rotation);
      plane.position.copy(origin);
      this.scene.add(plane);
    }
  }

  // Places every segment, marker and contact of `frame` (clamped to this run's last frame).
  setFrame(frame) {
    frame = Math.min(frame, this.data.numFrames - 1);
    if (frame === this.frame) return;
    this.frame = frame;
    const p = this.data.positions(frame, this.positions), q = this.data.orientations(frame, this.orientations);
    const matrix = new THREE.Matrix4(), quaternion = new THREE.Quaternion(), position = new THREE.Vector3();
    if (this.lines.visible) {
      const attribute = this.lines.geometry.getAttribute('position'), array = attribute.array, t = this.tangent;
      for (let s = 0; s < this.meta.num_segments; ++s) {
        writeTangent(t, q, s, this.halfLengths[s]);
        for (let k = 0; k < 3; ++k) {
          array[6 * s + k] = p[3 * s + k] - t[k];
          array[6 * s + 3 + k] = p[3 * s + k] + t[k];
        }
      }
      attribute.needsUpdate = true;
    } else {
      for (const { mesh, segments } of this.segmentMeshes) {
        const array = mesh.instanceMatrix.array;
        for (let i = 0; i < segments.length; ++i) writeRigidMatrix(array, 16 * i, p, q, segments[i]);
        mesh.instanceMatrix.needsUpdate = true;
      }
    }
    this.fixed.forEach(({ rod, segment }, k) => {
      const r = this.meta.rods[rod], l = r.length / r.segments;
      quaternion.set(q[4 * segment], q[4 * segment + 1], q[4 * segment + 2], q[4 * segment + 3]);
      position.set(p[3 * segment], p[3 * segment + 1], p[3 * segment + 2]);
      this.fixedMesh.setMatrixAt(k, matrix.compose(position, quaternion,
        new THREE.Vector3(2.6 * r.radius, 2.6 * r.radius, 1.04 * l)));
    });
    this.fixedMesh.instanceMatrix.needsUpdate = true;
    this.updateContacts();
  }

  updateContacts() {
    const list = this.data.contacts ? this.data.contacts[this.frame] : [];
    const p = this.positions, up = upDirection(this.meta), noRotation = new THREE.Quaternion();
    const matrix = new THREE.Matrix4(), at = new THREE.Vector3(), other = new THREE.Vector3();
    this.contactMesh.count = this.showContacts ? list.length / 2 : 0;
    for (let c = 0; c < this.contactMesh.count; ++c) {
      const a = list[2 * c], b = list[2 * c + 1];
      const radius = this.meta.rods[this.rodOfSegment[a]].radius;
      at.set(p[3 * a], p[3 * a + 1], p[3 * a + 2]);
      if (b < 0) {
        at.addScaledVector(up, -radius);  // where the segment touches the ground
      } else {
        at.lerp(other.set(p[3 * b], p[3 * b + 1], p[3 * b + 2]), 0.5);
      }
      const s = 0.5 * radius;
      this.contactMesh.setMatrixAt(c, matrix.compose(at, noRotation, new THREE.Vector3(s, s, s)));
    }
    this.contactMesh.instanceMatrix.needsUpdate = true;
  }

  setContactsShown(shown) {
    this.showContacts = shown;
    this.updateContacts();
  }

  // Per-segment colours: `colours` holds r, g, b (linear) per segment.
  setColours(colours) {
    for (const { mesh, segments } of this.segmentMeshes) {
      const array = mesh.instanceColor.array;
      for (let i = 0; i < segments.length; ++i) {
        const s = segments[i];
        array[3 * i] = colours[3 * s]; array[3 * i + 1] = colours[3 * s + 1]; array[3 * i + 2] = colours[3 * s + 2];
      }
      mesh.instanceColor.needsUpdate = true;
    }
    const attribute = this.lines.geometry.getAttribute('color'), array = attribute.array;
    for (let s = 0; s < this.meta.num_segments; ++s) {
      for (let k = 0; k < 3; ++k) array[6 * s + k] = array[6 * s + 3 + k] = colours[3 * s + k];  // both ends
    }
    attribute.needsUpdate = true;
  }

  // What the tests read back: the placement and the colours of what is drawn.
  drawnPlacement() {
    return this.lines.visible ? this.lines.geometry.getAttribute('position').array : this.segmentMeshes[0].mesh.instanceMatrix.array;
  }

  drawnColours() {
    return this.lines.visible ? this.lines.geometry.getAttribute('color').array : this.segmentMeshes[0].mesh.instanceColor.array;
  }

  activeContacts() {
    return this.contactMesh.count;
  }
}
