// Small SVG charts of the summaries' per-step series (iterations, time per stage, constraint
// violation, active contacts), one line per run or per stage, with a cursor at the step of the
// shown frame and the values there as text (class ws-value, data-series / data-run).
const SVG = 'http://www.w3.org/2000/svg';
const WIDTH = 300, HEIGHT = 92, LEFT = 44, RIGHT = 6, TOP = 6, BOTTOM = 16;
const MAX_POINTS = 600;  // longer series are reduced to their maximum per bucket
export const RUN_COLOURS = ['#1f5fb4', '#d3541f', '#2a9a55', '#8a3fc0'];
export const STAGE_COLOURS = ['#1f5fb4', '#d3541f', '#2a9a55', '#8a3fc0', '#b5961a', '#c23b7a',
                              '#178a9c', '#666666', '#5a7d12', '#9c5b17'];

function element(name, attributes = {}, parent = null) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attributes)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

export function formatValue(value, kind) {
  if (value === null || value === undefined || !Number.isFinite(value)) return '-';
  if (kind === 'count') return String(Math.round(value));
  if (kind === 'ms') return (1e3 * value).toPrecision(3);
  return value.toExponential(2);
}

// One chart: `lines` = [{name, colour, values (one per step), key, run}]; kind: count | ms | log.
class Chart {
  constructor(parent, title, unit, kind, lines) {
    this.kind = kind;
    this.lines = lines;
    const box = document.createElement('div');
    box.className = 'ws-chart';
    const heading = document.createElement('div');
    heading.className = 'ws-chart-title';
    heading.textContent = `${title}${unit ? ` (${unit})` : ''}`;
    box.appendChild(heading);
    const svg = element('svg', { width: WIDTH, height: HEIGHT, viewBox: `0 0 ${WIDTH} ${HEIGHT}` }, box);
    this.numSteps = Math.max(1, ...lines.map((l) => l.values.length));
    const scale = (v) => (kind === 'ms' ? 1e3 * v : v);
    let lo = Infinity, hi = -Infinity;
    for (const line of lines) {
      for (const v of line.values) {
        if (!Number.isFinite(v) || (kind === 'log' && v <= 0)) continue;
        lo = Math.min(lo, scale(v));
        hi = Math.max(hi, scale(v));
      }
    }
    if (lo > hi) { lo = kind === 'log' ? 1e-12 : 0; hi = 1; }
    if (kind === 'log') {
      lo = Math.log10(lo); hi = Math.log10(hi);
      if (hi - lo < 1) { lo -= 0.5; hi += 0.5; }
    } else {
      lo = Math.min(0, lo);
      if (hi <= lo) hi = lo + 1;
    }
    this.y = (v) => {
      const t = kind === 'log' ? Math.log10(Math.max(v, 1e-300)) : scale(v);
      return TOP + (HEIGHT - TOP - BOTTOM) * (1 - (t - lo) / (hi - lo));
    };
    this.x = (step) => LEFT + (WIDTH - LEFT - RIGHT) * (this.numSteps > 1 ? (step - 1) / (this.numSteps - 1) : 0.5);
    // Axes: y range labels with the unit's scale, x from step 1 to the last.
    element('rect', { x: LEFT, y: TOP, width: WIDTH - LEFT - RIGHT, height: HEIGHT - TOP - BOTTOM,
                      fill: '#fafbfc', stroke: '#c8ccd2' }, svg);
    const label = (x, y, text, anchor) => {
      const t = element('text', { x, y, 'text-anchor': anchor, class: 'ws-axis' }, svg);
      t.textContent = text;
    };
    const tick = (v) => (kind === 'log' ? `1e${Math.round(v)}` : Number(v.toPrecision(3)).toString());
    label(LEFT - 3, TOP + 8, tick(hi), 'end');
    label(LEFT - 3, HEIGHT - BOTTOM, tick(lo), 'end');
    label(LEFT, HEIGHT - 3, 'step 1', 'start');
    label(WIDTH - RIGHT, HEIGHT - 3, `step ${this.numSteps}`, 'end');
    for (const line of lines) {
      const points = [];
      const bucket = Math.max(1, Math.ceil(line.values.length / MAX_POINTS));
      for (let k = 0; k < line.values.length; k += bucket) {
        let v = -Infinity;
        for (let j = k; j < Math.min(k + bucket, line.values.length); ++j) {
          if (Number.isFinite(line.values[j])) v = Math.max(v, line.values[j]);
        }
        if (v > -Infinity && (kind !== 'log' || v > 0)) points.push(`${this.x(k + 1).toFixed(1)},${this.y(v).toFixed(1)}`);
      }
      element('polyline', { points: points.join(' '), fill: 'none', stroke: line.colour, 'stroke-width': 1.3 }, svg);
    }
    this.cursor = element('line', { y1: TOP, y2: HEIGHT - BOTTOM, stroke: '#e0362c', 'stroke-width': 1 }, svg);
    // The values at the cursor, one per line.
    const values = document.createElement('div');
    values.className = 'ws-values';
    this.valueSpans = lines.map((line) => {
      const item = document.createElement('span');
      item.className = 'ws-value-item';
      const swatch = document.createElement('i');
      swatch.style.background = line.colour;
      const value = document.createElement('span');
      value.className = 'ws-value';
      value.dataset.series = line.key;
      value.dataset.run = line.run;
      item.append(swatch, `${line.name} `, value);
      values.appendChild(item);
      return value;
    });
    box.appendChild(values);
    parent.appendChild(box);
  }

