// What the browser viewer costs, in a real headless Chromium (software GL here, so an upper bound
// of a desktop browser's), as JSON on stdout:
// - results: per planner of RESULTS_DIR, the bytes its page reads and the seconds from opening the
//   page to its status "ready" (every file fetched and parsed, the scene drawn), median of 3;
// - large: the same run with a synthetic 5,000,000-point reconstruction (the run's own points,
//   repeated with 2 cm of jitter), its layer on: seconds to ready, what is drawn (level of
//   detail), and the time per step with the pair slider moving (input to the frame after it is
//   drawn, at the interactive level of detail: median, p95, max over 60 steps), with the
//   reconstruction's layer on and off;
// - live: `scenic demo`'s room map loaded into a `scenic serve --http-port` session: the live
//   page's seconds to ready, and the `snapshot` reply's bytes and latency (in the page's own
//   WebSocket) per max_voxels.
//
// usage: node viewer/bench/load.js SCENIC_BINARY RESULTS_DIR   (run `npm ci` in viewer/ first)
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import puppeteer from 'puppeteer-core';
import * as data from '../data.js';
import { start as startProcess, tcpCall } from '../test/support.js';

const [SCENIC, RESULTS] = process.argv.slice(2);
if (!SCENIC || !RESULTS) throw new Error('usage: node viewer/bench/load.js SCENIC_BINARY RESULTS_DIR');
const BROWSER = process.env.SCENIC_BROWSER || ['/usr/bin/chromium-headless-shell', '/usr/bin/chromium'].find((p) => fs.existsSync(p));
const children = [];
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];
const quantile = (v, q) => [...v].sort((a, b) => a - b)[Math.min(v.length - 1, Math.round(q * (v.length - 1)))];
const round = (x, d = 3) => Math.round(x * 10 ** d) / 10 ** d;

const start = async (args, pattern) => (await startProcess(SCENIC, args, pattern, children)).match;

async function timeToReady(browser, url, extra = async () => null) {
  const page = await browser.newPage();
  await page.setViewport({ width: 1200, height: 800 });
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => ['ready', 'error'].includes(document.getElementById('status').dataset.state), { timeout: 300000, polling: 50 });
  const seconds = (Date.now() - t0) / 1000;
  const status = await page.$eval('#status', (s) => ({ ...s.dataset, text: s.textContent }));
  if (status.state !== 'ready') throw new Error(`${url}: ${status.text}`);
  const more = await extra(page);
  await page.close();
  return { seconds, status, more };
}

