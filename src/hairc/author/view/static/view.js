// hairc view: the groom the server grew, drawn with three.js. The server's layout of
// /head.bin and /hair.bin is described in hairc/author/view/server.py.
import * as THREE from 'three';
import { OrbitControls } from '/static/three/OrbitControls.js';
import { LineSegments2 } from '/static/three/LineSegments2.js';
import { LineSegmentsGeometry } from '/static/three/LineSegmentsGeometry.js';
import { LineMaterial } from '/static/three/LineMaterial.js';

const WIDTH_BANDS = 4; // segments grouped by width, root to tip: one line material each
const DEFAULT_STRANDS = 4000; // what a browser draws at first

const box = document.getElementById('view');
const info = document.getElementById('info');
const errors = document.getElementById('errors');
const slider = document.getElementById('strands');
const shownLabel = document.getElementById('shown');

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
renderer.setSize(box.clientWidth, box.clientHeight);
box.appendChild(renderer.domElement);

const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(30, box.clientWidth / box.clientHeight, 0.005, 20);
const controls = new OrbitControls(camera, renderer.domElement);
const lights = new THREE.Group();
scene.add(lights);

let head = null; // THREE.Mesh
let hair = []; // LineSegments2, one per width band
let bandWidths = []; // metres
let meta = null;
let framed = false;
let wanted = null; // strands the slider asks for (null: DEFAULT_STRANDS)

function srgb(c) {
  return new THREE.Color().setRGB(c[0], c[1], c[2], THREE.SRGBColorSpace);
}

function pixelsPerMetre() {
  const distance = camera.position.distanceTo(controls.target);
  const fov = THREE.MathUtils.degToRad(camera.fov);
  return renderer.domElement.height / (2 * distance * Math.tan(fov / 2));
}

function draw() {
  const scale = pixelsPerMetre();
  hair.forEach((line, i) => {
    line.material.linewidth = Math.max(1, bandWidths[i] * scale);
    line.material.resolution.set(renderer.domElement.width, renderer.domElement.height);
  });
  renderer.render(scene, camera);
}

function setScene(m) {
  scene.background = srgb(m.background);
  lights.clear();
  lights.add(new THREE.AmbientLight(0xffffff, Math.max(m.ambient, 0.15) * Math.PI));
  for (const light of m.lights) {
    const l = new THREE.DirectionalLight(srgb(light.colour), light.intensity * Math.PI * 0.8);
    l.position.set(...light.direction);
    lights.add(l);
  }
  if (!framed) { // the style's camera once; then the reader's own view is kept
    const c = m.camera;
    camera.fov = THREE.MathUtils.radToDeg(c.fov);
    camera.position.set(...c.eye);
    camera.up.set(...c.up);
    controls.target.set(...c.target);
    camera.updateProjectionMatrix();
    controls.update();
    framed = true;
  }
}

function readHead(buffer) {
  const words = new Uint32Array(buffer, 0, 3);
  if (String.fromCharCode(...new Uint8Array(buffer, 0, 4)) !== 'HHD1') throw new Error('bad head.bin');
  const nv = words[1], nf = words[2];
  let at = 12;
  const positions = new Float32Array(buffer, at, nv * 3); at += nv * 12;
  const colours = new Float32Array(buffer, at, nv * 3); at += nv * 12;
  const faces = new Uint32Array(buffer, at, nf * 3);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.BufferAttribute(positions, 3));
  g.setAttribute('color', new THREE.BufferAttribute(colours, 3));
  g.setIndex(new THREE.BufferAttribute(faces, 1));
  g.computeVertexNormals();
  if (head) { scene.remove(head); head.geometry.dispose(); }
  head = new THREE.Mesh(g, new THREE.MeshLambertMaterial({ vertexColors: true }));
  scene.add(head);
}

