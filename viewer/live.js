// The live view of a `scenic serve` session: the JSON-lines protocol over the WebSocket at /ws
// (docs/protocol.md), `watch` for change events and `snapshot` for the state, one snapshot in
// flight at a time and at most one a second (events that arrive meanwhile ask for one more): a
// person watching should cost the controllers little. The session is "default" or
// the page's #session=NAME; a server with --token reads it from #token=SECRET.
import { points, boxes, segments, frustumLines, octahedron, AGENT_COLORS, THREE } from './scene.js';
import { flatPositions, ramp } from './data.js';

const MIN_INTERVAL_MS = 1000;

export function startLive(view, manifest, setStatus, onFirstMap = () => {}) {
  const hash = new URLSearchParams(location.hash.slice(1));
  const session = hash.get('session') ?? 'default';
  const ws = new WebSocket(`ws://${location.host}/ws`);
  const pending = new Map();
  let nextId = 1, inFlight = false, again = false, fitted = false, last = 0;

  const request = (op, fields = {}) => new Promise((resolve, reject) => {
    const id = nextId++;
    pending.set(id, { resolve, reject });
    ws.send(JSON.stringify({ id, op, session, ...fields }));
  });

  async function refresh() {
    if (inFlight) { again = true; return; }
    inFlight = true;
    const wait = last + MIN_INTERVAL_MS - Date.now();
    if (wait > 0) await new Promise((resolve) => setTimeout(resolve, wait));
    last = Date.now();
    try {
      const s = await request('snapshot', { max_voxels: 150000, max_points: 100000, max_particles: 3000 });
      draw(view, s);
      if (!fitted && s.occupied.length) {
        const box = boundsOf(s);
        view.fit(box);
        onFirstMap(box);
        fitted = true;
      }
      view.render();
      setStatus(`live: session ${session}, map version ${s.version}: ${s.totals.occupied} occupied, ${s.totals.frontier} frontier, ` +
                `${s.totals.points} points (cells of ${s.cell} m), ${s.agents.length} agents`, 'ready',
                { version: s.version, occupied: s.totals.occupied, points: s.totals.points });
    } catch (e) {
      setStatus(`live: ${e.message}`, e.code === 'not_configured' ? 'waiting' : 'error');
    }
    inFlight = false;
    if (again) { again = false; refresh(); }
  }

  async function watch() {
    try {
      await request('watch');
      await refresh();
    } catch (e) {
      setStatus(`live: ${e.message} (retrying)`, 'waiting');
      setTimeout(watch, 1000);
    }
  }

  ws.addEventListener('open', async () => {
    setStatus(`live: connected, session ${session}`, 'waiting');
    if (manifest.token_required) {
      try { await request('auth', { token: hash.get('token') ?? '' }); } catch (e) { return setStatus(`live: ${e.message} (give #token=…)`, 'error'); }
    }
    watch();
  });
  ws.addEventListener('message', (m) => {
    const msg = JSON.parse(m.data);
    if (msg.event) {
      if (msg.event === 'session_gone') { setStatus('live: the session is gone (retrying)', 'waiting'); setTimeout(watch, 1000); }
      else refresh();
      return;
    }
    const p = pending.get(msg.id);
    if (!p) return;
    pending.delete(msg.id);
    if (msg.ok) p.resolve(msg.result);
    else p.reject(Object.assign(new Error(`${msg.error.code}: ${msg.error.message}`), { code: msg.error.code }));
  });
  ws.addEventListener('close', () => setStatus('live: the server closed the connection', 'error'));
}

function boundsOf(s) {
  return new THREE.Box3().setFromBufferAttribute(new THREE.BufferAttribute(flatPositions(s.occupied), 3));
}

function draw(view, s) {
  const old = (id) => view.layers.get(id)?.object ?? null;
  view.setLayer('occupied', boxes(flatPositions(s.occupied), s.cell * 0.9, 0xb8bcc4, 1, old('occupied')), true);
  view.setLayer('frontier', boxes(flatPositions(s.frontier), s.cell * 0.9, 0xf0a020, 0.3, old('frontier')), true);
  view.setLayer('points', points(flatPositions(s.points), null, 0.015, 0x80c0ff), false);
  const cams = s.agents.flatMap((a) => frustumLines(a.position, quaternionOf(a), 0.58, 0.43, 0.35));
  view.setLayer('agents', segments(new Float32Array(cams), null, 0xffe040), true);
  const goals = new THREE.Group();
  s.goals.forEach((g, i) => g && goals.add(octahedron(g.pose.position, 0.09, AGENT_COLORS[i % AGENT_COLORS.length])));
  view.setLayer('goals', goals, true);
  const particles = [], colors = [];
  for (const set of s.particles)
    for (let i = 0; i + 3 < set.length; i += 4) {
      particles.push(set[i], set[i + 1], set[i + 2]);
      colors.push(...ramp(set[i + 3]));
    }
  view.setLayer('particles', points(new Float32Array(particles), new Float32Array(colors), 0.035), true);
  const path = [];
  for (const p of s.paths)
    for (let i = 1; i < p.length; ++i) path.push(...p[i - 1].position, ...p[i].position);
  view.setLayer('paths', segments(new Float32Array(path), null, 0x60ff90), true);
}

// A pose's quaternion as [w, x, y, z] (io/json_io.h writes {"position", "quaternion": [w, x, y, z]}).
function quaternionOf(pose) {
  if (Array.isArray(pose.quaternion)) return pose.quaternion;
  if (pose.rotation) return [pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z];
  return [1, 0, 0, 0];
}
