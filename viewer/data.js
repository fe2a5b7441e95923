// The viewer's data layer: the experiment's files (binary PLY, CSV) read into plain arrays, and the
// state after pair k. No DOM, no three.js: the node tests (viewer/test/) run it as the page does.

const PLY_TYPES = {
  char: [1, 'getInt8'], int8: [1, 'getInt8'], uchar: [1, 'getUint8'], uint8: [1, 'getUint8'],
  short: [2, 'getInt16'], int16: [2, 'getInt16'], ushort: [2, 'getUint16'], uint16: [2, 'getUint16'],
  int: [4, 'getInt32'], int32: [4, 'getInt32'], uint: [4, 'getUint32'], uint32: [4, 'getUint32'],
  float: [4, 'getFloat32'], float32: [4, 'getFloat32'], double: [8, 'getFloat64'], float64: [8, 'getFloat64'],
};

// A binary little-endian PLY (what scenic writes) as {elements: {name: {count, total, stride,
// properties: {name: typed array}}}}. Level of detail: an element of more than `maxVertices` rows
// keeps every stride-th row only (count of `total`), so a reconstruction of millions of points is
// read and drawn within the page's means. Lists are not supported (scenic writes none). Throws
// Error naming what is wrong.
export function parsePly(buffer, { maxVertices = Infinity } = {}) {
  const bytes = new Uint8Array(buffer);
  const headerEnd = findHeaderEnd(bytes);
  const header = new TextDecoder('ascii').decode(bytes.subarray(0, headerEnd)).split(/\r?\n/);
  if (header[0] !== 'ply') throw new Error('not a PLY file');
  const elements = [];
  for (const line of header.slice(1)) {
    const words = line.trim().split(/\s+/);
    if (words[0] === 'format' && words[1] !== 'binary_little_endian')
      throw new Error(`PLY format ${words[1]} is not supported (binary_little_endian only)`);
    if (words[0] === 'element') elements.push({ name: words[1], count: Number(words[2]), properties: [] });
    if (words[0] === 'property') {
      if (words[1] === 'list') throw new Error('PLY list properties are not supported');
      if (!PLY_TYPES[words[1]]) throw new Error(`unknown PLY type ${words[1]}`);
      elements[elements.length - 1].properties.push({ name: words[2], type: words[1] });
    }
  }
  const view = new DataView(buffer, bytes.byteOffset);
  let offset = headerEnd;
  const result = { elements: {} };
  for (const e of elements) {
    const rowBytes = e.properties.reduce((sum, p) => sum + PLY_TYPES[p.type][0], 0);
    if (offset + rowBytes * e.count > buffer.byteLength) throw new Error(`PLY element ${e.name} is truncated`);
    const stride = e.name === 'vertex' ? Math.max(1, Math.ceil(e.count / maxVertices)) : 1;
    const kept = Math.ceil(e.count / stride);
    const columns = {};
    for (const p of e.properties) columns[p.name] = PLY_TYPES[p.type][0] >= 4 && !/float/.test(p.type) ? new Float64Array(kept) : new Float32Array(kept);
    const readers = e.properties.map((p) => [columns[p.name], PLY_TYPES[p.type]]);
    for (let i = 0, row = offset; i < kept; ++i, row += stride * rowBytes) {
      let at = row;
      for (const [column, [size, getter]] of readers) {
        column[i] = view[getter](at, true);
        at += size;
      }
    }
    offset += rowBytes * e.count;
    result.elements[e.name] = { count: kept, total: e.count, stride, properties: columns };
  }
  return result;
}

function findHeaderEnd(bytes) {
  const marker = 'end_header';
  for (let i = 0; i + marker.length < bytes.length && i < 65536; ++i) {
    let match = true;
    for (let j = 0; j < marker.length && match; ++j) match = bytes[i + j] === marker.charCodeAt(j);
    if (match) {
      let end = i + marker.length;
      if (bytes[end] === 13) ++end;
      if (bytes[end] !== 10) throw new Error('PLY header does not end with a newline');
      return end + 1;
    }
  }
  throw new Error('no PLY header (end_header not found)');
}

// The vertices of a parsed PLY: positions as Float32Array [x, y, z, ...], colours as
// Float32Array [r, g, b, ...] in [0, 1] (null without colour), and every other property by name.
export function vertices(ply) {
  const v = ply.elements.vertex;
  if (!v) throw new Error('the PLY has no vertex element');
  const n = v.count, p = v.properties;
  const positions = new Float32Array(3 * n);
  for (let i = 0; i < n; ++i) {
    positions[3 * i] = p.x[i];
    positions[3 * i + 1] = p.y[i];
    positions[3 * i + 2] = p.z[i];
  }
  let colors = null;
  if (p.red && p.green && p.blue) {
    colors = new Float32Array(3 * n);
    for (let i = 0; i < n; ++i) {
      colors[3 * i] = p.red[i] / 255;
      colors[3 * i + 1] = p.green[i] / 255;
      colors[3 * i + 2] = p.blue[i] / 255;
    }
  }
  const edges = ply.elements.edge ? { from: ply.elements.edge.properties.vertex1, to: ply.elements.edge.properties.vertex2 } : null;
  return { count: n, total: v.total ?? n, stride: v.stride ?? 1, positions, colors, scalars: p, edges };
}

