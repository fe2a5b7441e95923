// The viewer's data layer on hand-built inputs: a binary PLY, CSV quoting, labels, the state
// after pair k.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as data from '../data.js';

// A PLY as scenic writes it: float x y z, uchar rgb, float scalars; optionally edges.
function ply(vertices, scalarNames = [], edges = []) {
  const header = ['ply', 'format binary_little_endian 1.0', 'comment written by scenic', `element vertex ${vertices.length}`,
    'property float x', 'property float y', 'property float z', 'property uchar red', 'property uchar green',
    'property uchar blue', ...scalarNames.map((n) => `property float ${n}`)];
  if (edges.length) header.push(`element edge ${edges.length}`, 'property int vertex1', 'property int vertex2');
  header.push('end_header', '');
  const head = new TextEncoder().encode(header.join('\n'));
  const stride = 15 + 4 * scalarNames.length;
  const buffer = new ArrayBuffer(head.length + stride * vertices.length + 8 * edges.length);
  new Uint8Array(buffer).set(head);
  const view = new DataView(buffer);
  let o = head.length;
  for (const v of vertices) {
    for (const x of v.p) { view.setFloat32(o, x, true); o += 4; }
    for (const c of v.c) view.setUint8(o++, c);
    for (const s of v.s ?? []) { view.setFloat32(o, s, true); o += 4; }
  }
  for (const [a, b] of edges) { view.setInt32(o, a, true); view.setInt32(o + 4, b, true); o += 8; }
  return buffer;
}

test('a binary PLY reads back its positions, colours, scalars and edges', () => {
  const buffer = ply([{ p: [1, 2, 3], c: [255, 0, 51], s: [0.5, 7] }, { p: [-1, 0.25, 4], c: [0, 255, 0], s: [-1, 8] }],
                     ['error', 'pair'], [[0, 1]]);
  const v = data.vertices(data.parsePly(buffer));
  assert.equal(v.count, 2);
  assert.deepEqual([...v.positions], [1, 2, 3, -1, 0.25, 4]);
  assert.deepEqual([...v.colors].map((x) => Math.round(x * 255)), [255, 0, 51, 0, 255, 0]);
  assert.deepEqual([...v.scalars.error], [0.5, -1]);
  assert.deepEqual([...v.scalars.pair], [7, 8]);
  assert.deepEqual([v.edges.from[0], v.edges.to[0]], [0, 1]);
});

test('past maxVertices a PLY keeps every stride-th vertex (level of detail), and its edges whole', () => {
  const vertices = Array.from({ length: 10 }, (_, i) => ({ p: [i, 0, 0], c: [i, 0, 0], s: [i / 10] }));
  const ply = data.parsePly(ply10(vertices), { maxVertices: 4 });
  const v = data.vertices(ply);
  assert.equal(v.stride, 3);
  assert.equal(v.total, 10);
  assert.deepEqual([...v.scalars.x], [0, 3, 6, 9]);
  assert.deepEqual([...v.scalars.error].map((x) => Math.round(x * 10)), [0, 3, 6, 9]);
  assert.equal(ply.elements.edge.count, 2);
  assert.equal(data.parsePly(ply10(vertices)).elements.vertex.count, 10);  // no limit: every vertex
});

function ply10(vertices) { return ply(vertices, ['error'], [[0, 1], [8, 9]]); }

test('a broken PLY is refused with a reason', () => {
  assert.throws(() => data.parsePly(new TextEncoder().encode('hello').buffer), /end_header/);
  assert.throws(() => data.parsePly(new TextEncoder().encode('ply\nformat ascii 1.0\nend_header\n').buffer), /ascii/);
  const whole = ply([{ p: [1, 2, 3], c: [1, 2, 3] }]);
  assert.throws(() => data.parsePly(whole.slice(0, whole.byteLength - 2)), /truncated/);
});

test('CSV fields may be quoted, with commas, quotes and newlines inside', () => {
  const rows = data.parseCsv('planner,reason,kept\nscenic,"rectifiable: a, b",20000\nprm,"say ""no""\nthen",0\n');
  assert.deepEqual(rows, [{ planner: 'scenic', reason: 'rectifiable: a, b', kept: '20000' },
                          { planner: 'prm', reason: 'say "no"\nthen', kept: '0' }]);
});

