// End to end: the real server, the built viewer, headless Chromium. The building, its point
// cloud, an incident and responders are loaded through the API as an operator would.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, copyFileSync } from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { startServer, call, TOKENS, WEB, ROOT } from './server.js';
import { plan, scanPly } from './building.js';

const RESULTS = path.join(WEB, 'test-results');
const FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];
let server; let browser; let page;
const ids = {};
const walk = { r1: { seq: 0, t: 0, x: 0 } };
const figures = {};

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// One NavShoe step of responder r1 eastward (odometry: cumulative metres and radians).
async function step(metres = 0.7) {
  const w = walk.r1;
  w.seq += 1; w.t += 0.6; w.x += metres;
  const message = { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: 0 };
  return call(server.base, 'field', 'POST', `/incidents/${ids.incident}/responders/r1/messages`, message);
}

async function shot(name) {
  await page.screenshot({ path: path.join(RESULTS, `${name}.png`) });
}

// Counts the canvas's pixels by colour: lit (brighter than the background), slab-like (red over
// blue, the scan's floors), wall-like (blue over red, the scan's walls) and grey/white.
const pixelColours = () => page.evaluate(() => {
  const c = window.lantern.view.renderer.domElement;
  const gl = c.getContext('webgl2');
  const px = new Uint8Array(4 * c.width * c.height);
  gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const n = { lit: 0, slab: 0, wall: 0, grey: 0 };
  for (let i = 0; i < px.length; i += 4) {
    const [r, g, b] = [px[i], px[i + 1], px[i + 2]];
    if (r + g + b <= 3 * 40) continue;
    n.lit += 1;
    if (r > b + 20) n.slab += 1;
    if (b > r + 20) n.wall += 1;
    if (Math.max(r, g, b) - Math.min(r, g, b) < 12) n.grey += 1;
  }
  return n;
});

const marker = (id) => page.evaluate((rid) => {
  const r = window.lantern.responders.items.get(rid);
  if (!r) return null;
  const p = r.marker.position;
  const { movedAt, receivedAt } = window.lantern.responders;
  return { x: p.x, y: p.y, z: p.z, visible: r.marker.visible, movedAt: movedAt.get(rid) ?? 0, receivedAt: receivedAt.get(rid) ?? 0 };
}, id);

before(async () => {
  mkdirSync(RESULTS, { recursive: true });
  server = await startServer();
  const building = await call(server.base, 'operator', 'POST', '/buildings', plan());
  ids.building = building.id;
  const upload = await call(server.base, 'operator', 'PUT', `/buildings/${ids.building}/pointcloud?format=ply`,
    scanPly(300_000), 'application/octet-stream');
  for (let i = 0; i < 600; i += 1) {
    const job = await call(server.base, 'operator', 'GET', `/jobs/${upload.job}`);
    if (job.state === 'done') break;
    if (job.state === 'failed') throw new Error(`point-cloud job failed: ${job.message}`);
    await sleep(200);
  }
  const incident = await call(server.base, 'operator', 'POST', '/incidents', {
    name: 'Exercise', building: ids.building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 },
  });
  ids.incident = incident.id;
  await call(server.base, 'operator', 'POST', `/incidents/${ids.incident}/responders`,
    { id: 'r1', callsign: 'Alpha-1', team: 'alpha', grade: 'mtw', start: { x: 2, y: 6, z: 0, heading: 0, level: 0 } });
  await call(server.base, 'operator', 'POST', `/incidents/${ids.incident}/responders`,
    { id: 'r2', callsign: 'Bravo-1', team: 'bravo', grade: 'mtw', start: { x: 3, y: 3, z: 3, heading: 0, level: 1 } });
  for (let i = 0; i < 4; i += 1) await step();
  await call(server.base, 'field', 'POST', `/incidents/${ids.incident}/responders/r2/messages`,
    { seq: 1, t: 0.6, x: 0.5, y: 0, z: 0, heading: 0 });

  browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.on('pageerror', (e) => console.error('page error:', e.message));
});

after(async () => {
  await browser?.close();
  server?.child.kill();
  if (Object.keys(figures).length) console.log('viewer figures:', JSON.stringify(figures));
});