// CSV with a header row (RFC 4180 quoting) as an array of objects of strings.
export function parseCsv(text) {
  const rows = [];
  let row = [], field = '', quoted = false;
  for (let i = 0; i < text.length; ++i) {
    const c = text[i];
    if (quoted) {
      if (c === '"' && text[i + 1] === '"') { field += '"'; ++i; }
      else if (c === '"') quoted = false;
      else field += c;
    } else if (c === '"') quoted = true;
    else if (c === ',') { row.push(field); field = ''; }
    else if (c === '\n' || c === '\r') {
      if (c === '\r' && text[i + 1] === '\n') ++i;
      row.push(field); rows.push(row); row = []; field = '';
    } else field += c;
  }
  if (field !== '' || row.length) { row.push(field); rows.push(row); }
  if (!rows.length) return [];
  const names = rows[0];
  return rows.slice(1).filter((r) => r.length > 1 || r[0] !== '').map((r) => {
    const o = {};
    names.forEach((name, j) => { o[name] = r[j] ?? ''; });
    return o;
  });
}

// A run's label (summary.json's planners) as planner and gamma: "scenic_gamma0.3" is scenic at
// gamma 0.3; a label without the suffix is that planner at any gamma.
export function parseLabel(label) {
  const m = /^(.*)_gamma([-+0-9.eE]+)$/.exec(label);
  return m ? { planner: m[1], gamma: Number(m[2]) } : { planner: label, gamma: null };
}

// The runs' labels (summary.json's planners) in the order they ran (metrics.csv's rows).
export function runLabels(summary, metricRows) {
  const labels = Object.keys(summary.planners ?? {});
  const first = (label) => {
    const i = metricRows.findIndex((r) => rowsOf([r], label).length);
    return i < 0 ? Infinity : i;
  };
  return labels.sort((a, b) => first(a) - first(b) || a.localeCompare(b));
}

// The rows of a CSV (metrics, pairs, iterations) that belong to the run `label`.
export function rowsOf(rows, label) {
  const { planner, gamma } = parseLabel(label);
  return rows.filter((r) => r.planner === planner && (gamma === null || Math.abs(Number(r.gamma) - gamma) < 1e-9));
}

// The files of each run, from the manifest's file list: {label: {reconstruction, trajectories,
// voxels, pairs, particles: [{iteration, file}] by iteration}}.
export function runFiles(files, labels) {
  const runs = {};
  for (const label of labels) {
    const own = (kind) => (files.includes(`${label}_${kind}.ply`) ? `${label}_${kind}.ply` : null);
    const particles = files
      .map((f) => ({ f, m: new RegExp(`^${escapeRegExp(label)}_particles_iter([0-9]+)\\.ply$`).exec(f) }))
      .filter((x) => x.m)
      .map((x) => ({ iteration: Number(x.m[1]), file: x.f }))
      .sort((a, b) => a.iteration - b.iteration);
    runs[label] = { reconstruction: own('reconstruction'), trajectories: own('trajectories'), voxels: own('voxels'),
                    pairs: own('pairs'), particles };
  }
  return runs;
}

function escapeRegExp(s) { return s.replace(/[.*+?^${}()|[\]\\]/g, '\\$&'); }

// How many of a pair-ordered sample's points come from pairs <= k (the samples are written in
// pair order, so they are a prefix): the first index whose pair exceeds k.
export function prefixUpToPair(pairIds, k) {
  let lo = 0, hi = pairIds.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (pairIds[mid] <= k) lo = mid + 1; else hi = mid;
  }
  return lo;
}

// A pairs.csv row's two cameras: {position: [x, y, z], quaternion: [w, x, y, z]} (camera to world;
// the camera looks along its +z, x right, y down).
export function pairCameras(row) {
  const side = (s) => ({
    position: [Number(row[`${s}_x`]), Number(row[`${s}_y`]), Number(row[`${s}_z`])],
    quaternion: [Number(row[`${s}_qw`]), Number(row[`${s}_qx`]), Number(row[`${s}_qy`]), Number(row[`${s}_qz`])],
  });
  return [side('left'), side('right')];
}

// The state after pair k of one run: the pair's row, the goals of the iterations that began at or
// before pair k (each agent's latest last), and the particle snapshot to show (the latest whose
// iteration began at or before pair k).
export function stateAtPair(k, pairRows, iterationRows, particleFiles) {
  const pair = pairRows.find((r) => Number(r.pair) === k) ?? null;
  const iterations = iterationRows.filter((r) => Number(r.pairs_before) <= k);
  const goals = iterations.filter((r) => r.has_goal === '1').map((r) => ({
    iteration: Number(r.iteration), agent: Number(r.agent),
    position: [Number(r.goal_x), Number(r.goal_y), Number(r.goal_z)], cost: Number(r.goal_cost),
  }));
  const latest = {};
  for (const g of goals) latest[g.agent] = g;
  const lastIteration = iterations.length ? Math.max(...iterations.map((r) => Number(r.iteration))) : 0;
  let particles = null;
  for (const p of particleFiles) if (p.iteration <= Math.max(1, lastIteration)) particles = p;
  return { pair, goals, currentGoals: Object.values(latest), particles, iteration: lastIteration };
}

// One metric of metrics.csv as points [pairs, value], sorted by pairs.
export function series(metricRows, column) {
  return metricRows.map((r) => [Number(r.pairs), Number(r[column])]).filter(([x, y]) => Number.isFinite(x) && Number.isFinite(y))
    .sort((a, b) => a[0] - b[0]);
}

// Blue (0) to red (1) through cyan, green and yellow: geometry/file_io.h's RampColor.
export function ramp(value) {
  const t = Math.min(1, Math.max(0, value));
  const stops = [[0, 0, 1], [0, 1, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0]];
  const s = t * 4, i = Math.min(3, Math.floor(s)), f = s - i;
  return stops[i].map((a, j) => a + (stops[i + 1][j] - a) * f);
}

// A live snapshot's flat [x0, y0, z0, x1, ...] array as Float32Array.
export function flatPositions(flat) { return Float32Array.from(flat); }