  // `step` counts the steps done at the shown frame: 0 at the initial state.
  setStep(step) {
    const visible = step >= 1 && step <= this.numSteps;
    this.cursor.setAttribute('visibility', visible ? 'visible' : 'hidden');
    if (visible) {
      const x = this.x(step).toFixed(1);
      this.cursor.setAttribute('x1', x);
      this.cursor.setAttribute('x2', x);
    }
    this.lines.forEach((line, i) => {
      this.valueSpans[i].textContent = step >= 1 ? formatValue(line.values[step - 1], this.kind) : '-';
    });
  }
}

// Every chart the summaries allow. Returns the charts (each has setStep).
export function buildCharts(parent, runs) {
  const withSummary = runs.map((run, i) => ({ run, i })).filter(({ run }) => run.summary && run.summary.series);
  const charts = [];
  if (withSummary.length === 0) {
    parent.textContent = 'No summary given (rodsim view --summary): no per-step charts.';
    return charts;
  }
  const perRun = (key, kind, title, unit) => {
    const lines = withSummary.filter(({ run }) => Array.isArray(run.summary.series[key])).map(({ run, i }) => ({
      name: runs.length > 1 ? run.label : '', colour: RUN_COLOURS[i % RUN_COLOURS.length],
      values: run.summary.series[key], key, run: i }));
    if (lines.length) charts.push(new Chart(parent, title, unit, kind, lines));
  };
  perRun('inner_iterations', 'count', 'Inner solver iterations per step', '');
  perRun('outer_iterations', 'count', 'Outer iterations per step', '');
  perRun('max_constraint_violation', 'log', 'Max constraint violation per step', 'log scale');
  perRun('active_contacts', 'count', 'Active contacts per step', '');
  for (const { run, i } of withSummary) {
    const seconds = run.summary.series.seconds;
    if (!seconds || typeof seconds !== 'object') continue;
    const lines = Object.keys(seconds).filter((stage) => Array.isArray(seconds[stage])).map((stage, k) => ({
      name: stage, colour: STAGE_COLOURS[k % STAGE_COLOURS.length], values: seconds[stage],
      key: `seconds.${stage}`, run: i }));
    if (lines.length) {
      charts.push(new Chart(parent, `Time per stage${runs.length > 1 ? `: ${run.label}` : ''}`, 'ms per step', 'ms', lines));
    }
  }
  return charts;
}