test('run labels name a planner and, in a gamma sweep, its gamma', () => {
  assert.deepEqual(data.parseLabel('scenic_gamma0.3'), { planner: 'scenic', gamma: 0.3 });
  assert.deepEqual(data.parseLabel('rrtstar'), { planner: 'rrtstar', gamma: null });
  const rows = [{ planner: 'scenic', gamma: '0.3' }, { planner: 'scenic', gamma: '1' }, { planner: 'prm', gamma: '0.3' }];
  assert.equal(data.rowsOf(rows, 'scenic_gamma1').length, 1);
  assert.equal(data.rowsOf(rows, 'scenic').length, 2);
  assert.deepEqual(data.runLabels({ planners: { batch: {}, prm: {}, scenic: {} } }, [{ planner: 'scenic' }, { planner: 'prm' }]),
                   ['scenic', 'prm', 'batch']);  // the order they ran; a run without rows last
});

test("a run's files come from the manifest, particle snapshots in iteration order", () => {
  const files = ['scenic_reconstruction.ply', 'scenic_particles_iter50.ply', 'scenic_particles_iter1.ply',
                 'scenic_gamma0.3_voxels.ply', 'scenic_particles_iter10.ply', 'prm_pairs.ply'];
  const runs = data.runFiles(files, ['scenic', 'prm']);
  assert.equal(runs.scenic.reconstruction, 'scenic_reconstruction.ply');
  assert.equal(runs.scenic.voxels, null);  // scenic_gamma0.3_voxels.ply is another run's
  assert.deepEqual(runs.scenic.particles.map((p) => p.iteration), [1, 10, 50]);
  assert.equal(runs.prm.pairs, 'prm_pairs.ply');
});

test('the points of pairs <= k are a prefix of the pair-ordered samples', () => {
  const ids = [1, 1, 2, 4, 4, 4, 5];
  assert.deepEqual([0, 1, 2, 3, 4, 5, 9].map((k) => data.prefixUpToPair(ids, k)), [0, 2, 3, 3, 6, 7, 7]);
});

test('the state after pair k: its row, the goals so far and the particle snapshot before it', () => {
  const pairs = [{ pair: '1', kind: 'initial' }, { pair: '2', kind: 'sfm' }, { pair: '3', kind: 'stereo' }];
  const goal = (iteration, agent, before, x) => ({ iteration: String(iteration), agent: String(agent), pairs_before: String(before),
    has_goal: '1', goal_x: String(x), goal_y: '0', goal_z: '1', goal_cost: '0.7' });
  const iterations = [goal(1, 0, 1, 0.1), goal(1, 1, 1, 0.2), goal(2, 0, 2, 0.3), { ...goal(2, 1, 2, 9), has_goal: '0' },
                      goal(3, 0, 3, 0.5)];
  const particles = [{ iteration: 1, file: 'a' }, { iteration: 2, file: 'b' }, { iteration: 3, file: 'c' }];
  const s = data.stateAtPair(2, pairs, iterations, particles);
  assert.equal(s.pair.kind, 'sfm');
  assert.equal(s.iteration, 2);
  assert.equal(s.goals.length, 3);  // iteration 2's agent 1 had no goal
  assert.deepEqual(s.currentGoals.map((g) => [g.agent, g.position[0]]), [[0, 0.3], [1, 0.2]]);
  assert.equal(s.particles.file, 'b');
  assert.equal(data.stateAtPair(0, pairs, iterations, particles).pair, null);
});

test('the colour ramp matches the PLY colours: blue, cyan, green, yellow, red', () => {
  assert.deepEqual(data.ramp(0), [0, 0, 1]);
  assert.deepEqual(data.ramp(0.5), [0, 1, 0]);
  assert.deepEqual(data.ramp(1), [1, 0, 0]);
  assert.deepEqual(data.ramp(7), [1, 0, 0]);
});
