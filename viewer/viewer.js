// The viewer page: an experiment's results folder (`scenic view`) or a live server session
// (`scenic serve --http-port`), told apart by api/manifest.
import * as data from './data.js';
import { View, THREE, points, boxes, segments, frustumLines, octahedron, AGENT_COLORS, OUTLIER } from './scene.js';
import { drawPlot } from './plot.js';
import { startLive } from './live.js';

const params = new URLSearchParams(location.search);
const capture = params.get('capture') === '1';
const $ = (id) => document.getElementById(id);
const statusBox = $('status');

export function setStatus(text, state = 'ready', extra = {}) {
  statusBox.textContent = text;
  statusBox.dataset.state = state;
  for (const [k, v] of Object.entries(extra)) statusBox.dataset[k] = String(v);
}

async function fetchOk(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
  return response;
}
const fetchJson = async (url) => (await fetchOk(url)).json();
const fetchText = async (url) => (await fetchOk(url)).text();
// Points beyond this many are drawn by level of detail (every n-th), so that a reconstruction of
// millions of points neither exhausts the page nor slows every frame.
const MAX_DRAWN = 1500000;
const INTERACTIVE_POINTS = 100000;
const fetchPly = async (url, maxVertices = MAX_DRAWN) =>
  data.vertices(data.parsePly(await (await fetchOk(url)).arrayBuffer(), { maxVertices }));

// In capture mode the page reports to `scenic view --screenshot`: the picture, or why not.
async function report(error) {
  if (!capture) return;
  if (error) {
    await fetch('api/screenshot', { method: 'POST', body: String(error.message ?? error) });
    return;
  }
  const blob = await (await fetch(screenshot(window.scenicView))).blob();
  await fetch('api/screenshot', { method: 'POST', body: blob });
}

// The picture the screenshot button saves (and `scenic view --screenshot` writes): the 3D canvas.
function screenshot(view) {
  view.render();
  return view.renderer.domElement.toDataURL('image/png');
}

function screenshotButton(view, name) {
  window.scenicScreenshot = () => screenshot(view);  // for tests: the button's picture
  $('screenshot').addEventListener('click', () => {
    const link = document.createElement('a');
    link.download = name();
    link.href = screenshot(view);
    link.click();
  });
}

// Point colours by error: the PLY's ramp, outliers (error < 0: nearest surface unseen; or past the
// inlier threshold) in their own colour.
function errorColors(ply, threshold) {
  const colors = ply.colors ? ply.colors.slice() : new Float32Array(3 * ply.count).fill(0.8);
  const error = ply.scalars.error;
  if (error)
    for (let i = 0; i < ply.count; ++i)
      if (error[i] < 0 || error[i] > threshold) colors.set(OUTLIER, 3 * i);
  return colors;
}

class ResultsPage {
  constructor(view, manifest) {
    this.view = view;
    this.files = manifest.files;
    this.particleCache = new Map();
    this.pair = 0;
  }

