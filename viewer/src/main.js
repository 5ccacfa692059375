// The rodsim viewer: reads the data `rodsim view` embedded in the page, shows every run in its
// own viewport with one shared camera and clock, and drives playback, colouring and the charts.
// The script comes before the frames in the page: it starts with the header alone, draws the
// first frame as soon as the browser has parsed its chunk and lets the slider and playback reach
// further as more chunks are parsed; the hash parameters, the self-test and the report wait for
// the whole page.
// URL hash parameters (for links, reproducible pictures and the tests): frame=N|last, field=NAME,
// canvas=WxH (a fixed size of each viewport in CSS px), camera=x,y,z,tx,ty,tz (position and
// target), draw=auto|tubes|lines (how segments are drawn, rods.js), selftest=1, measure=1 (time
// ten frames of playback into the report).
import { problems } from './errors.js';
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import css from './viewer.css';
import { readMeta, RunData, FIELDS, fieldValues } from './data.js';
import { DRAW_MODES, MANY_SEGMENTS, RodScene, ROD_COLOURS, resolveDrawMode, sceneBox, upDirection } from './rods.js';
import { buildCharts, RUN_COLOURS } from './charts.js';
import { runSelfTest, writeReport } from './selftest.js';

const timing = { scriptStart: performance.now() };
const VIRIDIS = ['#440154', '#3b528b', '#21918c', '#5ec962', '#fde725'];
const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4];
const FIELD_OF_VIEW = 40;  // degrees, vertical

function html(tag, attributes = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attributes)) {
    if (k === 'text') e.textContent = v; else e.setAttribute(k, v);
  }
  e.append(...children);
  return e;
}

// Viridis at t in [0, 1] into `colour` (sRGB stops, interpolated, converted to linear).
const stops = VIRIDIS.map((hex) => new THREE.Color(hex));
function viridis(t, colour) {
  const x = Math.min(Math.max(t, 0), 1) * (stops.length - 1), i = Math.min(Math.floor(x), stops.length - 2);
  return colour.copy(stops[i]).lerp(stops[i + 1], x - i);
}

