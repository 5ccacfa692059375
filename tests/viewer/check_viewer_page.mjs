// Loads a page written by `rodsim view` in headless Chromium and checks it as a person would see
// it: no console errors, nothing fetched, the canvas drawn with the rods' pixels where their
// projected positions say (first and last frame, and not where they were in the other frame),
// the slider, play, colouring and draw mode working (the page's #selftest), a large page drawn
// as lines by default and as prisms on request (#draw=tubes), the overlay showing the
// summary's numbers, contacts and side-by-side differences matching what this script computes
// from the trajectory files itself.
// Usage: node check_viewer_page.mjs --case single|contact|side_by_side|many --rodsim BIN
//        --source-dir DIR --out DIR          (exit 0: pass, 1: fail, 77: skipped, no Chromium)
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { inflateSync } from 'node:zlib';

// A pixel is a rod's when its colour is that saturated: rods are drawn in saturated colours
// (viewer/src/rods.js), while background, ground, grid and fixed-segment boxes are greys of
// chroma below 20.
const kRodChroma = 40;
// The rendered rod may sit this many pixels from the projected centre (antialiasing, the
// capsule's tessellation, 16-bit positions: all below a pixel here).
const kWindow = 3;
// Segments whose projected centre must find a rod pixel nearby; the rest may be hidden behind
// other rods or markers (contact beads, fixed-segment boxes).
const kMinHitFraction = 0.9;
// Lines (rods.js, large scenes) are unlit, 1 px and not antialiased: coloured by rod, a line's
// pixels have its rod's colour (ROD_COLOURS, which the page reports) up to rounding in the
// conversion to sRGB, so the pixel near a segment's centre must be of its own rod's colour, not
// merely saturated (a neighbour's line within the window would pass that).
const kLineColourTolerance = 8;  // per 8-bit channel
// A point counts as "away from the rods" when it is this many pixels farther than the rod's
// projected radius from the projected centre line of every rod of the shown frame.
const kClearance = 5;
// At least this many such points per screenshot, or the check could not fail.
const kMinClearPoints = 5;
// The overlay prints 3 significant digits; parsing them back differs by at most half a unit.
const kDisplayedRelativeTolerance = 5e-3;
// Chromium's own WebGL performance notes (SwiftShader reading pixels back) are not page errors.
const kAllowedConsole = /GL Driver Message \(OpenGL, Performance/;
const kCanvas = { single: [800, 500], contact: [800, 500], side_by_side: [430, 500], many: [800, 500] };
const kWindowSize = '1200,700';

const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, a, i, all) => {
  if (a.startsWith('--')) pairs.push([a.slice(2), all[i + 1]]);
  return pairs;
}, []));
const failures = [];
const fail = (message) => { failures.push(message); console.log(`FAIL: ${message}`); };
const pass = (message) => console.log(`ok: ${message}`);
const expect = (ok, message) => (ok ? pass(message) : fail(message));

function findChromium() {
  for (const name of [process.env.CHROMIUM, 'chromium', 'chromium-browser'].filter(Boolean)) {
    const found = spawnSync('sh', ['-c', `command -v "${name}"`], { encoding: 'utf8' });
    if (found.status === 0) return found.stdout.trim();
  }
  return null;
}

function run(command, argv) {
  console.log(`$ ${command} ${argv.join(' ')}`);
  return execFileSync(command, argv, { encoding: 'utf8', stdio: ['ignore', 'pipe', 'inherit'] });
}