  async load() {
    this.summary = await fetchJson('results/summary.json');
    const csv = async (name) => (this.files.includes(name) ? data.parseCsv(await fetchText(`results/${name}`)) : []);
    [this.metrics, this.pairRows, this.iterationRows] = await Promise.all(['metrics.csv', 'pairs.csv', 'iterations.csv'].map(csv));
    this.labels = data.runLabels(this.summary, this.metrics);
    if (!this.labels.length) throw new Error('summary.json lists no run');
    this.runs = data.runFiles(this.files, this.labels);
    this.threshold = this.summary.parameters?.inlier_threshold ?? 0.05;
    this.voxelSize = this.summary.voxel_size ?? 0.05;
    const camera = this.summary.camera ?? { width: 640, height: 480, fx: 554.256, fy: 554.256 };
    this.tanX = camera.width / (2 * camera.fx);
    this.tanY = camera.height / (2 * camera.fy);
    if (this.files.includes('ground_truth.ply')) {
      const truth = await fetchPly('results/ground_truth.ply');
      this.view.setLayer('truth', points(truth.positions, null, 0.012, 0x3c414a), true);
      this.truthBox = new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(truth.positions, 3));
    }
    const select = $('planner');
    for (const label of this.labels) select.add(new Option(label, label));
    const wanted = params.get('planner') ?? (this.labels.includes('scenic') ? 'scenic' : this.labels[0]);
    if (!this.labels.includes(wanted)) throw new Error(`planner ${wanted}: the results hold ${this.labels.join(', ')}`);
    select.value = wanted;
    select.addEventListener('change', () => this.selectRun(select.value).catch(fail));
    $('pair').addEventListener('input', () => this.showPair(Number($('pair').value)).catch(fail));
    $('play').addEventListener('click', () => this.togglePlay());
    $('reset').addEventListener('click', () => this.view.fit(null));
    screenshotButton(this.view, () => `${this.label}_pair${this.pair}.png`);
    await this.selectRun(wanted, params.has('pair') ? Number(params.get('pair')) : null);
    this.view.fit(this.truthBox ?? null);
  }

  async selectRun(label, pair = null) {
    this.label = label;
    const run = this.runs[label];
    const ply = (name) => (run[name] ? fetchPly(`results/${run[name]}`) : null);
    const [reconstruction, samples, voxels, trajectories] = await Promise.all(
      ['reconstruction', 'pairs', 'voxels', 'trajectories'].map(ply));
    this.pairsOfRun = data.rowsOf(this.pairRows, label).sort((a, b) => Number(a.pair) - Number(b.pair));
    this.iterationsOfRun = data.rowsOf(this.iterationRows, label);
    this.metricsOfRun = data.rowsOf(this.metrics, label);
    this.drawRun(reconstruction, samples, voxels, trajectories);
    this.detail = [['reconstruction', reconstruction], ['voxels', voxels]]
      .filter(([, ply]) => ply && ply.stride > 1)
      .map(([name, ply]) => `${name}: every ${ply.stride}th of ${ply.total.toLocaleString('en')} drawn`).join('; ');
    const last = this.pairsOfRun.length ? Number(this.pairsOfRun[this.pairsOfRun.length - 1].pair) : 0;
    if (pair !== null && (!Number.isInteger(pair) || pair < 0 || pair > last))
      throw new Error(`pair ${pair}: the run ${label} has pairs 0 to ${last}`);
    $('pair').max = String(last);
    await this.showPair(pair ?? last);
  }

  drawRun(reconstruction, samples, voxels, trajectories) {
    const v = this.view;
    v.setLayer('reconstruction', reconstruction ? points(reconstruction.positions, errorColors(reconstruction, this.threshold), 0.012) : null, false);
    this.samples = samples;
    v.setLayer('pairs', samples ? points(samples.positions, errorColors(samples, this.threshold), 0.03) : null, true);
    const state = voxels?.scalars.state;
    const centres = (s) => (voxels ? voxels.positions.filter((_, i) => state[Math.floor(i / 3)] === s) : new Float32Array());
    v.setLayer('occupied', voxels ? boxes(centres(1), this.voxelSize * 0.9, 0xb8bcc4) : null, false);
    v.setLayer('frontier', voxels ? boxes(centres(2), this.voxelSize * 0.9, 0xf0a020, 0.35) : null, false);
    v.setLayer('trajectories', trajectories ? this.trajectoryLines(trajectories) : null, true);
    v.setLayer('cameras', this.frusta(), true);
  }

  trajectoryLines(t) {
    const positions = [], colors = [];
    const agent = t.scalars.agent;
    for (let e = 0; e < (t.edges?.from.length ?? 0); ++e) {
      const c = new THREE.Color(AGENT_COLORS[agent[t.edges.from[e]] % AGENT_COLORS.length]);
      for (const i of [t.edges.from[e], t.edges.to[e]]) {
        positions.push(t.positions[3 * i], t.positions[3 * i + 1], t.positions[3 * i + 2]);
        colors.push(c.r, c.g, c.b);
      }
    }
    return segments(new Float32Array(positions), new Float32Array(colors));
  }

  // Every pair's two frusta, in pair order (a prefix is "the cameras of pairs <= k"): stereo pairs
  // green, structure-from-motion pairs white, the rest grey.
  frusta() {
    const positions = [], colors = [];
    const kinds = { stereo: [0.3, 0.9, 0.4], sfm: [0.85, 0.85, 0.9] };
    for (const row of this.pairsOfRun) {
      const c = kinds[row.kind] ?? [0.5, 0.5, 0.55];
      for (const cam of data.pairCameras(row)) {
        if (!cam.position.every(Number.isFinite)) continue;
        const lines = frustumLines(cam.position, cam.quaternion, this.tanX, this.tanY, 0.25);
        positions.push(...lines);
        for (let i = 0; i < lines.length / 3; ++i) colors.push(...c);
      }
    }
    this.frustumVertices = positions.length / 3 / Math.max(1, this.pairsOfRun.length);
    return segments(new Float32Array(positions), new Float32Array(colors));
  }

  async showPair(k) {
    this.pair = k;
    $('pair').value = String(k);
    $('pair-label').textContent = `pair ${k} of ${$('pair').max}`;
    const v = this.view;
    const sampleLayer = v.layers.get('pairs')?.object;
    if (sampleLayer && this.samples) sampleLayer.geometry.setDrawRange(0, data.prefixUpToPair(this.samples.scalars.pair, k));
    const frustumLayer = v.layers.get('cameras')?.object;
    const shown = this.pairsOfRun.filter((r) => Number(r.pair) <= k).length;
    if (frustumLayer) frustumLayer.geometry.setDrawRange(0, shown * this.frustumVertices);
    const state = data.stateAtPair(k, this.pairsOfRun, this.iterationsOfRun, this.runs[this.label].particles);
    this.drawCurrentPair(state);
    this.drawGoals(state);
    await this.drawParticles(state);
    this.pairInfo(state);
    this.drawPlots();
    this.interactiveDetail();
    v.render();
    setStatus(`${this.label}: pair ${k}, iteration ${state.iteration}${this.detail ? ` (${this.detail})` : ''}`, 'ready',
              { planner: this.label, pair: k });
  }

  // While the slider moves, the large point layers draw a prefix of INTERACTIVE_POINTS (their rows
  // are in no spatial order, so a prefix is a thinner sample of the whole); a second after the
  // last move they are drawn in full again.
  interactiveDetail() {
    if (capture) return;  // a picture is drawn in full
    const large = ['reconstruction', 'truth'].map((id) => this.view.layers.get(id)?.object)
      .filter((o) => o && o.geometry.attributes.position.count > INTERACTIVE_POINTS);
    if (!large.length) return;
    for (const o of large) o.geometry.setDrawRange(0, INTERACTIVE_POINTS);
    clearTimeout(this.fullDetail);
    this.fullDetail = setTimeout(() => {
      for (const o of large) o.geometry.setDrawRange(0, Infinity);
      this.view.render();
    }, 1000);
  }

  drawCurrentPair(state) {
    if (!state.pair) return this.view.setLayer('current', null, true);
    const lines = data.pairCameras(state.pair).flatMap((c) => frustumLines(c.position, c.quaternion, this.tanX, this.tanY, 0.45));
    this.view.setLayer('current', segments(new Float32Array(lines), null, 0xffe040), true);
  }

  drawGoals(state) {
    const group = new THREE.Group();
    for (const g of state.currentGoals) group.add(octahedron(g.position, 0.09, AGENT_COLORS[g.agent % AGENT_COLORS.length]));
    const earlier = state.goals.flatMap((g) => g.position);
    if (earlier.length) group.add(points(new Float32Array(earlier), null, 0.05, 0xd0d0ff));
    this.view.setLayer('goals', group, true);
  }

  async drawParticles(state) {
    if (!state.particles) return this.view.setLayer('particles', null, true);
    const file = state.particles.file;
    if (!this.particleCache.has(file)) this.particleCache.set(file, await fetchPly(`results/${file}`));
    const set = this.particleCache.get(file);
    const layer = points(set.positions, set.colors, 0.035);
    layer.userData.iteration = state.particles.iteration;
    this.view.setLayer('particles', layer, true);
  }

  pairInfo(state) {
    const table = $('pair-info');
    table.replaceChildren();
    const row = state.pair;
    const fields = row ? [['kind', row.kind], ['points kept', row.kept], ['matched', row.matched], ['matcher', row.matcher],
      ['co-visible share', Number(row.covisible_fraction).toFixed(3)], ['baseline (m)', Number(row.baseline_m).toFixed(3)],
      ['new coverage', Number(row.new_coverage).toFixed(4)], ['stereo cost', row.stereo_cost]] : [['pair', 'none']];
    for (const [k, v] of fields) table.insertRow().append(...[k, v].map((t) => Object.assign(document.createElement('td'), { textContent: t })));
  }

  drawPlots() {
    const curves = (column) => this.labels.map((label) => ({ label, points: data.series(data.rowsOf(this.metrics, label), column),
                                                             bold: label === this.label }));
    drawPlot($('plot-coverage'), 'coverage', curves('coverage'), this.pair);
    drawPlot($('plot-error'), 'mean error (m)', curves('mean_error'), this.pair);
    drawPlot($('plot-outliers'), 'outlier ratio', curves('outlier_ratio'), this.pair);
  }

  togglePlay() {
    if (this.timer) {
      clearInterval(this.timer);
      this.timer = null;
      $('play').textContent = 'play';
      return;
    }
    $('play').textContent = 'pause';
    this.timer = setInterval(() => {
      const next = this.pair + 1;
      if (next > Number($('pair').max)) return this.togglePlay();
      this.showPair(next).catch(fail);
    }, 200);
  }
}