export class Viewer {
  // `size`: null to fill the window, or {width, height} of each viewport in CSS px; `drawMode`:
  // one of DRAW_MODES.
  constructor(meta, size = null, drawMode = 'auto') {
    this.meta = meta;
    this.times = meta.frame_times;
    this.numFrames = this.times.length;
    this.runs = meta.runs.map((run) => new RunData(meta, run));
    this.numLoaded = 0;  // frames whose chunks the browser has parsed, from the first on
    this.frame = 0;
    this.playing = false;
    this.speed = 1;
    this.clock = 0;  // s of simulated time while playing
    this.field = 'rod';
    this.fieldRange = {};
    this.fixedSize = size;
    this.buildPage();
    // Multisampling costs more than it shows when the rods are many and thin.
    this.renderer = new THREE.WebGLRenderer({ antialias: meta.num_segments <= MANY_SEGMENTS });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.holder.appendChild(this.renderer.domElement);
    this.scenes = this.runs.map((data) => new RodScene(meta, data, drawMode));
    this.showDrawMode(drawMode);
    timing.built = performance.now();
    this.camera = new THREE.PerspectiveCamera(FIELD_OF_VIEW, 1, 1e-3, 1e3);
    this.camera.up.copy(upDirection(meta));
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => { this.updateAxes(); this.dirty = true; });
    this.colours = new Float32Array(3 * meta.num_segments);
    this.values = new Float32Array(meta.num_segments);
    this.scratch = { a: new Float32Array(3 * meta.num_segments), b: new Float32Array(3 * meta.num_segments) };
    this.resize();
    this.resetView();
    new ResizeObserver(() => { this.resize(); if (this.numLoaded > 0) this.render(); }).observe(this.holder);
    window.addEventListener('keydown', (event) => this.onKey(event));
  }

  buildPage() {
    const meta = this.meta, runs = meta.runs;
    document.head.appendChild(html('style', { text: css }));
    const sidebar = html('div', { id: 'ws-sidebar' });
    const main = html('div', { id: 'ws-main' });
    document.body.append(sidebar, main);
    const labels = html('div', { id: 'ws-labels' });
    runs.forEach((run, i) => labels.appendChild(html('div', { style: `color:${RUN_COLOURS[i % RUN_COLOURS.length]}`, text: run.label })));
    this.holder = html('div', { id: 'ws-holder' });
    main.append(labels, this.holder);
    if (this.fixedSize) {
      main.style.flex = 'none';
      main.style.width = `${this.fixedSize.width * runs.length}px`;
      this.holder.style.flex = 'none';
      this.holder.style.height = `${this.fixedSize.height}px`;
    }

    const h = meta.time_step, duration = this.times[this.numFrames - 1];
    sidebar.append(html('h1', { text: meta.title }),
      html('div', { class: 'ws-sub', text: `${runs.length} run${runs.length > 1 ? 's' : ''}, ${meta.rods.length} rod${meta.rods.length > 1 ? 's' : ''}, ` +
        `${meta.num_segments} segments, ${this.numFrames} frames over ${duration.toFixed(3)} s (h = ${h} s` +
        `${meta.frame_every > 1 ? `, every ${meta.frame_every}th frame` : ''})` }),
      html('div', { class: 'ws-sub', text: meta.precision === 'quantised'
        ? `positions quantised to ${(1e3 * meta.position_error).toPrecision(2)} mm` : 'positions as float32' }));
    for (const run of runs.filter((r) => r.non_finite_from !== null)) {
      sidebar.append(html('div', { class: 'ws-sub', style: 'color:#b00', text: `${run.label}: not finite from t = ${run.non_finite_from} s (frames left out)` }));
    }

    // Playback.
    sidebar.append(html('h2', { text: 'Playback' }));
    this.playButton = html('button', { id: 'ws-play', text: 'Play' });
    this.playButton.addEventListener('click', () => (this.playing ? this.pause() : this.play()));
    this.slider = html('input', { id: 'ws-slider', type: 'range', min: 0, max: this.numFrames - 1, step: 1, value: 0 });
    this.slider.addEventListener('input', () => this.setFrame(Number(this.slider.value)));
    this.timeLabel = html('span', { id: 'ws-time' });
    this.loadingLabel = html('span', { id: 'ws-loading', class: 'ws-sub' });
    this.speedSelect = html('select', { id: 'ws-speed', title: 'playback speed (simulated s per s)' },
      ...SPEEDS.map((s) => html('option', { value: s, text: `${s}x` })));
    this.speedSelect.value = '1';
    this.speedSelect.addEventListener('change', () => { this.speed = Number(this.speedSelect.value); });
    const reset = html('button', { id: 'ws-reset', text: 'Reset view' });
    reset.addEventListener('click', () => this.resetView());
    sidebar.append(html('div', { class: 'ws-row' }, this.playButton, this.slider),
      html('div', { class: 'ws-row' }, this.timeLabel, this.loadingLabel),
      html('div', { class: 'ws-row' }, 'speed', this.speedSelect, reset));

    // Colouring, contacts, scale.
    sidebar.append(html('h2', { text: 'Colour and markers' }));
    this.fieldSelect = html('select', { id: 'ws-field' },
      ...Object.entries(FIELDS).map(([name, f]) => html('option', { value: name, text: f.label })));
    this.fieldSelect.addEventListener('change', () => this.setField(this.fieldSelect.value));
    this.colourBar = html('div', { id: 'ws-colourbar' });
    const contacts = html('input', { id: 'ws-contacts', type: 'checkbox' });
    contacts.checked = true;
    contacts.addEventListener('change', () => { this.scenes.forEach((s) => s.setContactsShown(contacts.checked)); this.dirty = true; });
    this.axes = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
    this.axes.setAttribute('id', 'ws-axes');
    this.axes.setAttribute('width', 64);
    this.axes.setAttribute('height', 64);
    this.scaleText = html('div', { id: 'ws-scale', class: 'ws-sub' });
    const automatic = resolveDrawMode('auto', meta.num_segments);
    this.drawSelect = html('select', { id: 'ws-draw', title: `automatic: lines above ${MANY_SEGMENTS} segments, else tubes` },
      ...DRAW_MODES.map((mode) => html('option', { value: mode, text: mode === 'auto' ? `automatic (${automatic})` : mode })));
    this.drawSelect.addEventListener('change', () => this.setDrawMode(this.drawSelect.value));
    this.drawnText = html('span', { id: 'ws-drawn', class: 'ws-sub' });
    this.legendText = html('div', { class: 'ws-sub' });
    const hasContacts = runs.some((r) => r.contacts);
    sidebar.append(this.axes, html('div', { class: 'ws-row' }, 'draw as', this.drawSelect, this.drawnText),
      html('div', { class: 'ws-row' }, 'colour by', this.fieldSelect), this.colourBar,
      html('div', { class: 'ws-row' }, contacts, html('label', { for: 'ws-contacts',
        text: hasContacts ? 'active contacts (red beads)' : 'active contacts (none in this scene)' })),
      this.legendText,
      this.scaleText);

    // Differences between runs, from positions of double precision (view.cc).
    this.differenceSpans = [];
    if (runs.length > 1) {
      sidebar.append(html('h2', { text: `Difference from ${runs[0].label}` }));
      runs.slice(1).forEach((run, k) => {
        const d = run.difference, worst = d.max.reduce((a, v, i) => (v > d.max[a] ? i : a), 0);
        const span = html('span', { class: 'ws-diff', 'data-run': k + 1 });
        const rms = html('span', { class: 'ws-diff-rms', 'data-run': k + 1 });
        this.differenceSpans.push({ run: k + 1, span, rms, d });
        sidebar.append(html('div', {}, html('b', { style: `color:${RUN_COLOURS[(k + 1) % RUN_COLOURS.length]}`, text: run.label }),
          ': max |dx| ', span, ' m, RMS ', rms, ' m at this frame'),
          html('div', { class: 'ws-sub', text: `largest over the run: ${d.max[worst].toExponential(3)} m at t = ${this.times[worst].toFixed(3)} s` }));
      });
    }

    // Charts from the summaries.
    sidebar.append(html('h2', { text: 'Per step (summary)' }));
    const charts = html('div', { id: 'ws-charts' });
    sidebar.append(charts);
    this.charts = buildCharts(charts, runs);
    sidebar.append(html('div', { class: 'ws-help', text: 'Drag: orbit. Right-drag or shift-drag: pan. Wheel: zoom. ' +
      'Space: play/pause. Left/right arrows: previous/next frame.' }));
  }

  // Tubes or lines (one of DRAW_MODES), for every run.
  setDrawMode(mode) {
    this.scenes.forEach((scene) => scene.setDrawMode(mode));
    this.showDrawMode(mode);
    this.dirty = true;
  }

  showDrawMode(mode) {
    const shape = this.scenes[0].segmentShape;
    this.drawSelect.value = mode;
    this.drawnText.textContent = shape === 'line' ? 'lines: 1 px, no radius or twist' : `${shape}s`;
    this.legendText.textContent = shape === 'line' ? 'dark boxes: fixed segments'
      : 'dark boxes: fixed segments; dark stripes: the segments\' local +x and -x axes (twist)';
  }

  resize() {
    const width = Math.max(1, this.holder.clientWidth), height = Math.max(1, this.holder.clientHeight);
    this.renderer.setSize(width, height);
    this.viewportWidth = Math.floor(width / this.runs.length);
    this.camera.aspect = this.viewportWidth / height;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // The camera looks at the box of the whole motion from the front, a little from above and the
  // side, far enough that the box's bounding sphere fits the narrower field of view.
  resetView() {
    const box = sceneBox(this.meta), up = upDirection(this.meta);
    const centre = box.getCenter(new THREE.Vector3()), radius = box.getSize(new THREE.Vector3()).length() / 2;
    const side = new THREE.Vector3().crossVectors(up, Math.abs(up.z) < 0.9 ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(1, 0, 0)).normalize();
    const front = new THREE.Vector3().crossVectors(side, up).normalize();
    const direction = front.multiplyScalar(1).addScaledVector(side, 0.25).addScaledVector(up, 0.35).normalize();
    const vertical = THREE.MathUtils.degToRad(this.camera.fov) / 2;
    const horizontal = Math.atan(Math.tan(vertical) * this.camera.aspect);
    const distance = radius / Math.sin(Math.min(vertical, horizontal));
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.camera.near = distance / 100;
    this.camera.far = distance * 100;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.updateAxes();
    this.dirty = true;
  }

  setCamera(position, target) {
    this.camera.position.set(...position);
    this.controls.target.set(...target);
    this.controls.update();
    this.updateAxes();
    this.dirty = true;
  }

  // The world axes as seen by the camera, drawn in the sidebar.
  updateAxes() {
    const svg = this.axes, inverse = this.camera.quaternion.clone().invert();
    svg.replaceChildren();
    [['x', '#d33', [1, 0, 0]], ['y', '#2a2', [0, 1, 0]], ['z', '#33d', [0, 0, 1]]].forEach(([name, colour, e]) => {
      const v = new THREE.Vector3(...e).applyQuaternion(inverse);
      const x = 32 + 22 * v.x, y = 32 - 22 * v.y;
      const line = document.createElementNS(svg.namespaceURI, 'line');
      Object.entries({ x1: 32, y1: 32, x2: x, y2: y, stroke: colour, 'stroke-width': 2 }).forEach(([k, val]) => line.setAttribute(k, val));
      const text = document.createElementNS(svg.namespaceURI, 'text');
      Object.entries({ x: 32 + 29 * v.x - 3, y: 32 - 29 * v.y + 4, fill: colour, 'font-size': 11 }).forEach(([k, val]) => text.setAttribute(k, val));
      text.textContent = name;
      svg.append(line, text);
    });
  }

  // Counts the frames every run has (or has no more of) so far; true when that number grew.
  updateLoaded() {
    const loaded = Math.min(...this.runs.map((data) => {
      const n = data.numLoaded();
      return n === data.numFrames ? this.numFrames : n;
    }));
    if (loaded === this.numLoaded) return false;
    this.numLoaded = loaded;
    this.slider.max = Math.max(0, loaded - 1);
    this.loadingLabel.textContent = loaded < this.numFrames ? `loading: ${loaded} of ${this.numFrames} frames` : '';
    return true;
  }

  setFrame(frame) {
    if (this.numLoaded === 0) return;
    this.frame = Math.min(Math.max(0, Math.round(frame)), this.numLoaded - 1);
    this.scenes.forEach((scene) => scene.setFrame(this.frame));
    if (this.field !== 'rod') this.applyColours();
    this.slider.value = this.frame;
    const t = this.times[this.frame], step = Math.round(t / this.meta.time_step);
    this.timeLabel.textContent = `t = ${t.toFixed(3)} s, frame ${this.frame} of ${this.numFrames - 1}, step ${step}`;
    this.charts.forEach((chart) => chart.setStep(step));
    for (const { span, rms, d } of this.differenceSpans) {
      span.textContent = this.frame < d.max.length ? d.max[this.frame].toExponential(3) : '-';
      rms.textContent = this.frame < d.rms.length ? d.rms[this.frame].toExponential(3) : '-';
    }
    this.dirty = true;
  }

  // The value range of a field over every frame of every run, so that colours compare in time
  // (over the frames loaded so far while the page is loading).
  range(field) {
    if (!this.fieldRange[field] || this.fieldRange[field].numLoaded < this.numLoaded) {
      let lo = Infinity, hi = -Infinity;
      this.runs.forEach((data) => {
        for (let f = 0; f < Math.min(data.numFrames, this.numLoaded); ++f) {
          const v = fieldValues(field, this.meta, data, f, this.values, this.scratch);
          for (let s = 0; s < v.length; ++s) { lo = Math.min(lo, v[s]); hi = Math.max(hi, v[s]); }
        }
      });
      this.fieldRange[field] = Object.assign(hi > lo ? [lo, hi] : [lo, lo + 1e-12], { numLoaded: this.numLoaded });
    }
    return this.fieldRange[field];
  }

  setField(field) {
    this.field = field;
    this.fieldSelect.value = field;
    const bar = this.colourBar;
    bar.replaceChildren();
    if (FIELDS[field].categorical) {
      bar.className = 'ws-swatches';
      this.meta.rods.slice(0, 12).forEach((_, r) => bar.append(html('span', {}, html('i', { style: `background:${ROD_COLOURS[r % ROD_COLOURS.length]}` }), `rod ${r}`)));
      if (this.meta.rods.length > 12) bar.append(`... (${this.meta.rods.length} rods, colours repeat)`);
    } else {
      const [lo, hi] = this.range(field), unit = FIELDS[field].unit;
      bar.className = '';
      bar.append(html('div', { class: 'ws-colourbar', style: `background:linear-gradient(to right,${VIRIDIS.join(',')})` }),
        html('div', { class: 'ws-colourbar-labels' }, html('span', { text: `${lo.toPrecision(3)}${unit ? ` ${unit}` : ''}` }),
          html('span', { text: `${hi.toPrecision(3)}${unit ? ` ${unit}` : ''}` })));
    }
    this.applyColours();
    this.dirty = true;
  }

  applyColours() {
    const colour = new THREE.Color(), palette = ROD_COLOURS.map((hex) => new THREE.Color(hex));
    this.scenes.forEach((scene, k) => {
      const data = this.runs[k], frame = Math.min(this.frame, data.numFrames - 1);
      const v = fieldValues(this.field, this.meta, data, frame, this.values, this.scratch);
      const [lo, hi] = FIELDS[this.field].categorical ? [0, 1] : this.range(this.field);
      for (let s = 0; s < v.length; ++s) {
        if (FIELDS[this.field].categorical) colour.copy(palette[v[s] % palette.length]);
        else viridis((v[s] - lo) / (hi - lo), colour);
        this.colours[3 * s] = colour.r; this.colours[3 * s + 1] = colour.g; this.colours[3 * s + 2] = colour.b;
      }
      scene.setColours(this.colours);
    });
    this.dirty = true;
  }

  play() {
    if (this.numLoaded === this.numFrames && this.frame >= this.numFrames - 1) this.setFrame(0);
    this.playing = true;
    this.clock = this.times[this.frame];
    this.lastTick = null;
    this.playButton.textContent = 'Pause';
  }

  pause() {
    this.playing = false;
    this.playButton.textContent = 'Play';
  }

  // Moves the clock by `seconds` of wall time at the playback speed; loops at the end, and waits
  // at the last loaded frame while the page is still loading.
  advance(seconds) {
    if (this.numLoaded === 0) return;
    const end = this.times[this.numLoaded - 1];
    this.clock += seconds * this.speed;
    if (this.clock > end) this.clock = this.numLoaded < this.numFrames ? end : this.times[0];
    let f = this.frame;
    if (this.times[f] > this.clock) f = 0;
    while (f + 1 < this.numLoaded && this.times[f + 1] <= this.clock) ++f;
    if (f !== this.frame) this.setFrame(f);
  }

  onKey(event) {
    if (event.target.tagName === 'SELECT' || event.target.tagName === 'INPUT' && event.target.type !== 'range') return;
    if (event.key === ' ') { event.preventDefault(); this.playing ? this.pause() : this.play(); }
    if (event.key === 'ArrowRight') { event.preventDefault(); this.pause(); this.setFrame(this.frame + 1); }
    if (event.key === 'ArrowLeft') { event.preventDefault(); this.pause(); this.setFrame(this.frame - 1); }
  }

  viewports() {
    const height = this.holder.clientHeight, rect = this.renderer.domElement.getBoundingClientRect();
    return this.runs.map((_, k) => ({ x: rect.left + k * this.viewportWidth, y: rect.top, width: this.viewportWidth, height }));
  }

  render() {
    const height = this.holder.clientHeight, width = this.viewportWidth;
    this.renderer.setScissorTest(true);
    this.scenes.forEach((scene, k) => {
      this.renderer.setViewport(k * width, 0, width, height);
      this.renderer.setScissor(k * width, 0, width, height);
      this.renderer.render(scene.scene, this.camera);
    });
    this.dirty = false;
  }

  loop(now) {
    if (this.playing) {
      if (this.lastTick !== null) this.advance((now - this.lastTick) / 1000);
      this.lastTick = now;
    }
    // Nothing to draw before the first frame is loaded.
    if (this.dirty && this.numLoaded > 0) this.render();
    requestAnimationFrame((t) => this.loop(t));
  }
}