function readHair(buffer) {
  if (String.fromCharCode(...new Uint8Array(buffer, 0, 4)) !== 'HHR1') throw new Error('bad hair.bin');
  const words = new Uint32Array(buffer, 0, 3);
  const n = words[1], np = words[2];
  let at = 12;
  const points = new Float32Array(buffer, at, np * 3); at += np * 12;
  const counts = new Uint32Array(buffer, at, n); at += n * 4;
  const colours = new Float32Array(buffer, at, n * 3); at += n * 12;
  const widths = new Float32Array(buffer, at, np);
  let lo = Infinity, hi = 0;
  for (let i = 0; i < np; i++) { lo = Math.min(lo, widths[i]); hi = Math.max(hi, widths[i]); }
  const band = (w) => (hi > lo ? Math.min(WIDTH_BANDS - 1, Math.floor((w - lo) / (hi - lo) * WIDTH_BANDS)) : 0);
  // count the segments of each band, then fill them
  const sizes = new Array(WIDTH_BANDS).fill(0);
  let start = 0;
  for (let s = 0; s < n; s++) {
    for (let i = start; i < start + counts[s] - 1; i++) sizes[band(0.5 * (widths[i] + widths[i + 1]))]++;
    start += counts[s];
  }
  const pos = sizes.map((k) => new Float32Array(k * 6));
  const col = sizes.map((k) => new Float32Array(k * 6));
  const ambient = meta.ambient;
  const total = meta.lights.reduce((t, l) => t + l.intensity, 0) || 1;
  const sun = meta.lights.map((l) => {
    const v = new THREE.Vector3(...l.direction).normalize();
    return { x: v.x, y: v.y, z: v.z, weight: l.intensity / total, colour: l.colour };
  });
  const fill = new Array(WIDTH_BANDS).fill(0);
  const sum = new Array(WIDTH_BANDS).fill(0);
  start = 0;
  for (let s = 0; s < n; s++) {
    const k = counts[s];
    for (let i = start; i < start + k - 1; i++) {
      const w = 0.5 * (widths[i] + widths[i + 1]);
      const b = band(w);
      const o = fill[b]++ * 6;
      sum[b] += w;
      // Kajiya-Kay's diffuse term per segment, sin(tangent, light), under the style's lights,
      // and roots a little darker than tips (the inside of the groom)
      const tx = points[i * 3 + 3] - points[i * 3], ty = points[i * 3 + 4] - points[i * 3 + 1];
      const tz = points[i * 3 + 5] - points[i * 3 + 2];
      const tl = Math.hypot(tx, ty, tz) || 1;
      const lit = [0, 0, 0];
      for (const l of sun) {
        const d = (tx * l.x + ty * l.y + tz * l.z) / tl;
        const sine = Math.sqrt(Math.max(0, 1 - d * d)) * l.weight;
        for (let c = 0; c < 3; c++) lit[c] += sine * l.colour[c];
      }
      const t0 = 0.7 + 0.3 * (i - start) / (k - 1), t1 = 0.7 + 0.3 * (i + 1 - start) / (k - 1);
      for (let c = 0; c < 3; c++) {
        const shade = ambient + (1 - ambient) * 1.2 * lit[c];
        pos[b][o + c] = points[i * 3 + c];
        pos[b][o + 3 + c] = points[(i + 1) * 3 + c];
        col[b][o + c] = colours[s * 3 + c] * shade * t0;
        col[b][o + 3 + c] = colours[s * 3 + c] * shade * t1;
      }
    }
    start += k;
  }
  for (const line of hair) { scene.remove(line); line.geometry.dispose(); line.material.dispose(); }
  hair = [];
  bandWidths = [];
  for (let b = 0; b < WIDTH_BANDS; b++) {
    if (!sizes[b]) continue;
    const g = new LineSegmentsGeometry();
    g.setPositions(pos[b]);
    g.setColors(col[b]);
    const material = new LineMaterial({ vertexColors: true, linewidth: 1, worldUnits: false });
    const line = new LineSegments2(g, material);
    scene.add(line);
    hair.push(line);
    bandWidths.push(sum[b] / sizes[b]);
  }
  return n;
}

let loading = Promise.resolve();
let headGeneration = -1;

async function load(force) {
  const m = await (await fetch('/groom.json')).json();
  errors.textContent = m.errors;
  errors.style.display = m.errors ? 'block' : 'none';
  if (!m.hash) { info.textContent = 'no groom yet'; document.body.dataset.ready = m.generation; return; }
  const fresh = !meta || meta.hash !== m.hash;
  meta = m;
  if (fresh || force) {
    setScene(m);
    if (headGeneration !== m.hash) {
      readHead(await (await fetch('/head.bin')).arrayBuffer());
      headGeneration = m.hash;
    }
    slider.max = m.strands;
    const asked = Math.min(wanted === null ? DEFAULT_STRANDS : wanted, m.strands);
    slider.value = asked;
    const n = readHair(await (await fetch(`/hair.bin?strands=${asked}`)).arrayBuffer());
    shownLabel.textContent = `${n} of ${m.strands}`;
    document.body.dataset.strands = n;
  }
  info.textContent = `${m.name}: ${m.strands} strands (hash ${m.hash})`;
  document.title = `hairc view: ${m.name} (${m.hash})`;
  draw();
  document.body.dataset.hash = m.hash;
  document.body.dataset.ready = m.generation;
}

function queue(force) {
  loading = loading.then(() => load(force)).catch((e) => {
    errors.textContent = `the viewer could not load the groom: ${e}`;
    errors.style.display = 'block';
  });
}

controls.addEventListener('change', draw);
window.addEventListener('resize', () => {
  camera.aspect = box.clientWidth / box.clientHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(box.clientWidth, box.clientHeight);
  draw();
});
let sliderTimer = null;
slider.addEventListener('input', () => {
  shownLabel.textContent = `${slider.value} of ${slider.max}`;
  clearTimeout(sliderTimer);
  sliderTimer = setTimeout(() => { wanted = Number(slider.value); queue(true); }, 150);
});

const events = new EventSource('/events');
events.addEventListener('groom', () => queue(false));
