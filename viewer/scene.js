// The 3D side shared by the results view and the live view: renderer, camera, orbit controls,
// layers with their checkboxes, and builders for points, boxes, lines and camera frusta.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/OrbitControls.js';

// Whether WebGL draws on the CPU (SwiftShader, llvmpipe: a headless browser, a VM, a remote
// desktop). There, 4x multisampling is most of a frame's cost, paid on the cores a server beside
// the browser needs (docs/viewer.md measures it).
export function softwareWebGl() {
  const gl = document.createElement('canvas').getContext('webgl2') ?? document.createElement('canvas').getContext('webgl');
  if (!gl) return false;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}

export class View {
  // `fixedSize` [w, h]: a picture of exactly that size (capture mode), whatever the window.
  // `antialias` 'on', 'off' or 'auto' (the page's #antialias=): auto draws without multisampling
  // on software WebGL, except for a picture (capture mode), which is drawn once.
  constructor(container, layersPanel, fixedSize = null, antialias = 'auto') {
    this.fixedSize = fixedSize;
    this.container = container;
    this.layersPanel = layersPanel;
    this.antialias = antialias === 'auto' ? fixedSize !== null || !softwareWebGl() : antialias !== 'off';
    this.renderer = new THREE.WebGLRenderer({ antialias: this.antialias, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x15171a);
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.7));
    const sun = new THREE.DirectionalLight(0xffffff, 0.8);
    sun.position.set(3, -2, 6);
    this.scene.add(sun);
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.02, 500);
    this.camera.up.set(0, 0, 1);  // scenic's world is z-up
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    this.layers = new Map();
    this.box = null;
    window.addEventListener('resize', () => this.resize());
    this.resize();
  }

  resize() {
    const [w, h] = this.fixedSize ?? [Math.max(1, this.container.clientWidth), Math.max(1, this.container.clientHeight)];
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() { this.renderer.render(this.scene, this.camera); }

  // Hides everything above height z (a closed room's ceiling hides the rest); null: no cut.
  setCut(z) {
    this.renderer.clippingPlanes = z === null ? [] : [new THREE.Plane(new THREE.Vector3(0, 0, -1), z)];
    this.render();
  }

  // Replaces layer `name`'s object (null: empties it); a checkbox per layer (LAYERS gives its
  // label), `visible` its first state.
  setLayer(name, object, visible = true) {
    let layer = this.layers.get(name);
    if (!layer) {
      const label = document.createElement('label');
      const box = document.createElement('input');
      box.type = 'checkbox';
      box.checked = visible;
      box.dataset.layer = name;
      box.addEventListener('change', () => {
        if (layer.object) layer.object.visible = box.checked;
        this.render();
      });
      label.append(box, ' ' + (LAYERS[name] ?? name));
      this.layersPanel.appendChild(label);
      layer = { object: null, box };
      this.layers.set(name, layer);
    }
    if (layer.object === object) return;  // refilled in place
    if (layer.object) {
      this.scene.remove(layer.object);
      dispose(layer.object);
    }
    layer.object = object;
    if (object) {
      object.visible = layer.box.checked;
      this.scene.add(object);
    }
  }

  // Layers named in `names` on, the others off (the URL's layers=).
  showOnly(names) {
    for (const [name, layer] of this.layers) {
      layer.box.checked = names.includes(name);
      if (layer.object) layer.object.visible = layer.box.checked;
    }
  }

  // Looks at `box` (a THREE.Box3) from above and to the side; remembered for "reset view".
  fit(box) {
    if (box && !box.isEmpty()) this.box = box.clone();
    if (!this.box) return;
    const centre = this.box.getCenter(new THREE.Vector3());
    const size = this.box.getSize(new THREE.Vector3()).length();
    this.camera.position.copy(centre).add(new THREE.Vector3(-0.4 * size, -0.55 * size, 0.5 * size));
    this.camera.near = size / 500;
    this.camera.far = size * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.render();
  }
}

function dispose(object) {
  object.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    if (o.material) o.material.dispose();
  });
}

// Points with per-point colours ([r, g, b] in [0, 1], Float32Array) or one colour.
export function points(positions, colors, size, color = 0xffffff) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  if (colors) geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  const material = new THREE.PointsMaterial({ size, sizeAttenuation: true, vertexColors: !!colors, color: colors ? 0xffffff : color });
  return new THREE.Points(geometry, material);
}

// One box of edge `size` at each centre ([x, y, z, ...]): the map's voxels. `reuse`: a mesh of
// earlier boxes of the same size with room enough, refilled in place (the live view's refresh, so
// that a snapshot a second does not build a new mesh each time).
export function boxes(centres, size, color, opacity = 1, reuse = null) {
  const n = centres.length / 3;
  let mesh = reuse;
  if (!mesh || !mesh.isInstancedMesh || mesh.userData.size !== size || mesh.instanceMatrix.count < n) {
    const material = new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity, depthWrite: opacity >= 1 });
    mesh = new THREE.InstancedMesh(new THREE.BoxGeometry(size, size, size), material, Math.max(1, reuse ? 2 * n : n));
    mesh.userData.size = size;
  }
  const m = new THREE.Matrix4();
  for (let i = 0; i < n; ++i) {
    m.makeTranslation(centres[3 * i], centres[3 * i + 1], centres[3 * i + 2]);
    mesh.setMatrixAt(i, m);
  }
  mesh.count = n;
  mesh.instanceMatrix.needsUpdate = true;
  mesh.computeBoundingSphere();
  return mesh;
}

// Line segments: positions [x0, y0, z0, x1, y1, z1, ...] in pairs, colours alike (or one colour).
export function segments(positions, colors, color = 0xffffff) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  if (colors) geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
  return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ vertexColors: !!colors, color: colors ? 0xffffff : color }));
}

// The 8 edges of a camera's frustum (apex and the image's corners at `depth`) as 16 points, for a
// camera at `position` with quaternion [w, x, y, z] (camera to world, +z forward, y down) and
// half-angles tan(hx), tan(hy).
export function frustumLines(position, quaternion, tanX, tanY, depth) {
  const q = new THREE.Quaternion(quaternion[1], quaternion[2], quaternion[3], quaternion[0]);
  const apex = new THREE.Vector3(...position);
  const corners = [[-1, -1], [1, -1], [1, 1], [-1, 1]].map(([sx, sy]) =>
    new THREE.Vector3(sx * tanX * depth, sy * tanY * depth, depth).applyQuaternion(q).add(apex));
  const out = [];
  for (let i = 0; i < 4; ++i) out.push(apex, corners[i], corners[i], corners[(i + 1) % 4]);
  return out.flatMap((v) => [v.x, v.y, v.z]);
}

export function octahedron(position, size, color) {
  const mesh = new THREE.Mesh(new THREE.OctahedronGeometry(size), new THREE.MeshLambertMaterial({ color }));
  mesh.position.set(...position);
  return mesh;
}

// Layer ids (the URL's and `scenic view --layers`' names) and their labels.
export const LAYERS = {
  truth: 'ground truth', reconstruction: 'reconstruction at the end', pairs: 'points of pairs ≤ k',
  occupied: 'occupied voxels', frontier: 'frontier voxels', trajectories: 'trajectories', cameras: 'cameras of pairs ≤ k',
  current: 'current pair', goals: 'goals', particles: 'particles', points: 'map points', agents: 'agents', paths: 'paths',
};

export const AGENT_COLORS = [0xe63c28, 0x285ae6, 0x28b43c, 0xc8a000];
export const OUTLIER = [0.88, 0.25, 0.88];
export { THREE };