// Draws and reads back one pixel: reading waits until the GPU has finished the frame.
function drawAndWait(viewer) {
  viewer.render();
  const gl = viewer.renderer.getContext();
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
}

function fail(error) {
  console.error(error);
  document.body.append(html('div', { class: 'ws-error', text: `The viewer could not start: ${error.message}` }));
}

function start() {
  const hash = new URLSearchParams(location.hash.slice(1));
  let viewer = null;
  try {
    const size = /^(\d+)x(\d+)$/.exec(hash.get('canvas') || '');
    const draw = hash.get('draw');
    viewer = new Viewer(readMeta(), size ? { width: Number(size[1]), height: Number(size[2]) } : null,
                        DRAW_MODES.includes(draw) ? draw : 'auto');
    const camera = (hash.get('camera') || '').split(',').map(Number);
    if (camera.length === 6 && camera.every(Number.isFinite)) viewer.setCamera(camera.slice(0, 3), camera.slice(3));
  } catch (error) {
    fail(error);
    writeReport(null, timing, problems);
    return;
  }
  const frame = hash.get('frame');
  let failed = false;
  // Each time the parser has added elements: the frames now loaded, and the first one drawn as
  // soon as it is there (playing on unless the hash asks for a frame).
  const onParsed = () => {
    if (failed || !viewer.updateLoaded() || timing.firstFrame !== undefined) return;
    timing.firstChunk = performance.now();
    viewer.setField('rod');
    viewer.setFrame(0);
    drawAndWait(viewer);
    timing.firstFrame = performance.now();
    timing.framesAtFirstFrame = viewer.numLoaded;
    if (frame === null && !hash.get('selftest') && !hash.get('measure')) viewer.play();
  };
  const guarded = (f) => () => {
    try {
      f();
    } catch (error) {
      failed = true;
      fail(error);
      writeReport(viewer, timing, problems);
    }
  };
  const observer = new MutationObserver(guarded(onParsed));
  observer.observe(document.body, { childList: true });
  document.addEventListener('DOMContentLoaded', guarded(() => {
    observer.disconnect();
    onParsed();
    if (failed) return;
    viewer.updateLoaded();
    timing.loaded = performance.now();
    const field = hash.get('field');
    viewer.setField(field && FIELDS[field] ? field : 'rod');
    if (frame !== null) viewer.setFrame(frame === 'last' ? viewer.numFrames - 1 : Number(frame) || 0);
    timing.framed = performance.now();
    drawAndWait(viewer);
    timing.drawn = performance.now();
    if (hash.get('measure')) {
      // Playback cost: place, colour and draw ten frames, each read back (ms per frame).
      const begin = performance.now();
      for (let k = 1; k <= 10; ++k) {
        viewer.setFrame((viewer.frame + 1) % viewer.numFrames);
        drawAndWait(viewer);
      }
      timing.msPerFrame = (performance.now() - begin) / 10;
      // Of which placing the segments (decoding, matrices, colours) without drawing.
      const placing = performance.now();
      for (let k = 1; k <= 10; ++k) viewer.setFrame((viewer.frame + 1) % viewer.numFrames);
      timing.msPerFramePlacing = (performance.now() - placing) / 10;
    }
    if (hash.get('selftest')) runSelfTest(viewer);
    writeReport(viewer, timing, problems);
  }));
  requestAnimationFrame((t) => viewer.loop(t));
  onParsed();
}

start();