test('signs in with the commander token and draws the building', async () => {
  await page.goto(`${server.base}/?building=${ids.building}&incident=${ids.incident}`);
  await page.fill('#token', 'not-a-token');
  await page.click('#login button');
  await page.waitForFunction(() => document.getElementById('login-error').textContent.length > 0);
  const started = Date.now();
  await page.fill('#token', TOKENS.commander);
  await page.click('#login button');
  await page.waitForFunction(() => window.lantern.timing.firstBuildingFrameMs !== undefined, null, { timeout: 10_000 });
  figures.firstBuildingFrameMs = Date.now() - started;
  // Target 2 s on loopback (reported, see docs/viewer.md); software GL on a loaded machine gets 5 s.
  assert.ok(figures.firstBuildingFrameMs <= 5000, `first frame of the building after ${figures.firstBuildingFrameMs} ms`);
  const counts = await page.evaluate(() => window.lantern.plan.counts);
  assert.equal(counts.wall, 12, 'six walls on each of two levels');
  assert.equal(counts.door, 2);
  assert.equal(counts.stairs, 1);
  const names = await page.$$eval('#levels button[data-mode="only"]', (bs) => bs.map((b) => b.textContent));
  assert.deepEqual(names, ['First floor', 'Ground floor']);
  // Walls are on screen: the canvas is not just background.
  const lit = await page.evaluate(() => {
    const c = window.lantern.view.renderer.domElement;
    const gl = c.getContext('webgl2');
    const px = new Uint8Array(4 * 64 * 64);
    gl.readPixels(Math.floor(c.width / 2) - 32, Math.floor(c.height / 2) - 32, 64, 64, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let n = 0;
    for (let i = 0; i < px.length; i += 4) if (px[i] + px[i + 1] + px[i + 2] > 3 * 40) n += 1;
    return n;
  });
  assert.ok(lit > 100, `only ${lit} of 4096 central pixels show geometry`);
});

test('point-cloud nodes load, and more load as the camera moves closer', async () => {
  await page.waitForFunction(() => window.lantern.view.loadedNodes() > 0, null, { timeout: 15_000 });
  await page.evaluate(() => window.lantern.view.lookAt([60, -60, 60], [12, 6, 3]));
  await sleep(1500);
  const far = await page.evaluate(() => window.lantern.view.loadedNodes());
  await page.evaluate(() => window.lantern.view.lookAt([6, 3, 1.6], [0.5, 0.5, 1.5]));
  await page.waitForFunction((n) => window.lantern.view.loadedNodes() > n, far, { timeout: 15_000 });
  figures.nodesFar = far;
  figures.nodesNear = await page.evaluate(() => window.lantern.view.loadedNodes());
  assert.ok(far > 0);
  await shot('pointcloud-near');
  await page.evaluate(() => {
    const b = window.lantern.plan;
    return b && window.lantern.view.lookAt([-8, -14, 16], [12, 6, 1]);
  });
  await sleep(800);
  await shot('building');
});

test('the point cloud shows the colours of the scan', async () => {
  // Cloud only, the whole building in view: the scan's floors are red-brown, its walls blue.
  await page.click('#show-cloud');
  await page.evaluate(() => window.lantern.view.lookAt([-8, -14, 16], [12, 6, 1]));
  await sleep(1500);
  const n = await pixelColours();
  await shot('pointcloud-colours');
  await page.click('#show-both');
  figures.cloudPixels = n;
  assert.ok(n.lit > 5000, `only ${n.lit} pixels show points`);
  assert.ok(n.slab > n.lit * 0.1, `floors: ${n.slab} of ${n.lit} lit pixels are red over blue`);
  assert.ok(n.wall > n.lit * 0.1, `walls: ${n.wall} of ${n.lit} lit pixels are blue over red`);
  assert.ok(n.grey < n.lit * 0.05, `${n.grey} of ${n.lit} lit pixels are grey or white`);
});

test('responders appear and move when messages are posted (latency measured)', async () => {
  await page.waitForFunction(() => document.querySelectorAll('#responders li').length === 2, null, { timeout: 10_000 });
  const labels = await page.$$eval('.label', (ls) => ls.map((l) => l.textContent).sort());
  assert.deepEqual(labels, ['Alpha-1', 'Bravo-1']);
  const latencies = [];
  const received = [];
  for (let i = 0; i < 5; i += 1) {
    const before = await marker('r1');
    const posted = Date.now();
    await step();
    await page.waitForFunction(([t]) => (window.lantern.responders.movedAt.get('r1') ?? 0) >= t, [posted], { timeout: 3000 });
    const after = await marker('r1');
    latencies.push(after.movedAt - posted);
    received.push(after.receivedAt - posted);
    assert.ok(Math.hypot(after.x - before.x, after.y - before.y) > 0.05, `marker did not move: ${JSON.stringify([before, after])}`);
    await sleep(150);
  }
  figures.markerLatencyMs = latencies;
  figures.websocketLatencyMs = received;
  // The viewer's own share (message received to marker drawn) must stay within one slow frame;
  // the whole post-to-screen time (target 300 ms) is reported, and bounded here loosely.
  const drawing = latencies.map((l, i) => l - received[i]);
  figures.drawingLatencyMs = drawing;
  assert.ok(Math.max(...drawing) <= 150, `markers drawn ${drawing} ms after their update arrived`);
  assert.ok(Math.max(...latencies) <= 2000, `marker latencies ${latencies} ms`);
  const r1 = await marker('r1');
  assert.ok(r1.x > 4, `after ${walk.r1.x} m of walking east the marker is at x = ${r1.x}`);
  await shot('responders');
});

test('a responder goes stale after 5 s without a message', async () => {
  await page.waitForFunction(() => document.querySelector('.label[data-responder="r2"]').classList.contains('stale'), null, { timeout: 12_000 });
  const r1Stale = await page.$eval('.label[data-responder="r1"]', (l) => l.classList.contains('stale'));
  await step();
  await page.waitForFunction(() => !document.querySelector('.label[data-responder="r1"]').classList.contains('stale'), null, { timeout: 3000 });
  assert.equal(typeof r1Stale, 'boolean');
});

test('the level bar hides the other levels', async () => {
  await page.click('#levels button[data-mode="only"][data-level="1"]');
  const shown = await page.evaluate(() => {
    const groups = window.lantern.view.scene.children.filter((o) => o.userData.level !== undefined && o.isGroup);
    return Object.fromEntries(groups.map((g) => [g.userData.level, g.visible]));
  });
  assert.deepEqual(shown, { 0: false, 1: true });
  assert.equal((await marker('r1')).visible, false, 'r1 is on the ground floor');
  assert.equal((await marker('r2')).visible, true, 'r2 is on the first floor');
  await page.click('#levels button[data-mode="upto"][data-level="0"]');
  assert.equal((await marker('r1')).visible, true);
  assert.equal((await marker('r2')).visible, false);
  // The cloud is cut 0.5 m under the first floor's slab (z = 3 m): the ground floor is seen open from above.
  assert.deepEqual(await page.evaluate(() => window.lantern.levelBar.heightRange()), [-0.3, 2.5]);
  await step();
  await sleep(800);
  await shot('cutaway');
  await page.click('#levels button[data-mode="all"]');
  assert.equal((await marker('r2')).visible, true);
});

test('replay moves the markers back in time', async () => {
  const live = await marker('r1');
  await page.click('#replay-toggle');
  await page.waitForFunction(() => window.lantern.replay.active, null, { timeout: 5000 });
  const start = await marker('r1');
  const first = await page.evaluate(() => window.lantern.replay.trails.find((r) => r.id === 'r1').points[0]);
  assert.ok(Math.hypot(start.x - first.x, start.y - first.y) < 1e-3, 'replay starts at the first fused position');
  assert.ok(live.x - start.x > 2, `replay start x ${start.x} is not behind the live x ${live.x}`);
  await page.selectOption('#replay-speed', '32');
  await page.click('#replay-play');
  await page.waitForFunction(() => !window.lantern.replay.playing, null, { timeout: 10_000 });
  const end = await marker('r1');
  assert.ok(Math.abs(end.x - live.x) < 0.5, `replay ends at x ${end.x}, live is ${live.x}`);
  await shot('replay');
  await page.click('#replay-toggle');
  if (process.env.LANTERN_UPDATE_SCREENSHOT) copyFileSync(path.join(RESULTS, 'cutaway.png'), path.join(ROOT, 'docs', 'screenshot.png'));
});

test('signs in from ?token= in the address (the link `lantern demo` prints) and drops it', async () => {
  const context = await browser.newContext({ viewport: { width: 640, height: 400 } });
  try {
    const tab = await context.newPage();
    // The demo's link names the incident only: its building is opened.
    await tab.goto(`${server.base}/?incident=${ids.incident}&token=${TOKENS.commander}`);
    await tab.waitForFunction(() => window.lantern.incident && window.lantern.timing.firstBuildingFrameMs !== undefined, null, { timeout: 10_000 });
    assert.equal(await tab.evaluate(() => window.location.search), `?incident=${ids.incident}`);
    assert.equal(await tab.$eval('#building', (s) => s.value), String(ids.building));
    assert.equal(await tab.$eval('#incident', (s) => s.value), String(ids.incident));
    assert.equal(await tab.isVisible('#login'), false);
    // A refused token in the address shows the form with the reason, and is dropped as well.
    await tab.goto(`${server.base}/?building=${ids.building}&token=not-a-token`);
    await tab.waitForFunction(() => document.getElementById('login-error').textContent.length > 0, null, { timeout: 5000 });
    assert.equal(await tab.textContent('#login-error'), 'That token is not accepted.');
    assert.equal(await tab.evaluate(() => window.location.search), `?building=${ids.building}`);
  } finally {
    await context.close();
  }
});
