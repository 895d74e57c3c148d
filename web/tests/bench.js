// The viewer under load, for the figures in docs/viewer.md: BENCH_RESPONDERS (50) responders
// posting once a second for BENCH_SECONDS (60) over a BENCH_POINTS (2,000,000) point scan, in
// headless Chromium with software GL at 1280 x 800. Measures the first frame after the page
// opens, frames drawn while idle, frames per second while the plan view's camera moves, and
// for every fix: POST -> update received by the page (the server's share) -> icon drawn (the
// page's share), and the fixes never drawn. `npm run bench`; prints one JSON object.

import { chromium } from 'playwright-core';
import { startServer, call, TOKENS } from './server.js';
import { plan, scanPly } from './building.js';
import { FLAGS, waitForJob } from './browser.js';

const RESPONDERS = Number(process.env.BENCH_RESPONDERS ?? 50);
const SECONDS = Number(process.env.BENCH_SECONDS ?? 60);
const POINTS = Number(process.env.BENCH_POINTS ?? 2_000_000);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const quantile = (xs, q) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length ? s[Math.min(s.length - 1, Math.floor(q * s.length))] : null;
};
const summary = (xs) => ({ n: xs.length, median: quantile(xs, 0.5), p95: quantile(xs, 0.95), max: quantile(xs, 1) });
const log = (...a) => console.error(new Date().toISOString().slice(11, 19), ...a);

async function main() {
  const server = await startServer();
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  try {
    const { id: building } = await call(server.base, 'operator', 'POST', '/buildings', plan());
    log(`uploading a ${POINTS}-point scan`);
    const upload = await call(server.base, 'operator', 'PUT', `/buildings/${building}/pointcloud?format=ply`, scanPly(POINTS), 'application/octet-stream');
    await waitForJob(server.base, upload.job, 900_000);
    const { id: incident } = await call(server.base, 'operator', 'POST', '/incidents', {
      name: 'Bench', building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 },
    });
    const walkers = [];
    for (let i = 0; i < RESPONDERS; i += 1) {
      const id = `b${i}`;
      await call(server.base, 'operator', 'POST', `/incidents/${incident}/responders`, {
        id, callsign: `Unit-${i}`, team: `team${i % 5}`, start: { x: 1 + (i % 5) * 2, y: 1 + (Math.floor(i / 5) % 10), z: 0, heading: 0, level: 0 },
      });
      walkers.push({ id, seq: 0, t: 0, x: 0 });
    }
    log('opening the page');
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    page.on('pageerror', (e) => console.error('page error:', e.message));
    await page.goto(`${server.base}/?incident=${incident}&token=${TOKENS.commander}`);
    await page.waitForFunction(() => window.lantern.buildingLoaded && window.lantern.responders?.items.size > 0, null, { timeout: 60_000 });
    const firstFrameMs = await page.evaluate(() => window.lantern.timing.firstBuildingFrameSinceLoadMs);
    // Idle means every node in view loaded: no load in flight and no new node for 3 s.
    await page.evaluate(() => new Promise((resolve) => {
      const { view } = window.lantern;
      let quiet = 0; let last = -1;
      const iv = setInterval(() => {
        const loaded = view.loadedNodes();
        quiet = view.nodesLoading() === 0 && loaded === last ? quiet + 1 : 0;
        last = loaded;
        if (quiet >= 6) { clearInterval(iv); resolve(); }
      }, 500);
    }));
    const idle = await page.evaluate(() => new Promise((resolve) => {
      let callbacks = 0;
      const original = window.requestAnimationFrame;
      window.requestAnimationFrame = (cb) => original((t) => { callbacks += 1; cb(t); });
      setTimeout(() => { window.requestAnimationFrame = original; resolve(callbacks / 5); }, 5000);
    }));
    await page.evaluate(() => { window.lantern.responders.receivedLog = []; window.lantern.responders.drawnLog = []; });
    const posted = new Map();
    const stepAll = () => Promise.all(walkers.map((w) => {
      w.seq += 1; w.t += 1;
      const leg = Math.floor(w.seq / 12) % 2;
      w.x += leg ? -0.7 : 0.7;
      posted.set(`${w.id}:${w.seq}`, Date.now());
      return call(server.base, 'field', 'POST', `/incidents/${incident}/responders/${w.id}/messages`,
        { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: leg ? Math.PI : 0 });
    }));
    log(`${RESPONDERS} responders posting for ${SECONDS} s`);
    const end = Date.now() + SECONDS * 1000;
    let moving = null;
    let next = Date.now();
    while (Date.now() < end) {
      await stepAll();
      // Halfway: the camera pans for 5 s while the updates go on.
      if (!moving && Date.now() > end - (SECONDS * 1000) / 2) {
        moving = page.evaluate(() => new Promise((resolve) => {
          const { view } = window.lantern;
          const frames = view.frames;
          const started = performance.now();
          const x = view.planControls.target.x;
          const move = () => {
            const t = (performance.now() - started) / 1000;
            view.planControls.target.x = x + 4 * Math.sin(t * 2);
            view.plan.position.x = view.planControls.target.x;
            view.invalidate();
            if (t < 5) requestAnimationFrame(move);
            else resolve({ fps: (view.frames - frames) / t, points: view.potree.pointBudget });
          };
          requestAnimationFrame(move);
        }));
      }
      next += 1000;
      await sleep(Math.max(0, next - Date.now()));
    }
    await sleep(3000);
    const camera = await moving;
    const { receivedLog, drawnLog } = await page.evaluate(() => ({ receivedLog: window.lantern.responders.receivedLog, drawnLog: window.lantern.responders.drawnLog }));
    const received = new Map(receivedLog.map(([id, seq, at]) => [`${id}:${seq}`, at]));
    const server_ = []; const pageShare = []; const total = [];
    for (const [id, seq, at] of drawnLog) {
      const key = `${id}:${seq}`;
      const p = posted.get(key);
      if (p === undefined) continue;
      total.push(at - p);
      const r = received.get(key);
      if (r !== undefined) { server_.push(r - p); pageShare.push(at - r); }
    }
    const drawnKeys = new Set(drawnLog.map(([id, seq]) => `${id}:${seq}`));
    const receivedKeys = new Set(received.keys());
    let skipped = 0; let notReceived = 0;
    for (const key of posted.keys()) {
      if (!drawnKeys.has(key)) skipped += 1;
      if (!receivedKeys.has(key)) notReceived += 1;
    }
    console.log(JSON.stringify({
      responders: RESPONDERS, seconds: SECONDS, points: POINTS, fixes: posted.size,
      firstFrameSincePageOpenMs: Math.round(firstFrameMs), idleFramesPerSecond: idle,
      cameraMoving: { fps: Math.round(camera.fps * 10) / 10, pointBudget: camera.points },
      postToDrawnMs: summary(total), serverShareMs: summary(server_), pageShareMs: summary(pageShare),
      fixesNeverDrawn: skipped, fixesNeverReceived: notReceived,
    }));
  } finally {
    await browser.close();
    server.child.kill();
  }
}

main().catch((error) => {
  console.error(error);
  process.exitCode = 1;
});