// One headless Chromium load: the screenshot, the DOM after the scripts ran, the console lines.
function load(chromium, page, hash, screenshot) {
  const profile = mkdtempSync(join(tmpdir(), 'viewer-test-'));
  const result = spawnSync(chromium, ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
    '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync',
    `--user-data-dir=${profile}`, '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
    '--hide-scrollbars', '--force-device-scale-factor=1', `--window-size=${kWindowSize}`,
    '--enable-logging=stderr', '--v=0', `--screenshot=${screenshot}`, '--dump-dom',
    `file://${page}#${hash}`], { encoding: 'utf8', timeout: 120000, maxBuffer: 1 << 28 });
  rmSync(profile, { recursive: true, force: true });
  if (result.status !== 0) throw new Error(`chromium exited with ${result.status}: ${result.stderr}`);
  const json = (id) => {
    const match = new RegExp(`<pre id="${id}"[^>]*>([^<]*)</pre>`).exec(result.stdout);
    return match ? JSON.parse(match[1].replaceAll('&quot;', '"').replaceAll('&amp;', '&')
      .replaceAll('&lt;', '<').replaceAll('&gt;', '>')) : null;
  };
  const console_ = result.stderr.split('\n').filter((l) => l.includes(':CONSOLE')).filter((l) => !kAllowedConsole.test(l));
  return { dom: result.stdout, report: json('ws-report'), selftest: json('ws-selftest'), console: console_,
           png: decodePng(readFileSync(screenshot)) };
}

// PNG (8-bit RGB or RGBA, not interlaced) into {width, height, rgb(x, y)}.
function decodePng(bytes) {
  let offset = 8, width = 0, height = 0, channels = 0;
  const idat = [];
  while (offset < bytes.length) {
    const length = bytes.readUInt32BE(offset), type = bytes.toString('ascii', offset + 4, offset + 8);
    const data = bytes.subarray(offset + 8, offset + 8 + length);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0); height = data.readUInt32BE(4);
      if (data[8] !== 8 || data[12] !== 0 || (data[9] !== 2 && data[9] !== 6)) throw new Error('unsupported PNG');
      channels = data[9] === 6 ? 4 : 3;
    }
    if (type === 'IDAT') idat.push(data);
    offset += 12 + length;
  }
  const raw = inflateSync(Buffer.concat(idat)), stride = width * channels;
  const pixels = Buffer.alloc(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let i = 0; i < stride; ++i) {
      const a = i >= channels ? pixels[y * stride + i - channels] : 0;
      const b = y > 0 ? pixels[(y - 1) * stride + i] : 0;
      const c = y > 0 && i >= channels ? pixels[(y - 1) * stride + i - channels] : 0;
      const p = a + b - c, pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
      const predictor = [0, a, b, (a + b) >> 1, pa <= pb && pa <= pc ? a : pb <= pc ? b : c][filter];
      pixels[y * stride + i] = (line[i] + predictor) & 255;
    }
  }
  return { width, height, rgb: (x, y) => [0, 1, 2].map((k) => pixels[y * stride + x * channels + k]) };
}

function rodPixel(png, x, y) {
  if (x < 0 || y < 0 || x >= png.width || y >= png.height) return false;
  const [r, g, b] = png.rgb(x, y);
  return Math.max(r, g, b) - Math.min(r, g, b) >= kRodChroma;
}

// Whether a rod pixel lies within `radius` px of (x, y) in the viewport; with `colour` ([r, g, b],
// 8-bit sRGB), a pixel of that colour.
function rodNear(png, x, y, radius, viewport, colour = null) {
  for (let dy = -radius; dy <= radius; ++dy) {
    for (let dx = -radius; dx <= radius; ++dx) {
      const px = Math.round(x) + dx, py = Math.round(y) + dy;
      if (px < viewport.x || py < viewport.y || px >= viewport.x + viewport.width || py >= viewport.y + viewport.height) continue;
      if (colour ? png.rgb(px, py).every((v, k) => Math.abs(v - colour[k]) <= kLineColourTolerance)
                 : rodPixel(png, px, py)) return true;
    }
  }
  return false;
}

