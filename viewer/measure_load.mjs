// Page sizes and load times of the viewer (the tables of docs/viewer.md): a single rod, a contact
// scene and 200 cantilevers of 100 segments (20,000 segments) for 500 steps, at every frame and at
// every 5th, each page loaded REPEATS times in headless Chromium (software WebGL, SwiftShader).
// Prints a Markdown table of medians of the page's own clock (performance.now() from navigation
// start): when the viewer's script starts, when the first frame is drawn (and how many frames
// had been parsed then: the rest is still being parsed), when the whole page is parsed and every
// frame can be shown, and the cost of one frame of playback (placing, colouring and drawing ten
// frames, each read back) and of its placing alone; the 20,000-segment pages as drawn by default
// (lines) and as tubes (#draw=tubes). Then a second table, which chose the viewer's threshold
// between tubes and lines (MANY_SEGMENTS in src/rods.js): the ms per frame of playback of the
// first N of the 200 cantilevers (20 steps) drawn as tubes and as lines. Usage (after a build,
// with chromium installed):
//   node viewer/measure_load.mjs [REPEATS]        writes its pages into out/viewer_measure/
import { execFileSync, spawnSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';

const root = new URL('..', import.meta.url).pathname, out = join(root, 'out', 'viewer_measure');
const rodsim = join(root, 'build', 'bin', 'rodsim'), repeats = Number(process.argv[2] || 3);
mkdirSync(out, { recursive: true });

// 200 cantilevers along x, fanned in angle and spread in z, stiffness varying: 20,000 segments.
const rods = [];
for (let i = 0; i < 20; ++i) {
  for (let j = 0; j < 10; ++j) {
    const a = ((-30 + 6 * j) * Math.PI) / 180;
    rods.push({ shape: 'straight', segments: 100, length: 1.0, radius: 0.01, density: 1000,
                young_modulus: 2e5 * (1 + 0.2 * j), torsion_modulus: 8e4, origin: [0, 0, 0.15 * i + 0.02 * j],
                direction: [Math.cos(a), Math.sin(a), 0], fixed: 'first' });
  }
}
const cantilevers = (num_rods, steps) => {
  const file = join(out, num_rods === rods.length && steps === 500 ? 'many_rods.json' : `rods_${num_rods}_steps_${steps}.json`);
  writeFileSync(file, JSON.stringify({
    description: `${num_rods} cantilevers of 100 segments (${100 * num_rods} segments) under gravity: the viewer's scale case.`,
    time_step: 0.01, steps, gravity: [0, -9.81, 0], solver: { type: 'direct', outer_iterations: 2 },
    rods: rods.slice(0, num_rods) }));
  return file;
};
const median = (values) => values.slice().sort((a, b) => a - b)[Math.floor(values.length / 2)];

// The page of `scene` at every `every`-th frame (written once per scene and `every`).
const written = new Map();
function writePage(scene, every) {
  const key = `${scene} ${every}`;
  if (!written.has(key)) {
    const page = join(out, `page_${written.size}.html`);
    execFileSync(rodsim, ['simulate', '--scene', resolve(root, scene), '--frame-every', String(every), '--quiet',
                          '--summary', join(out, `summary_${written.size}.json`), '--view', page], { stdio: 'ignore' });
    written.set(key, page);
  }
  return written.get(key);
}

// The reports of REPEATS loads of `page` with #measure=1 and `hash`.
function measure(name, page, hash) {
  const reports = [];
  for (let r = 0; r < repeats; ++r) {
    const profile = mkdtempSync(join(tmpdir(), 'viewer-measure-'));
    const result = spawnSync('chromium', ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
      '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync',
      `--user-data-dir=${profile}`, '--enable-unsafe-swiftshader', '--use-angle=swiftshader',
      '--window-size=1200,700', '--dump-dom', `file://${page}#frame=0&canvas=860x600&measure=1${hash}`],
      { encoding: 'utf8', maxBuffer: 1 << 28 });
    rmSync(profile, { recursive: true, force: true });
    const report = JSON.parse(/<pre id="ws-report"[^>]*>([^<]*)<\/pre>/.exec(result.stdout)[1].replaceAll('&quot;', '"'));
    if (report.problems.length) throw new Error(`${name}: ${JSON.stringify(report.problems)}`);
    reports.push(report);
  }
  return reports;
}

const pages = [
  ['bending rod (1 rod)', 'scenes/bending_rod.json', 1, ''],
  ['helix on the ground (contacts)', 'scenes/helix_on_ground.json', 1, ''],
  ['200 rods, every frame', cantilevers(rods.length, 500), 1, ''],
  ['200 rods, every frame, as tubes', cantilevers(rods.length, 500), 1, '&draw=tubes'],
  ['200 rods, every 5th frame', cantilevers(rods.length, 500), 5, ''],
  ['200 rods, every 5th frame, as tubes', cantilevers(rods.length, 500), 5, '&draw=tubes'],
];
console.log('| page | segments | frames | drawn as | page MB | script starts (ms) | first frame drawn (ms) | frames parsed then | all frames parsed (ms) | ms per frame of playback | of which placing |');
console.log('|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|');
for (const [name, scene, every, hash] of pages) {
  const page = writePage(scene, every), runs = measure(name, page, hash);
  const t = (key, digits = 0) => median(runs.map((r) => r.timing[key])).toFixed(digits);
  const meta = JSON.parse(execFileSync('node', ['-e', `
    const html = require('fs').readFileSync(${JSON.stringify(page)}, 'latin1');
    const m = /id="ws-meta">([^<]*)</.exec(html); const j = JSON.parse(m[1]);
    console.log(JSON.stringify({ segments: j.num_segments, frames: j.frame_times.length }));`], { encoding: 'utf8' }));
  console.log(`| ${name} | ${meta.segments} | ${meta.frames} | ${runs[0].segmentShape}s | ${(statSync(page).size / 1e6).toFixed(1)} | ` +
              `${t('scriptStart')} | ${t('firstFrame')} | ${t('framesAtFirstFrame')} | ${t('loaded')} | ${t('msPerFrame')} | ` +
              `${t('msPerFramePlacing', 1)} |`);
}

console.log('\n| segments | as tubes: drawn as | ms per frame | as lines: ms per frame |');
console.log('|---:|---|---:|---:|');
for (const numRods of [10, 20, 25, 50, 100, 200]) {
  const page = writePage(cantilevers(numRods, 20), 1);
  const tubes = measure(`${numRods} rods`, page, '&draw=tubes'), lines = measure(`${numRods} rods`, page, '&draw=lines');
  const ms = (runs) => median(runs.map((r) => r.timing.msPerFrame)).toFixed(0);
  console.log(`| ${100 * numRods} | ${tubes[0].segmentShape}s | ${ms(tubes)} | ${ms(lines)} |`);
}
