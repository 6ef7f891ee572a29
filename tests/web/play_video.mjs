// Plays MP4 files in headless Chromium (playwright-core driving Debian's /usr/bin/chromium) and
// prints, as one JSON object, what the browser made of each: its duration; its audio as
// decodeAudioData gives it (the sample count, and the time of the first sample above 0.05, which
// shows whether the AAC priming was trimmed); and the sum of a 32x18 copy's pixels at given times
// after a seek, which shows which frame the video element presents there.
// Usage: node play_video.mjs T1,T2,... FILE [FILE ...]
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { chromium } from 'playwright-core';

const times = process.argv[2].split(',').map(Number);
const files = process.argv.slice(3).map((f) => path.resolve(f));

const page = `<!doctype html><html><body><canvas id="c" width="32" height="18"></canvas><script>
async function probe(url) {
  const out = {};
  const bytes = await (await fetch(url)).arrayBuffer();
  const audio = await new OfflineAudioContext(1, 1, 44100).decodeAudioData(bytes);
  const d = audio.getChannelData(0);
  let first = -1;
  for (let i = 0; i < d.length; ++i) if (Math.abs(d[i]) > 0.05) { first = i; break; }
  out.audio = { sample_rate: audio.sampleRate, samples: audio.length, first_sound_s: first / audio.sampleRate };
  const v = document.createElement('video');
  v.muted = true;
  v.src = url;
  await new Promise((ok, fail) => { v.onloadedmetadata = ok; v.onerror = () => fail(new Error('video: ' + (v.error && v.error.message))); });
  out.duration = v.duration;
  const ctx = document.getElementById('c').getContext('2d');
  out.pixel_sums = [];
  for (const t of ${JSON.stringify(times)}) {
    const seeked = new Promise((ok) => { v.onseeked = ok; });
    v.currentTime = t;
    await seeked;
    // 'seeked' may come while the frame there is not yet decoded (readyState HAVE_METADATA), and
    // drawImage then draws nothing (seen once in CI: a sum of 0 after the first seek).
    for (let k = 0; v.readyState < 2 && k < 1000; ++k) await new Promise((ok) => setTimeout(ok, 10));
    ctx.drawImage(v, 0, 0, 32, 18);
    out.pixel_sums.push(ctx.getImageData(0, 0, 32, 18).data.reduce((a, b) => a + b, 0));
  }
  return out;
}
(async () => {
  const r = {};
  try { for (let i = 0; i < ${files.length}; ++i) r['file' + i] = await probe('/file/' + i); }
  catch (e) { r.error = String(e); }
  window.result = r;
})();
</script></body></html>`;

const server = http.createServer((req, res) => {
  if (req.url === '/') return res.writeHead(200, { 'content-type': 'text/html' }), res.end(page);
  const m = /^\/file\/(\d+)$/.exec(req.url);
  if (!m || !files[+m[1]]) return res.writeHead(404), res.end();
  const data = fs.readFileSync(files[+m[1]]);
  const range = /bytes=(\d+)-(\d*)/.exec(req.headers.range || '');
  if (!range) return res.writeHead(200, { 'content-type': 'video/mp4', 'accept-ranges': 'bytes' }), res.end(data);
  const a = +range[1], b = range[2] ? Math.min(+range[2], data.length - 1) : data.length - 1;
  res.writeHead(206, { 'content-type': 'video/mp4', 'accept-ranges': 'bytes', 'content-range': `bytes ${a}-${b}/${data.length}` });
  res.end(data.subarray(a, b + 1));
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--autoplay-policy=no-user-gesture-required'],
});
try {
  const tab = await browser.newPage();
  await tab.goto(`http://127.0.0.1:${server.address().port}/`);
  await tab.waitForFunction(() => window.result !== undefined, null, { timeout: 60000 });
  console.log(JSON.stringify(await tab.evaluate(() => window.result)));
} finally {
  await browser.close();
  server.close();
}