// A pinhole camera from the page's reported position, target, up and vertical field of view,
// mapped onto a viewport (CSS px = screenshot px at scale factor 1). Written here, not taken
// from three.js, so that a wrong camera or a wrong placement of the rods shows.
function projector(camera, viewport) {
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const dot = (a, b) => a.reduce((s, v, i) => s + v * b[i], 0);
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = (a) => a.map((v) => v / Math.hypot(...a));
  const forward = unit(sub(camera.target, camera.position));
  const right = unit(cross(forward, camera.up)), up = cross(right, forward);
  const tan = Math.tan((camera.fov * Math.PI) / 360), aspect = viewport.width / viewport.height;
  return (p, radius = 0) => {
    const d = sub(p, camera.position), depth = dot(d, forward);
    const x = dot(d, right) / (depth * tan * aspect), y = dot(d, up) / (depth * tan);
    return { x: viewport.x + ((x + 1) / 2) * viewport.width, y: viewport.y + ((1 - y) / 2) * viewport.height,
             radius: (radius / (depth * tan)) * (viewport.height / 2) };
  };
}

// The pixel distance from q to the segment a-b.
function distanceToSegment(q, a, b) {
  const dx = b.x - a.x, dy = b.y - a.y, length2 = dx * dx + dy * dy;
  const t = length2 > 0 ? Math.min(1, Math.max(0, ((q.x - a.x) * dx + (q.y - a.y) * dy) / length2)) : 0;
  return Math.hypot(q.x - a.x - t * dx, q.y - a.y - t * dy);
}

// Whether q is clear of every rod of `shown` by kClearance px: of the projected centre line of
// each rod, from half a segment before its first centre to half a segment after its last (the
// rod's ends), widened by the projected radius.
function clearOfRods(q, shown) {
  return shown.every((c, k) => {
    const next = shown[k + 1] && shown[k + 1].rod === c.rod ? shown[k + 1] : c;
    return [[c, next], [c, c.end || c]].every(([a, b]) =>
      distanceToSegment(q, a, b) > Math.max(a.radius, b.radius) + kClearance);
  });
}

// The projected segment centres of `frame`, rod by rod; the first and last of a rod carry the
// projected rod end (`end`), half a rest segment length beyond them.
function projectedCentres(trajectory, frame, project) {
  return trajectory.frames[frame].positions.flatMap((rod, r) => {
    const { radius, length, segments, fixed_segments: fixed } = trajectory.rods[r];
    const beyond = (a, b) => {
      const d = a.map((v, k) => v - b[k]), norm = Math.hypot(...d);
      return project(a.map((v, k) => v + (d[k] / norm) * (length / segments / 2)), radius);
    };
    return rod.map((p, i) => ({ p, rod: r, fixed: fixed.includes(i), ...project(p, radius),
      end: rod.length < 2 ? null : i === 0 ? beyond(p, rod[1]) : i === rod.length - 1 ? beyond(p, rod[i - 1]) : null }));
  });
}

// Rod pixels at the projected centres of `frame` (all but fixed segments; drawn as lines, of
// the segment's rod's colour), none at points of the `other` frame that are clear of every rod
// of `frame`.
function checkPixels(name, shot, trajectory, frame, other, runIndex) {
  const viewport = shot.report.viewports[runIndex], project = projector(shot.report.camera, viewport);
  const shown = projectedCentres(trajectory, frame, project);
  const visible = shown.filter((c) => !c.fixed && c.x >= viewport.x && c.x < viewport.x + viewport.width &&
                                      c.y >= viewport.y && c.y < viewport.y + viewport.height);
  const lines = shot.report.segmentShape === 'line' && shot.report.field === 'rod';
  const palette = shot.report.rodColours.map((hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)));
  const hits = visible.filter((c) => rodNear(shot.png, c.x, c.y, kWindow, viewport,
                                             lines ? palette[c.rod % palette.length] : null)).length;
  expect(visible.length > 0 && hits >= kMinHitFraction * visible.length,
         `${name}: ${lines ? 'pixels of the rod\'s colour' : 'rod pixels'} at ${hits} of ${visible.length} ` +
         `projected segment centres (need ${kMinHitFraction})`);
  const clear = projectedCentres(trajectory, other, project).filter((q) =>
    q.x >= viewport.x + 2 && q.x < viewport.x + viewport.width - 2 && q.y >= viewport.y + 2 &&
    q.y < viewport.y + viewport.height - 2 && clearOfRods(q, shown));
  const wrong = clear.filter((q) => rodNear(shot.png, q.x, q.y, 1, viewport));
  expect(clear.length >= kMinClearPoints && wrong.length === 0,
         `${name}: no rod pixels at ${clear.length} points where the rods were in the other frame ` +
         `(need >= ${kMinClearPoints}; ${wrong.length} wrong)`);
}