async function resultsLoad(browser) {
  const [url] = await start(['view', RESULTS, '--port', '0'], /http:\/\/127\.0\.0\.1:\d+\//);
  const labels = Object.keys(JSON.parse(fs.readFileSync(path.join(RESULTS, 'summary.json'))).planners);
  const files = fs.readdirSync(RESULTS);
  const shared = ['summary.json', 'metrics.csv', 'pairs.csv', 'iterations.csv', 'ground_truth.ply'].filter((f) => files.includes(f));
  const out = {};
  for (const label of labels) {
    const own = files.filter((f) => f.startsWith(`${label}_`) && f.endsWith('.ply') && !f.includes('_particles_iter'));
    const times = [];
    for (let i = 0; i < 3; ++i) times.push((await timeToReady(browser, `${url}?planner=${label}`)).seconds);
    out[label] = { bytes: [...own, ...shared].reduce((sum, f) => sum + fs.statSync(path.join(RESULTS, f)).size, 0),
                   seconds_to_ready: round(median(times)) };
  }
  return out;
}

// RESULTS with scenic's reconstruction replaced by `count` points: its own, repeated with jitter.
function largeResults(dir, count) {
  fs.mkdirSync(dir);
  // Copies, not symlinks: the viewer serves nothing that resolves outside its folder.
  for (const f of fs.readdirSync(RESULTS)) if (f !== 'scenic_reconstruction.ply') fs.copyFileSync(path.join(RESULTS, f), path.join(dir, f));
  const source = data.vertices(data.parsePly(fs.readFileSync(path.join(RESULTS, 'scenic_reconstruction.ply')).buffer.slice(0)));
  const head = Buffer.from(`ply\nformat binary_little_endian 1.0\ncomment synthetic: ${source.count} points repeated\n` +
    `element vertex ${count}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n` +
    'property uchar blue\nproperty float error\nend_header\n', 'ascii');
  const body = Buffer.alloc(19 * count);
  let seed = 1;
  const jitter = () => { seed = (seed * 1103515245 + 12345) % 2147483648; return (seed / 2147483648 - 0.5) * 0.04; };
  for (let i = 0; i < count; ++i) {
    const j = i % source.count, o = 19 * i;
    for (let c = 0; c < 3; ++c) body.writeFloatLE(source.positions[3 * j + c] + jitter(), o + 4 * c);
    for (let c = 0; c < 3; ++c) body.writeUInt8(Math.round(source.colors[3 * j + c] * 255), o + 12 + c);
    body.writeFloatLE(source.scalars.error[j], o + 15);
  }
  fs.writeFileSync(path.join(dir, 'scenic_reconstruction.ply'), Buffer.concat([head, body]));
}

async function largeLoad(browser, tmp) {
  const dir = path.join(tmp, 'large');
  largeResults(dir, 5000000);
  const [url] = await start(['view', dir, '--port', '0'], /http:\/\/127\.0\.0\.1:\d+\//);
  const r = await timeToReady(browser, `${url}?planner=scenic&layers=truth,reconstruction,pairs,cameras,current,goals,particles`, (page) =>
    page.evaluate(async () => {
      const slider = document.getElementById('pair');
      const max = Number(slider.max);
      const frame = () => new Promise((resolve) => requestAnimationFrame(() => resolve()));
      const steps = async () => {
        const times = [];
        for (let i = 0; i < 60; ++i) {
          const k = 1 + ((i * 7) % max);
          const t0 = performance.now();
          slider.value = String(k);
          slider.dispatchEvent(new Event('input'));
          while (document.getElementById('status').dataset.pair !== String(k)) await frame();
          await frame();
          times.push(performance.now() - t0);
        }
        return times;
      };
      const withReconstruction = await steps();
      const drawn = window.scenicView.layers.get('reconstruction').object.geometry.attributes.position.count;
      window.scenicView.showOnly(['truth', 'pairs', 'cameras', 'current', 'goals', 'particles']);
      const without = await steps();
      return { steps: withReconstruction, without, drawn };
    }));
  const ms = (v) => ({ median: round(median(v), 1), p95: round(quantile(v, 0.95), 1), max: round(Math.max(...v), 1) });
  return { points: 5000000, drawn: r.more.drawn, seconds_to_ready: round(r.seconds), status: r.status.text,
           slider_step_ms: ms(r.more.steps), slider_step_ms_reconstruction_off: ms(r.more.without) };
}

async function liveLoad(browser, tmp) {
  const maps = path.join(tmp, 'maps');
  execFileSync(SCENIC, ['demo', '--out', maps, '--scans', '24', '--rays', '200000'], { stdio: 'ignore' });
  const m = await start(['serve', '--port', '0', '--http-port', '0', '--data-root', maps],
                        /listening on 127\.0\.0\.1:(\d+)\n.*live view at (http:\/\/127\.0\.0\.1:\d+\/)/s);
  const replies = await tcpCall(Number(m[1]), [
    { op: 'configure', agents: [{ position: [3, 2.5, 1.2], quaternion: [1, 0, 0, 0] }], particles: 1000, seed: 1 },
    { op: 'load_map', file: 'demo.scmap' }, { op: 'map_stats' }]);
  const stats = replies[2].result;
  const times = [];
  let snapshots = null;
  for (let i = 0; i < 3; ++i) {
    const r = await timeToReady(browser, m[2], (page) => (i > 0 ? null : page.evaluate(() => new Promise((resolve) => {
      const ws = new WebSocket(`ws://${location.host}/ws`);
      const limits = [2000000, 200000, 150000, 50000, 10000];
      const out = {};
      let at = 0, repeat = 0, t0 = 0, latencies = [];
      const next = () => { t0 = performance.now(); ws.send(JSON.stringify({ op: 'snapshot', max_voxels: limits[at] })); };
      ws.onopen = next;
      ws.onmessage = (msg) => {
        latencies.push(performance.now() - t0);
        if (++repeat === 3) {
          const result = JSON.parse(msg.data).result;
          out[limits[at]] = { bytes: msg.data.length, level: result.level, cell_m: result.cell,
                              seconds: [...latencies].sort((a, b) => a - b)[1] / 1000 };
          repeat = 0; latencies = [];
          if (++at === limits.length) { ws.close(); resolve(out); return; }
        }
        next();
      };
    }))));
    times.push(r.seconds);
    if (r.more) snapshots = r.more;
  }
  return { map: { occupied: stats.occupied, frontier: stats.frontier, points: stats.points },
           page_seconds_to_ready: round(median(times)), snapshot: snapshots };
}

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'scenic-viewer-bench-'));
const browser = await puppeteer.launch({ executablePath: BROWSER, headless: BROWSER.includes('headless-shell') ? 'shell' : true,
                                         args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
                                         protocolTimeout: 600000 });
try {
  const report = { browser: await browser.version(), cpus: os.cpus().length, results: await resultsLoad(browser),
                   large: await largeLoad(browser, tmp), live: await liveLoad(browser, tmp) };
  console.log(JSON.stringify(report, null, 2));
} finally {
  await browser.close();
  for (const c of children) c.kill('SIGTERM');
  fs.rmSync(tmp, { recursive: true, force: true });
}