// The "cut above z" slider over the scene's height range (its top: no cut); the URL's cut=Z.
function cutSlider(view, box) {
  if (!box || box.isEmpty()) return;
  const slider = $('cut');
  const top = box.max.z + 0.05;
  slider.min = String(Math.floor(box.min.z * 20) / 20);
  slider.max = String(Math.ceil(top * 20) / 20);
  const apply = () => {
    const z = Number(slider.value);
    const none = z >= Number(slider.max);
    $('cut-label').textContent = none ? 'no cut' : `${z.toFixed(2)} m`;
    view.setCut(none ? null : z);
  };
  slider.value = params.has('cut') ? params.get('cut') : slider.max;
  slider.addEventListener('input', apply);
  apply();
}

function fail(error) {
  console.error(error);
  setStatus(`error: ${error.message ?? error}`, 'error');
  report(error);
}

async function main() {
  if (capture) document.body.classList.add('capture');
  const size = capture && params.has('size') ? params.get('size').split('x').map(Number) : null;
  const antialias = new URLSearchParams(location.hash.slice(1)).get('antialias') ?? 'auto';
  const view = new View($('view'), $('layers'), size, antialias);
  window.scenicView = view;
  const manifest = await fetchJson('api/manifest');
  $('mode').textContent = manifest.mode === 'live' ? 'live' : manifest.folder ?? '';
  if (manifest.mode === 'live') {
    $('results-controls').hidden = true;
    $('plots').hidden = true;
    screenshotButton(view, () => 'scenic_live.png');
    $('reset').addEventListener('click', () => view.fit(null));
    return startLive(view, manifest, setStatus, (box) => cutSlider(view, box));
  }
  const page = new ResultsPage(view, manifest);
  await page.load();
  cutSlider(view, page.truthBox);
  if (params.has('layers')) view.showOnly(params.get('layers').split(','));
  view.render();
  await report(null);
}

main().catch(fail);