// Lit tubes shade into many colours; unlit lines without antialiasing have only their rods'
// colours, so there every colour of the palette that a rod has must be sampled instead.
function checkNotBlank(name, shot, numRods) {
  const v = shot.report.viewports[0], colours = new Set(), rodColours = new Set();
  const palette = shot.report.rodColours.map((hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)));
  let rod = 0;
  for (let y = v.y; y < v.y + v.height; y += 2) {
    for (let x = v.x; x < v.x + v.width; x += 2) {
      const rgb = shot.png.rgb(x, y);
      colours.add(rgb.join(','));
      if (!rodPixel(shot.png, x, y)) continue;
      ++rod;
      const k = palette.findIndex((c) => c.every((value, i) => Math.abs(value - rgb[i]) <= kLineColourTolerance));
      if (k >= 0) rodColours.add(k);
    }
  }
  const lines = shot.report.segmentShape === 'line' && shot.report.field === 'rod';
  const wanted = Math.min(numRods, palette.length);
  expect((lines ? rodColours.size >= wanted : colours.size > 50) && rod > 20,
         `${name}: the canvas is drawn (${colours.size} colours, ${rod} rod pixels sampled` +
         `${lines ? `, ${rodColours.size} of the ${wanted} rod colours` : ''})`);
}

function checkPage(name, shot) {
  expect(shot.report !== null, `${name}: the page wrote its report`);
  if (!shot.report) return false;
  expect(shot.report.problems.length === 0, `${name}: no console errors or warnings in the page ${JSON.stringify(shot.report.problems)}`);
  expect(shot.console.length === 0, `${name}: no console messages from Chromium ${JSON.stringify(shot.console)}`);
  expect(shot.report.resources.length === 0, `${name}: nothing fetched ${JSON.stringify(shot.report.resources)}`);
  return shot.report.problems.length === 0;
}

// The overlay's numbers at the shown frame against the summary's series.
function checkOverlay(name, shot, summaries, frameTime, timeStep) {
  const step = Math.round(frameTime / timeStep);
  let compared = 0;
  summaries.forEach((summary, run) => {
    const series = summary.series;
    const keys = ['inner_iterations', 'outer_iterations', 'max_constraint_violation', 'active_contacts']
      .filter((k) => Array.isArray(series[k])).map((k) => [k, series[k], 1])
      .concat(Object.entries(series.seconds).map(([stage, values]) => [`seconds.${stage}`, values, 1e3]));
    for (const [key, values, scale] of keys) {
      const match = new RegExp(`data-series="${key.replace('.', '\\.')}" data-run="${run}">([^<]*)<`).exec(shot.dom);
      const expected = scale * values[step - 1], shown = match ? Number(match[1]) : NaN;
      const ok = match && Math.abs(shown - expected) <= kDisplayedRelativeTolerance * Math.abs(expected) + 1e-12;
      if (!ok) fail(`${name}: overlay ${key} of run ${run} at step ${step} shows ${match && match[1]}, the summary says ${expected}`);
      ++compared;
    }
  });
  expect(compared >= 8 * summaries.length && !failures.some((f) => f.includes(`${name}: overlay`)),
         `${name}: the overlay shows the summary's ${compared} numbers at step ${step}`);
}

