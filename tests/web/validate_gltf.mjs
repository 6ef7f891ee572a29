// Validates a .glb or .gltf (with its .bin) with the Khronos glTF Validator and prints its report's
// issue counts and messages as JSON: {"errors": N, "warnings": N, "infos": N, "messages": [...]}.
// Usage: node validate_gltf.mjs FILE
import fs from 'node:fs';
import path from 'node:path';
import validator from 'gltf-validator';

const file = process.argv[2];
const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
  uri: path.basename(file),
  maxIssues: 100,
  externalResourceFunction: (uri) =>
    new Promise((resolve, reject) => {
      fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
        err ? reject(err.toString()) : resolve(new Uint8Array(data)));
    }),
});
const issues = report.issues;
console.log(JSON.stringify({
  errors: issues.numErrors, warnings: issues.numWarnings, infos: issues.numInfos,
  animations: report.info ? report.info.animationCount : 0, nodes: report.info ? report.info.nodeCount : 0,
  messages: issues.messages.map((m) => `${m.severity === 0 ? 'error' : m.severity === 1 ? 'warning' : 'info'} ${m.code} ${m.pointer || ''}: ${m.message}`),
}));
