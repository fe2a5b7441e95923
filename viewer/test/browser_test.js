// The viewer in a real headless Chromium (Debian's chromium-headless-shell, driven by
// puppeteer-core): against a --quick experiment's results served by `scenic view`, and against a
// live `scenic serve --http-port` driven by the Python example client.
//
// usage: SCENIC=build/bin/scenic node --test viewer/test/browser_test.js
// (SCENIC_BROWSER: another Chromium; default chromium-headless-shell, else chromium)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import puppeteer from 'puppeteer-core';
import * as data from '../data.js';
import { start as startProcess, tcpCall } from './support.js';

const HERE = path.dirname(fileURLToPath(import.meta.url));
const SCENIC = process.env.SCENIC;
const BROWSER = process.env.SCENIC_BROWSER ||
  ['/usr/bin/chromium-headless-shell', '/usr/bin/chromium'].find((p) => fs.existsSync(p));
const TOKEN = 's3cret';
const BACKGROUND = [0x15, 0x17, 0x1a];  // the page's background (scene.js)

let tmp, results, browser;
const processes = [];

const start = (command, args, pattern) => startProcess(command, args, pattern, processes);

async function open(url) {
  const page = await browser.newPage();
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(e.message));
  await page.setViewport({ width: 1200, height: 800 });
  await page.goto(url);
  return { page, errors };
}

const status = (page) => page.$eval('#status', (s) => ({ ...s.dataset, text: s.textContent }));
async function waitStatus(page, predicate, timeout = 60000) {
  const deadline = Date.now() + timeout;
  let s = await status(page);
  while (!predicate(s) && Date.now() < deadline) {
    await new Promise((r) => setTimeout(r, 100));
    s = await status(page);
  }
  return s;
}

// What the page draws per layer: points or instanced boxes.
const layerCounts = (page) => page.evaluate(() => {
  const counts = {};
  for (const [id, layer] of window.scenicView.layers) {
    const o = layer.object;
    if (!o) counts[id] = null;
    else if (o.isInstancedMesh) counts[id] = o.count;
    else if (o.geometry) counts[id] = o.geometry.attributes.position.count;
  }
  return counts;
});

const plyOf = (name) => data.parsePly(fs.readFileSync(path.join(results, name)).buffer.slice(0));
const header = (name) => Number(/element vertex (\d+)/.exec(fs.readFileSync(path.join(results, name)).subarray(0, 2000).toString('latin1'))[1]);
const csv = (name) => data.parseCsv(fs.readFileSync(path.join(results, name), 'utf8'));

before(async () => {
  assert.ok(SCENIC, 'set SCENIC to the scenic binary');
  assert.ok(BROWSER, 'no Chromium: apt-get install chromium-headless-shell (scripts/setup --tests)');
  tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'scenic-browser-'));
  results = path.join(tmp, 'results');
  execFileSync(SCENIC, ['experiment', '--quick', '--out', results], { stdio: 'ignore', timeout: 600000 });
  browser = await puppeteer.launch({ executablePath: BROWSER, headless: BROWSER.includes('headless-shell') ? 'shell' : true,
                                     args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] });
});

after(async () => {
  if (browser) await browser.close();
  for (const p of processes) p.kill('SIGTERM');
  if (tmp) fs.rmSync(tmp, { recursive: true, force: true });
});

