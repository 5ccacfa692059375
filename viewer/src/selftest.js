// Page-side hooks for the tests (tests/viewer): a report of the page's state (camera, viewports,
// timings, problems) in <pre id="ws-report">, and with #selftest=1 checks that use the controls
// as a person would (slider, play, speed, colouring, draw mode, reset view) in <pre id="ws-selftest">.
// Both are hidden; headless Chromium's --dump-dom returns them.
import { FIELDS } from './data.js';
import { formatValue } from './charts.js';
import { ROD_COLOURS } from './rods.js';

function writeJson(id, value) {
  let pre = document.getElementById(id);
  if (!pre) {
    pre = document.createElement('pre');
    pre.id = id;
    pre.hidden = true;
    document.body.appendChild(pre);
  }
  pre.textContent = JSON.stringify(value);
}

export function writeReport(viewer, timing, problems) {
  // Whatever the page fetched (it must be nothing: everything is in the page).
  const resources = performance.getEntriesByType('resource').map((entry) => entry.name);
  const report = { timing, problems, resources };
  if (viewer) {
    const c = viewer.camera;
    report.frame = viewer.frame;
    report.numFrames = viewer.numFrames;
    report.field = viewer.field;
    report.viewports = viewer.viewports();
    report.camera = { position: c.position.toArray(), target: viewer.controls.target.toArray(),
                      up: c.up.toArray(), fov: c.fov, near: c.near, far: c.far, aspect: c.aspect };
    report.activeContacts = viewer.scenes.map((s) => s.activeContacts());
    report.gridStep = viewer.scenes[0].gridStep;
    report.segmentShape = viewer.scenes[0].segmentShape;
    report.drawMode = viewer.scenes[0].drawMode;
    report.rodColours = ROD_COLOURS;
    report.groundHeight = viewer.scenes[0].groundHeight;
  }
  writeJson('ws-report', report);
}

function matrices(viewer) {
  return Array.from(viewer.scenes[0].drawnPlacement());
}

function same(a, b) {
  return a.length === b.length && a.every((v, i) => v === b[i]);
}

export function runSelfTest(viewer) {
  const checks = [];
  const check = (name, ok, detail = '') => checks.push({ name, ok: Boolean(ok), detail: String(detail) });
  const start = viewer.frame, last = viewer.numFrames - 1;
  const startMatrices = matrices(viewer), startLabel = viewer.timeLabel.textContent;

  // The slider, moved as a person would: value and an input event.
  const target = start === last ? 0 : last;
  const slide = (frame) => {
    viewer.slider.value = frame;
    viewer.slider.dispatchEvent(new Event('input', { bubbles: true }));
  };
  slide(target);
  const movedMatrices = matrices(viewer);
  check('the slider sets the frame', viewer.frame === target, `frame ${viewer.frame}, wanted ${target}`);
  check('the time label follows the slider', viewer.timeLabel.textContent !== startLabel, viewer.timeLabel.textContent);
  check('the rods move with the slider', last === 0 || !same(movedMatrices, startMatrices));
  const run = viewer.meta.runs[0];
  if (run.summary && run.summary.series && Array.isArray(run.summary.series.inner_iterations)) {
    const step = Math.round(viewer.times[viewer.frame] / viewer.meta.time_step);
    const shown = document.querySelector('.ws-value[data-series="inner_iterations"][data-run="0"]').textContent;
    const expected = formatValue(run.summary.series.inner_iterations[step - 1], 'count');
    check('the chart values follow the slider', step === 0 || shown === expected, `shown ${shown}, series ${expected}`);
  }
  const contacts = viewer.runs[0].contacts;
  if (contacts) {
    check('one red sphere per active contact', viewer.scenes[0].activeContacts() === contacts[viewer.frame].length / 2,
          `${viewer.scenes[0].activeContacts()} spheres, ${contacts[viewer.frame].length / 2} contacts`);
  }
  slide(start);
  check('the slider returns to the first state', viewer.frame === start && same(matrices(viewer), startMatrices));

  // Play at 2x for a quarter of the duration moves the clock by half the duration.
  viewer.speedSelect.value = '2';
  viewer.speedSelect.dispatchEvent(new Event('change'));
  check('the speed control sets the speed', viewer.speed === 2, viewer.speed);
  viewer.setFrame(0);
  viewer.playButton.click();
  const duration = viewer.times[last] - viewer.times[0];
  viewer.advance(duration / 4);
  const played = viewer.frame;
  viewer.playButton.click();
  const expected = viewer.times.findLastIndex((t) => t <= viewer.times[0] + duration / 2 + 1e-12);
  check('play advances the frames in simulated time', !viewer.playing && (last === 0 || played === expected),
        `frame ${played}, expected ${expected}`);
  viewer.speedSelect.value = '1';
  viewer.speedSelect.dispatchEvent(new Event('change'));

  // Every field gives finite colours in [0, 1]; the ranges are reported.
  const startField = viewer.field, ranges = {};
  for (const field of Object.keys(FIELDS)) {
    viewer.fieldSelect.value = field;
    viewer.fieldSelect.dispatchEvent(new Event('change'));
    const colours = Array.from(viewer.scenes[0].drawnColours());
    check(`colouring by ${field} gives colours`, viewer.field === field && colours.every((c) => Number.isFinite(c) && c >= 0 && c <= 1));
    if (!FIELDS[field].categorical) ranges[field] = viewer.range(field);
  }
  viewer.setField(startField);

  // The draw control switches every run between tubes and lines; back in the first mode, the
  // rods are placed as before.
  const startMode = viewer.drawSelect.value, startPlacement = matrices(viewer);
  const choose = (mode) => {
    viewer.drawSelect.value = mode;
    viewer.drawSelect.dispatchEvent(new Event('change'));
  };
  for (const [mode, shape] of [['tubes', viewer.scenes[0].tubeShape], ['lines', 'line']]) {
    choose(mode);
    check(`drawing as ${mode} draws ${shape}s`, viewer.scenes.every((scene) => scene.segmentShape === shape),
          viewer.scenes.map((scene) => scene.segmentShape).join(', '));
  }
  choose(startMode);
  check('the draw control returns to the first placement', same(matrices(viewer), startPlacement));

  // Reset view brings an orbited camera back.
  const home = viewer.camera.position.clone();
  viewer.camera.position.multiplyScalar(1.7).addScalar(0.3);
  viewer.controls.update();
  document.getElementById('ws-reset').click();
  check('reset view restores the camera', viewer.camera.position.distanceTo(home) < 1e-9 * (1 + home.length()));

  viewer.setFrame(start);
  viewer.render();
  writeJson('ws-selftest', { checks, ranges });
}
