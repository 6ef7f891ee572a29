// Loads a .glb or .gltf with three.js's GLTFLoader in headless Chromium (playwright-core driving
// Debian's /usr/bin/chromium), plays its first animation and prints what the page saw as JSON:
// the animation's duration and track count, the skinned mesh's bone count, the scene's node
// count, and how far the lowest-named wrist or hand bone moved between the start and the middle.
// With a second argument, also writes a screenshot of the figure at the animation's middle there.
// Usage: node play_gltf.mjs FILE [SCREENSHOT.png]
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const file = path.resolve(process.argv[2]);
const screenshot = process.argv[3];
const threeDir = path.join(here, 'node_modules', 'three');

const page = `<!doctype html><html><body style="margin:0">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
new GLTFLoader().load('/model/${encodeURIComponent(path.basename(file))}', (gltf) => {
  const anim = gltf.animations[0];
  let skinned = null, nodes = 0;
  gltf.scene.traverse((o) => { nodes++; if (o.isSkinnedMesh) skinned = o; });
  const bones = skinned ? skinned.skeleton.bones : [];
  const hand = bones.find((b) => /wrist|hand/i.test(b.name)) || bones[bones.length - 1];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(anim).play();
  const at = (t) => { mixer.setTime(t); gltf.scene.updateMatrixWorld(true); return hand.getWorldPosition(new THREE.Vector3()); };
  const p0 = at(0), p1 = at(anim.duration / 2);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xffffff);
  scene.add(gltf.scene, new THREE.HemisphereLight(0xffffff, 0x444444, 3));
  const box = new THREE.Box3().setFromObject(skinned || gltf.scene);
  const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
  const camera = new THREE.PerspectiveCamera(40, 640 / 480, 0.01, 100);
  camera.position.set(c.x, c.y, c.z + 1.6 * size);
  camera.lookAt(c);
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setSize(640, 480);
  document.body.appendChild(renderer.domElement);
  renderer.render(scene, camera);
  window.result = { duration: anim.duration, tracks: anim.tracks.length, bones: bones.length, nodes,
                    hand: hand ? hand.name : '', moved: p0.distanceTo(p1) };
}, undefined, (e) => { window.result = { error: String(e) }; });
</script></body></html>`;

const types = { '.js': 'text/javascript', '.glb': 'model/gltf-binary', '.gltf': 'model/gltf+json', '.bin': 'application/octet-stream' };
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(req.url.split('?')[0]);
  let target = null;
  if (url === '/') return res.writeHead(200, { 'content-type': 'text/html' }), res.end(page);
  if (url.startsWith('/three/')) target = path.join(threeDir, url.slice(7));
  if (url.startsWith('/model/')) target = path.join(path.dirname(file), url.slice(7));
  if (!target || !fs.existsSync(target)) return res.writeHead(404), res.end();
  res.writeHead(200, { 'content-type': types[path.extname(target)] || 'application/octet-stream' });
  fs.createReadStream(target).pipe(res);
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  const tab = await browser.newPage({ viewport: { width: 640, height: 480 } });
  const errors = [];
  tab.on('pageerror', (e) => errors.push(String(e)));
  await tab.goto(`http://127.0.0.1:${server.address().port}/`);
  await tab.waitForFunction(() => window.result !== undefined, null, { timeout: 60000 });
  const result = await tab.evaluate(() => window.result);
  if (errors.length) result.page_errors = errors;
  if (screenshot) await tab.screenshot({ path: screenshot });
  console.log(JSON.stringify(result));
} finally {
  await browser.close();
  server.close();
}