function maxDistance(a, b, frame) {
  let largest = 0;
  a.frames[frame].positions.forEach((rod, r) => rod.forEach((p, i) => {
    largest = Math.max(largest, Math.hypot(...p.map((v, k) => v - b.frames[frame].positions[r][i][k])));
  }));
  return largest;
}

function main() {
  const chromium = findChromium();
  if (!chromium) {
    console.log('SKIP: chromium not found (scripts/install_deps.sh --test installs Debian\'s chromium)');
    process.exit(77);
  }
  const out = args.out, source = args['source-dir'], rodsim = args.rodsim, name = args.case;
  rmSync(out, { recursive: true, force: true });
  mkdirSync(out, { recursive: true });
  const scene = (file) => (file.startsWith('/') ? file : join(source, 'scenes', file));
  const runs = {
    single: [['bending_rod.json', ['--steps', '40']]],
    contact: [['helix_on_ground.json', ['--steps', '60']]],
    side_by_side: [['bending_rod.json', ['--steps', '40']],
                   ['bending_rod.json', ['--steps', '40', '--model', join(source, 'models', 'bending.json')]]],
    // Above 2,000 segments the viewer draws lines, or prisms instead of capsules as tubes
    // (viewer/src/rods.js): the last frame is checked in both.
    many: [[join(source, 'tests', 'viewer', 'data', 'many_segments.json'), ['--steps', '20']]],
  }[name];
  const trajectories = [], summaries = [];
  runs.forEach(([file, extra], k) => {
    const t = join(out, `trajectory_${k}.json`), s = join(out, `summary_${k}.json`);
    run(rodsim, ['simulate', '--scene', scene(file), ...extra, '--frame-every', '1', '--quiet', '--trajectory', t, '--summary', s]);
    trajectories.push(t);
    summaries.push(s);
  });
  const page = join(out, 'page.html');
  run(rodsim, ['view', '--trajectory', trajectories.join(','), '--summary', summaries.join(','), '--out', page]);
  const html = readFileSync(page, 'utf8');
  expect(!/<(script|link|img|iframe)\b[^>]*\b(src|href)=/i.test(html), 'the page loads no external script, style or image');
  // The frames come in chunks after the script; the pixel checks at the first and the last frame
  // then read different chunks, which is what makes them test the chunked decoding.
  const meta = JSON.parse(/<script type="application\/json" id="ws-meta">([^<]*)<\/script>/.exec(html)[1]);
  const chunks = meta.runs.map((r) => r.chunks.length);
  expect(chunks.every((n) => n > 1) && html.indexOf('id="ws-chunk-0-0"') > html.indexOf('<script>'),
         `the frames come in several chunks (${chunks.join(', ')}) after the viewer's script`);
  const trajectory = trajectories.map((t) => JSON.parse(readFileSync(t, 'utf8')));
  const summary = summaries.map((s) => JSON.parse(readFileSync(s, 'utf8')));
  const last = trajectory[0].frames.length - 1, h = trajectory[0].time_step;

  const [w, hgt] = kCanvas[name];
  const first = load(chromium, page, `frame=0&canvas=${w}x${hgt}&selftest=1`, join(out, 'first.png'));
  const final = load(chromium, page, `frame=last&canvas=${w}x${hgt}`, join(out, 'last.png'));
  const firstOk = checkPage('first frame', first), finalOk = checkPage('last frame', final);
  if (!firstOk || !finalOk) return;
  expect(first.report.frame === 0 && final.report.frame === last, `the hash selects the frame (0 and ${last})`);
  const shape = name === 'many' ? 'line' : 'capsule';
  expect(final.report.segmentShape === shape, `segments are drawn as ${final.report.segmentShape}s (${shape}s expected)`);
  const tubes = name === 'many' ? load(chromium, page, `frame=last&canvas=${w}x${hgt}&draw=tubes`, join(out, 'last_tubes.png')) : null;
  if (tubes && checkPage('last frame as tubes', tubes)) {
    expect(tubes.report.segmentShape === 'prism', `#draw=tubes: segments are drawn as ${tubes.report.segmentShape}s (prisms expected)`);
    checkNotBlank('last frame as tubes', tubes, trajectory[0].rods.length);
    checkPixels('last frame as tubes, run 0', tubes, trajectory[0], last, 0, 0);
  }
  for (const c of first.selftest ? first.selftest.checks : [{ name: 'the self-test ran', ok: false }]) {
    expect(c.ok, `self-test: ${c.name}${c.detail ? ` (${c.detail})` : ''}`);
  }
  checkNotBlank('first frame', first, trajectory[0].rods.length);
  checkNotBlank('last frame', final, trajectory[0].rods.length);
  trajectory.forEach((t, k) => {
    checkPixels(`first frame, run ${k}`, first, t, 0, last, k);
    checkPixels(`last frame, run ${k}`, final, t, last, 0, k);
  });
  checkOverlay('last frame', final, summary, trajectory[0].frames[last].time, h);
  if (name === 'contact') {
    const counts = trajectory[0].frames.map((f) => f.contacts.length);
    expect(counts[last] > 0 && final.report.activeContacts[0] === counts[last],
           `one bead per active contact at the last frame (${final.report.activeContacts[0]} beads, ${counts[last]} contacts)`);
    expect(final.report.groundHeight === trajectory[0].ground.height, 'the ground plane is at the trajectory\'s height');
    // The ground shows: points of the ground plane (y = height, the scene's normal is +y) inside
    // the view and clear of the rods are grey, unlike the background (#eef1f5) around the plane.
    const viewport = final.report.viewports[0], project = projector(final.report.camera, viewport);
    const shown = projectedCentres(trajectory[0], last, project), height = trajectory[0].ground.height;
    const points = [];
    for (let x = -1; x <= 1; x += 0.25) {
      for (let z = -1; z <= 1; z += 0.25) {
        const q = project([x, height, z]);
        if (q.x >= viewport.x && q.x < viewport.x + viewport.width && q.y >= viewport.y &&
            q.y < viewport.y + viewport.height && clearOfRods(q, shown)) points.push(q);
      }
    }
    const grey = points.filter((q) => {
      const [r, g, b] = final.png.rgb(Math.round(q.x), Math.round(q.y));
      return Math.abs(r - 0xee) + Math.abs(g - 0xf1) + Math.abs(b - 0xf5) > 60 && Math.max(r, g, b) - Math.min(r, g, b) < 20;
    });
    expect(points.length >= kMinClearPoints && grey.length === points.length,
           `the ground is drawn: ${grey.length} of ${points.length} ground points clear of the rods are ground-grey`);
  }
  if (name === 'side_by_side') {
    for (const [shot, frame] of [[first, 0], [final, last]]) {
      const match = /class="ws-diff" data-run="1">([^<]*)</.exec(shot.dom);
      const expected = maxDistance(trajectory[1], trajectory[0], frame), shown = match ? Number(match[1]) : NaN;
      expect(Math.abs(shown - expected) <= 1e-3 * expected + 1e-15,
             `the difference at frame ${frame} shows ${match && match[1]} m, the trajectories differ by ${expected.toExponential(3)} m`);
    }
    expect(maxDistance(trajectory[1], trajectory[0], last) > 0, 'the two runs differ at the last frame (the check could fail)');
  }
  console.log(`load to first frame: ${first.report.timing.firstFrame.toFixed(0)} ms, page ${(html.length / 1e6).toFixed(2)} MB`);
}

try {
  main();
} catch (error) {
  fail(error.stack || String(error));
}
console.log(failures.length ? `${failures.length} check(s) failed` : 'all checks passed');
process.exit(failures.length ? 1 : 0);