async function resultsPage() {
  const { match } = await start(SCENIC, ['view', results, '--port', '0'], /http:\/\/127\.0\.0\.1:(\d+)\//);
  return match[0];
}

test('results: the page of a four-planner run is ready with no console error, its layers as large as the PLY files', async () => {
  const { page, errors } = await open(await resultsPage());
  const s = await waitStatus(page, (x) => ['ready', 'error'].includes(x.state));
  assert.equal(s.state, 'ready', s.text);
  assert.deepEqual(errors, []);
  assert.deepEqual(await page.$$eval('#planner option', (o) => o.map((x) => x.value)), ['scenic', 'rrtstar', 'prm', 'batch']);
  const counts = await layerCounts(page);
  assert.equal(counts.truth, header('ground_truth.ply'));
  assert.equal(counts.reconstruction, header('scenic_reconstruction.ply'));
  assert.equal(counts.pairs, header('scenic_pairs.ply'));
  const state = plyOf('scenic_voxels.ply').elements.vertex.properties.state;
  assert.equal(counts.occupied, state.filter((v) => v === 1).length);
  assert.equal(counts.frontier, state.filter((v) => v === 2).length);
  await page.close();
});

test("results: the slider's maximum is the pair count, and moving it shows the points of the pairs up to it", async () => {
  const { page } = await open(await resultsPage());
  await waitStatus(page, (x) => x.state === 'ready');
  const pairs = data.rowsOf(csv('pairs.csv'), 'scenic');
  assert.equal(Number(await page.$eval('#pair', (e) => e.max)), pairs.length);
  const ids = plyOf('scenic_pairs.ply').elements.vertex.properties.pair;
  let previous = -1;
  for (const k of [1, 3, pairs.length]) {
    await page.$eval('#pair', (e, v) => { e.value = String(v); e.dispatchEvent(new Event('input')); }, k);
    const s = await waitStatus(page, (x) => x.pair === String(k));
    assert.equal(s.pair, String(k));
    const shown = await page.evaluate(() => window.scenicView.layers.get('pairs').object.geometry.drawRange.count);
    assert.equal(shown, data.prefixUpToPair(ids, k));
    assert.ok(shown > previous, `pair ${k} shows ${shown} points, not more than ${previous}`);
    previous = shown;
  }
  await page.close();
});

test('results: the planner selector switches the data', async () => {
  const { page } = await open(await resultsPage());
  await waitStatus(page, (x) => x.state === 'ready');
  await page.select('#planner', 'rrtstar');
  const s = await waitStatus(page, (x) => x.planner === 'rrtstar');
  assert.equal(s.planner, 'rrtstar');
  const counts = await layerCounts(page);
  assert.equal(counts.reconstruction, header('rrtstar_reconstruction.ply'));
  assert.equal(counts.pairs, header('rrtstar_pairs.ply'));
  assert.equal(Number(await page.$eval('#pair', (e) => e.max)), data.rowsOf(csv('pairs.csv'), 'rrtstar').length);
  await page.close();
});

test('results: the screenshot has the background where nothing is and not where the reconstruction is', async () => {
  const { page } = await open(await resultsPage());
  await waitStatus(page, (x) => x.state === 'ready');
  const pixels = await page.evaluate(async () => {
    const view = window.scenicView;
    view.showOnly(['reconstruction']);
    const image = new Image();
    image.src = window.scenicScreenshot();
    await image.decode();
    const canvas = Object.assign(document.createElement('canvas'), { width: image.width, height: image.height });
    const g = canvas.getContext('2d');
    g.drawImage(image, 0, 0);
    const at = (x, y) => Array.from(g.getImageData(x, y, 1, 1).data.slice(0, 3));
    // Where the reconstruction's points land on screen (every 50th), and the corners.
    const positions = view.layers.get('reconstruction').object.geometry.attributes.position;
    const onPoints = [];
    for (let i = 0; i < positions.count; i += 50) {
      const v = new view.camera.position.constructor(positions.getX(i), positions.getY(i), positions.getZ(i)).project(view.camera);
      if (Math.abs(v.x) < 0.98 && Math.abs(v.y) < 0.98 && v.z < 1)
        onPoints.push(at(Math.round((v.x + 1) / 2 * image.width), Math.round((1 - v.y) / 2 * image.height)));
    }
    return { size: [image.width, image.height], corners: [at(1, 1), at(image.width - 2, 1), at(1, image.height - 2)], onPoints };
  });
  for (const c of pixels.corners) assert.ok(c.every((v, i) => Math.abs(v - BACKGROUND[i]) <= 2), `corner ${c} is not the background`);
  assert.ok(pixels.onPoints.length > 100, `${pixels.onPoints.length} points on screen`);
  const drawn = pixels.onPoints.filter((c) => c.some((v, i) => Math.abs(v - BACKGROUND[i]) > 8)).length;
  assert.ok(drawn > 0.8 * pixels.onPoints.length, `only ${drawn} of ${pixels.onPoints.length} points' pixels are drawn`);
  await page.close();
});

async function liveServer() {
  const { match } = await start(SCENIC, ['serve', '--port', '0', '--http-port', '0', '--token', TOKEN],
                                /listening on 127\.0\.0\.1:(\d+)\n.*live view at (http:\/\/127\.0\.0\.1:\d+\/)/s);
  return { tcp: Number(match[1]), url: match[2] };
}

test("live: the page's map version rises as the example client observes and plans", async () => {
  const server = await liveServer();
  const { page, errors } = await open(`${server.url}#token=${TOKEN}`);
  const example = spawn('/usr/bin/python3', [path.join(HERE, '..', '..', 'clients', 'python', 'example_two_agents.py'),
    '--port', String(server.tcp), '--token', TOKEN, '--scenic', SCENIC, '--iterations', '3'], { stdio: 'ignore' });
  const exited = new Promise((resolve) => example.on('exit', resolve));
  const seen = [];
  let done = false;
  exited.then(() => { done = true; });
  while (!done) {
    const s = await status(page);
    if (s.version && seen[seen.length - 1] !== Number(s.version)) seen.push(Number(s.version));
    await new Promise((r) => setTimeout(r, 100));
  }
  assert.equal(await exited, 0, 'the example client failed');
  const [, stats] = await tcpCall(server.tcp, [{ op: 'auth', token: TOKEN }, { op: 'map_stats' }]);
  const last = await waitStatus(page, (x) => Number(x.version) === stats.result.version, 30000);
  assert.equal(Number(last.version), stats.result.version);
  if (seen[seen.length - 1] !== Number(last.version)) seen.push(Number(last.version));
  assert.ok(seen.length >= 3, `the page showed versions ${seen}: it did not follow the observations`);
  for (let i = 1; i < seen.length; ++i) assert.ok(seen[i] > seen[i - 1], `versions ${seen} do not rise`);
  assert.equal(Number(last.occupied), stats.result.occupied);
  // SwiftShader draws on the server's cores: the live view goes without multisampling there, and
  // #antialias=on brings it back.
  assert.equal(await page.evaluate(() => window.scenicView.antialias), false);
  assert.deepEqual(errors, []);
  await page.close();
  const { page: sharp } = await open(`${server.url}#token=${TOKEN}&antialias=on`);
  assert.equal(await sharp.evaluate(() => window.scenicView.antialias), true);
  await sharp.close();
});

test('live: a malformed WebSocket message gets the protocol error and the session goes on; a wrong token is refused', async () => {
  const server = await liveServer();
  await tcpCall(server.tcp, [{ op: 'auth', token: TOKEN }, { op: 'configure', agents: [{ position: [1, 1, 1], quaternion: [1, 0, 0, 0] }] }]);
  const { page } = await open(`${server.url}#token=${TOKEN}`);
  assert.equal((await waitStatus(page, (x) => x.state === 'ready')).state, 'ready');
  const replies = await page.evaluate((token) => new Promise((resolve) => {
    const ws = new WebSocket(`ws://${location.host}/ws`);
    const got = [];
    const steps = [JSON.stringify({ op: 'auth', token }), '{"op": "map_stats"', JSON.stringify({ id: 3, op: 'map_stats' })];
    ws.onopen = () => ws.send(steps.shift());
    ws.onmessage = (m) => {
      got.push(JSON.parse(m.data));
      if (steps.length) ws.send(steps.shift());
      else { ws.close(); resolve(got); }
    };
  }), TOKEN);
  assert.equal(replies[1].ok, false);
  assert.equal(replies[1].error.code, 'parse_error');
  assert.equal(replies[2].ok, true);  // the same connection and session go on
  assert.equal(replies[2].result.version, 1);
  assert.equal((await status(page)).state, 'ready');
  const wrong = (await open(`${server.url}#token=nope`)).page;
  const s = await waitStatus(wrong, (x) => x.state === 'error', 30000);
  assert.equal(s.state, 'error');
  assert.match(s.text, /unauthorized/);
  await page.close();
  await wrong.close();
});
