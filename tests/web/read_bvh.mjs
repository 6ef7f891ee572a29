// Reads a BVH with three.js's BVHLoader (in Node, no browser needed) and prints, as JSON, the root
// bone's name and its position track as three.js animates it: {"root": NAME, "frames": N,
// "positions": [x0, y0, z0, x1, ...]} in the file's units.
// Usage: node read_bvh.mjs FILE
import fs from 'node:fs';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const bvh = new BVHLoader().parse(fs.readFileSync(process.argv[2], 'utf8'));
const root = bvh.skeleton.bones[0];
const track = bvh.clip.tracks.find((t) => t.name === `${root.name}.position`);
console.log(JSON.stringify({
  root: root.name,
  frames: track ? track.times.length : 0,
  positions: track ? Array.from(track.values) : [],
}));
