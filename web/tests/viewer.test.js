// End to end: the real server, the built viewer, headless Chromium in software GL. The building,
// its point cloud, an incident and responders are loaded through the API as an operator would;
// the page is then checked as a commander would use it.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { createServer } from 'node:net';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { startServer, call, TOKENS, WEB } from './server.js';
import { plan, scanPly } from './building.js';
import { FLAGS, waitForJob } from './browser.js';

const RESULTS = path.join(WEB, 'test-results');
let server; let browser; let page;
const ids = {};
const walk = { r1: { seq: 0, t: 0, x: 0 } };
const figures = {};
const georef = { lat: 48.0833, lon: 11.2789, height: 600, rotation_deg: 0 };

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

// One NavShoe step of responder r1 eastward (odometry: cumulative metres and radians); 0 m: standing.
async function step(metres = 0.7, dt = 0.6) {
  const w = walk.r1;
  w.seq += 1; w.t += dt; w.x += metres;
  const message = { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: 0 };
  return call(server.base, 'field', 'POST', `/incidents/${ids.incident}/responders/r1/messages`, message);
}

const post = (responder, message) => call(server.base, 'field', 'POST', `/incidents/${ids.incident}/responders/${responder}/messages`, message);

async function shot(name, tab = page) {
  await tab.screenshot({ path: path.join(RESULTS, `${name}.png`) });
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

const marker = (id, tab = page) => tab.evaluate((rid) => {
  const r = window.lantern.responders.items.get(rid);
  if (!r) return null;
  const p = r.group.position;
  const { movedAt, receivedAt, receivedFrame, drawnFrame } = window.lantern.responders;
  return {
    x: p.x, y: p.y, z: p.z, visible: r.group.visible, movedAt: movedAt.get(rid) ?? 0, receivedAt: receivedAt.get(rid) ?? 0,
    framesToDraw: (drawnFrame.get(rid) ?? 0) - (receivedFrame.get(rid) ?? 0),
  };
}, id);

const status = (id) => page.$eval(`#responders li[data-responder="${id}"]`, (li) => li.dataset.status);

before(async () => {
  mkdirSync(RESULTS, { recursive: true });
  server = await startServer();
  const building = await call(server.base, 'operator', 'POST', '/buildings', plan());
  ids.building = building.id;
  const upload = await call(server.base, 'operator', 'PUT', `/buildings/${ids.building}/pointcloud?format=ply`,
    scanPly(300_000), 'application/octet-stream');
  await waitForJob(server.base, upload.job);
  const incident = await call(server.base, 'operator', 'POST', '/incidents', {
    name: 'Exercise', building: ids.building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 }, georef,
  });
  ids.incident = incident.id;
  const responder = (id, callsign, team, start) => call(server.base, 'operator', 'POST', `/incidents/${ids.incident}/responders`,
    { id, callsign, team, grade: 'mtw', start: { heading: 0, ...start } });
  await responder('r1', 'Alpha-1', 'alpha', { x: 2, y: 6, z: 0, level: 0 });
  await responder('r2', 'Bravo-1', 'bravo', { x: 3, y: 3, z: 3, level: 1 });
  // Charlie-1 starts very uncertain: a wide 95 % circle for the pixel check.
  await responder('r3', 'Charlie-1', 'charlie', { x: 15, y: 3, z: 0, level: 0, sigma_xy: 1.5 });
  // Three together in the east room: one label for them.
  await responder('r4', 'Echo-1', 'echo', { x: 19, y: 9, z: 0, level: 0 });
  await responder('r5', 'Echo-2', 'echo', { x: 19.5, y: 9.4, z: 0, level: 0 });
  await responder('r6', 'Echo-3', 'echo', { x: 19, y: 8.5, z: 0, level: 0 });
  for (let i = 0; i < 4; i += 1) await step();
  for (const id of ['r2', 'r3', 'r4', 'r5', 'r6']) await post(id, { seq: 1, t: 0.6, x: 0.3, y: 0, z: 0, heading: 0 });
  ids.othersPostedAt = Date.now();

  browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.on('pageerror', (e) => console.error('page error:', e.message));
});

after(async () => {
  await browser?.close();
  server?.child.kill();
  if (Object.keys(figures).length) console.log('viewer figures:', JSON.stringify(figures));
});

test('signs in with the commander token and draws one floor from above', async () => {
  await page.goto(`${server.base}/?building=${ids.building}&incident=${ids.incident}`);
  await page.fill('#token', 'not-a-token');
  await page.click('#login button');
  await page.waitForFunction(() => document.getElementById('login-error').textContent.length > 0);
  const started = Date.now();
  await page.fill('#token', TOKENS.commander);
  await page.click('#login button');
  await page.waitForFunction(() => window.lantern.timing.firstBuildingFrameMs !== undefined, null, { timeout: 10_000 });
  figures.firstBuildingFrameAfterSignInMs = Date.now() - started;
  const counts = await page.evaluate(() => window.lantern.plan.counts);
  assert.equal(counts.wall, 12, 'six walls on each of two levels');
  assert.equal(counts.door, 2);
  assert.equal(counts.stairs, 1);
  assert.equal(counts.room, 4);
  const names = await page.$$eval('#levels button[data-mode="only"] .name', (bs) => bs.map((b) => b.textContent));
  assert.deepEqual(names, ['First floor', 'Ground floor']);
  // Floor first: the plan view of the ground floor, the first floor hidden.
  assert.equal(await page.evaluate(() => window.lantern.view.mode), 'plan');
  assert.deepEqual(await page.evaluate(() => [...window.lantern.levelBar.visible()]), [0]);
  assert.equal(await page.$eval('#levels button[data-mode="only"][data-level="0"]', (b) => b.classList.contains('on')), true);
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
  // Room names of the floor shown.
  await page.waitForFunction(() => [...document.querySelectorAll('.room-label')].some((l) => !l.hidden && l.textContent === 'West 0'));
  const rooms = await page.$$eval('.room-label:not([hidden])', (ls) => ls.map((l) => l.textContent).sort());
  assert.deepEqual(rooms, ['East 0', 'West 0']);
});

test('point-cloud nodes load, and more load as the camera moves closer', async () => {
  await page.waitForFunction(() => window.lantern.view.loadedNodes() > 0, null, { timeout: 15_000 });
  await page.click('#levels button[data-mode="all"]');
  await page.evaluate(() => window.lantern.view.lookAt([60, -60, 60], [12, 6, 3]));
  await sleep(1500);
  const far = await page.evaluate(() => window.lantern.view.loadedNodes());
  await page.evaluate(() => window.lantern.view.lookAt([6, 3, 1.6], [0.5, 0.5, 1.5]));
  await page.waitForFunction((n) => window.lantern.view.loadedNodes() > n, far, { timeout: 15_000 });
  figures.nodesFar = far;
  figures.nodesNear = await page.evaluate(() => window.lantern.view.loadedNodes());
  assert.ok(far > 0);
  await shot('pointcloud-near');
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
  // Responder icons and circles are drawn too: allow their pixels (< 5 % of the lit ones).
  assert.ok(n.grey < n.lit * 0.05, `${n.grey} of ${n.lit} lit pixels are grey or white`);
  await shot('building');
  // Back to the plan of the ground floor.
  await page.click('#view-plan');
  await page.click('#levels button[data-mode="only"][data-level="0"]');
});

// Pixels of the canvas around a responder: the share of its icon's core in its own colour, and
// the share of points on its 95 % circle (true size) drawn in its colour.
const iconPixels = (id) => page.evaluate((rid) => {
  const { view, responders } = window.lantern;
  const r = responders.items.get(rid);
  const at = view.toScreen(r.group.position);
  const c = view.renderer.domElement;
  const gl = c.getContext('webgl2');
  const px = new Uint8Array(4 * c.width * c.height);
  gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
  const scale = c.width / view.width;
  const get = (x, y) => {
    const i = 4 * ((c.height - 1 - Math.round(y * scale)) * c.width + Math.round(x * scale));
    return [px[i], px[i + 1], px[i + 2]];
  };
  const want = [(r.colour >> 16) & 255, (r.colour >> 8) & 255, r.colour & 255];
  const near = (p, tolerance) => Math.abs(p[0] - want[0]) + Math.abs(p[1] - want[1]) + Math.abs(p[2] - want[2]) < tolerance;
  let core = 0; let coreAll = 0;
  for (let dx = -3; dx <= 3; dx += 1) for (let dy = -3; dy <= 3; dy += 1) { coreAll += 1; if (near(get(at.x + dx, at.y + dy), 60)) core += 1; }
  const radiusPx = r.shown.radius95 / view.metresPerPixel(r.group.position);
  let ring = 0; let ringAll = 0;
  for (let k = 0; k < 72; k += 1) {
    const a = (k / 72) * 2 * Math.PI;
    // Quarter around the heading arrow left out; the line may fall on either neighbouring pixel.
    if (Math.abs(Math.sin(a)) < 0.3 && Math.cos(a) > 0) continue;
    ringAll += 1;
    let hit = false;
    for (const dr of [-1, 0, 1]) if (near(get(at.x + (radiusPx + dr) * Math.cos(a), at.y - (radiusPx + dr) * Math.sin(a)), 90)) hit = true;
    if (hit) ring += 1;
  }
  return { core: core / coreAll, ring: ring / ringAll, radiusPx, iconPx: r.icon.scale.x / view.metresPerPixel(r.group.position) * 2 };
}, id);

test('icons and 95 % circles are drawn at the overview zoom', async () => {
  await page.waitForFunction(() => window.lantern.responders.items.size === 6, null, { timeout: 10_000 });
  await sleep(500);
  const r1 = await iconPixels('r1');
  const r3 = await iconPixels('r3');
  figures.icons = { r1, r3 };
  await shot('overview-icons');
  assert.ok(Math.abs(r1.iconPx - 22) < 0.5, `icon is ${r1.iconPx} px across`);
  assert.ok(r1.core >= 0.6, `only ${Math.round(r1.core * 100)} % of Alpha-1's icon core in its colour`);
  assert.ok(r3.core >= 0.6, `only ${Math.round(r3.core * 100)} % of Charlie-1's icon core in its colour`);
  assert.ok(r3.radiusPx > 20, `Charlie-1's circle is ${r3.radiusPx} px: the test needs a wide one`);
  assert.ok(r3.ring >= 0.7, `only ${Math.round(r3.ring * 100)} % of Charlie-1's circle drawn`);
  // Zoomed out four times: the icons keep their size.
  await page.evaluate(() => { const { view } = window.lantern; view.plan.zoom /= 4; view.plan.updateProjectionMatrix(); view.invalidate(); });
  await sleep(300);
  const far = await iconPixels('r1');
  assert.ok(Math.abs(far.iconPx - 22) < 0.5 && far.core >= 0.6, `zoomed out: ${JSON.stringify(far)}`);
  await page.click('#levels button[data-mode="only"][data-level="0"]');
});

test('labels of responders close together are grouped', async () => {
  await page.waitForFunction(() => [...document.querySelectorAll('.label')].some((l) => !l.hidden && l.textContent === '3 at East 0'), null, { timeout: 5000 });
  const group = await page.$eval('.label.group:not([hidden])', (l) => ({ members: l.dataset.members.split(' ').sort(), title: l.title }));
  assert.deepEqual(group.members, ['r4', 'r5', 'r6']);
  assert.equal(group.title, 'Echo-1, Echo-2, Echo-3');
  const singles = await page.$$eval('.label[data-responder]:not([hidden])', (ls) => ls.map((l) => l.textContent).sort());
  assert.deepEqual(singles, ['Alpha-1', 'Charlie-1'], 'Bravo-1 is on the first floor, not shown');
});

test('responders move when messages are posted (latency measured)', async () => {
  const latencies = [];
  const received = [];
  for (let i = 0; i < 8; i += 1) {
    const before = await marker('r1');
    const posted = Date.now();
    await step();
    await page.waitForFunction(([t]) => (window.lantern.responders.movedAt.get('r1') ?? 0) >= t, [posted], { timeout: 10_000 });
    const after = await marker('r1');
    latencies.push(after.movedAt - posted);
    received.push(after.receivedAt - posted);
    assert.ok(Math.hypot(after.x - before.x, after.y - before.y) > 0.05, `marker did not move: ${JSON.stringify([before, after])}`);
    // Handled when it arrived, drawn in the very next frame.
    assert.equal(after.framesToDraw, 1, `update drawn ${after.framesToDraw} frames after it arrived`);
    await sleep(150);
  }
  figures.markerLatencyMs = latencies;
  figures.websocketLatencyMs = received;
  const drawing = latencies.map((l, i) => l - received[i]);
  figures.drawingLatencyMs = drawing;
  // The times are reported (speed is `npm run bench`'s to judge).
  figures.markerLatencyMedianMs = median(latencies);
  const seqs = await page.evaluate(() => window.lantern.responders.drawnSeqs.get('r1'));
  for (let s = 5; s <= walk.r1.seq; s += 1) assert.ok(seqs.includes(s), `fix ${s} of r1 never drawn (${seqs})`);
  const r1 = await marker('r1');
  assert.ok(r1.x > 4, `after ${walk.r1.x} m of walking east the marker is at x = ${r1.x}`);
  await shot('responders');
});

test('a responder without a fix for 5 s turns amber, and its row says so without fading', async () => {
  await post('r2', { seq: 2, t: 1.2, x: 0.6, y: 0, z: 0, heading: 0 });
  ids.r2PostedAt = Date.now();
  await page.waitForFunction(() => document.querySelector('#responders li[data-responder="r2"]')?.dataset.status === 'ok', null, { timeout: 5000 });
  await page.waitForFunction(() => document.querySelector('#responders li[data-responder="r2"]')?.dataset.status === 'late', null, { timeout: 12_000 });
  const row = await page.$eval('#responders li[data-responder="r2"]', (li) => ({
    fix: li.querySelector('.fix').textContent, where: li.querySelector('.where').textContent, chip: li.querySelector('.chip').textContent,
    opacity: getComputedStyle(li).opacity, first: li.parentNode.firstElementChild === li || li.parentNode.firstElementChild.dataset.status !== 'ok',
  }));
  assert.match(row.fix, /^last fix \d+ s ago$/);
  assert.match(row.chip, /^NO FIX \d+ s$/);
  assert.equal(row.where, 'First floor · West 1', 'the building\'s own level name and the room');
  assert.equal(row.opacity, '1');
  await step();
  await page.waitForFunction(() => document.querySelector('#responders li[data-responder="r1"]').dataset.status === 'ok', null, { timeout: 3000 });
  const r1 = await page.$eval('#responders li[data-responder="r1"] .uncertainty', (e) => e.textContent);
  assert.match(r1, /^±\d+\.\d m/);
});

test('the level bar counts responders per floor and hides the other floors', async () => {
  const count = (level) => page.$eval(`#levels .count[data-level="${level}"]`, (s) => s.textContent);
  assert.equal(await count(0), '5');
  assert.equal(await count(1), '1');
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
  await page.click('#view-3d');
  await page.evaluate(() => window.lantern.view.lookAt([-8, -14, 16], [12, 6, 1]));
  await step();
  await sleep(800);
  await shot('cutaway');
  await page.click('#view-plan');
});

test('clicking a row selects the responder, shows its floor, centres and zooms', async () => {
  const answer = await page.evaluate(() => new Promise((resolve) => {
    const { view } = window.lantern;
    const frames = view.frames;
    const clicked = performance.now();
    document.querySelector('#responders li[data-responder="r2"]').click();
    const wait = () => (view.frames > frames ? resolve(performance.now() - clicked) : requestAnimationFrame(wait));
    requestAnimationFrame(wait);
  }));
  figures.clickToFrameMs = Math.round(answer);
  assert.deepEqual(await page.evaluate(() => [...window.lantern.levelBar.visible()]), [1]);
  assert.equal(await page.evaluate(() => window.lantern.responders.selected), 'r2');
  const camera = await page.evaluate(() => {
    const { view } = window.lantern;
    return { target: view.planControls.target.toArray(), across: (view.plan.right - view.plan.left) / view.plan.zoom };
  });
  const r2 = await marker('r2');
  assert.ok(Math.hypot(camera.target[0] - r2.x, camera.target[1] - r2.y) < 0.01, `centred on ${camera.target}, r2 at ${r2.x}, ${r2.y}`);
  assert.ok(camera.across < 30, `${camera.across} m across after choosing r2`);
  assert.equal(await page.$eval('#responders li[data-responder="r2"]', (li) => li.classList.contains('selected')), true);
  await page.click('#levels button[data-mode="only"][data-level="0"]');
});

test('the server raises the no-motion alarm with no page open: stored, sent as CoT, shown and acknowledged in the viewer', async () => {
  // A TAK server of our own, and a Lantern server whose no-motion time is 3 s.
  let cot = '';
  const tak = createServer((socket) => socket.on('data', (d) => { cot += d; }));
  await new Promise((resolve) => tak.listen(0, '127.0.0.1', resolve));
  const other = await startServer({ extra: ['[alarms]', 'no_motion_s = 3', '[tak]', `address = "127.0.0.1:${tak.address().port}"`, 'protocol = "tcp"', 'interval_s = 60'] });
  let tab = null;
  try {
    const { id: building } = await call(other.base, 'operator', 'POST', '/buildings', plan());
    const { id: incident } = await call(other.base, 'operator', 'POST', '/incidents', {
      name: 'Man down', building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 }, georef,
    });
    await call(other.base, 'operator', 'POST', `/incidents/${incident}/responders`,
      { id: 'm1', callsign: 'Delta-1', team: 'delta', grade: 'mtw', start: { x: 2, y: 6, z: 0, heading: 0, level: 0 } });
    await call(other.base, 'operator', 'POST', `/incidents/${incident}/responders`,
      { id: 'm2', callsign: 'Delta-2', team: 'delta', grade: 'mtw', start: { x: 4, y: 6, z: 0, heading: 0, level: 0 } });
    const unit = { m1: { seq: 0, t: 0, x: 0 }, m2: { seq: 0, t: 0, x: 0 } };
    const send = (id, metres) => {
      const w = unit[id];
      w.seq += 1; w.t += 1; w.x += metres;
      return call(other.base, 'field', 'POST', `/incidents/${incident}/responders/${id}/messages`, { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: 0 });
    };
    const events = () => call(other.base, 'commander', 'GET', `/incidents/${incident}/events`);
    // Delta-1 walks 2 m, then stands still reporting once a second; Delta-2 keeps walking.
    for (let i = 0; i < 3; i += 1) { await send('m1', 0.7); await send('m2', 0.7); await sleep(1000); }
    let raised = [];
    for (let i = 0; i < 10 && raised.length === 0; i += 1) {
      await send('m1', 0); await send('m2', 0.7);
      await sleep(1000);
      raised = await events();
    }
    assert.equal(raised.length, 1, `one alarm, no page open: ${JSON.stringify(raised)}`);
    const [event] = raised;
    assert.equal(event.kind, 'no_motion');
    assert.equal(event.responder, 'm1', 'the walking unit raises none');
    assert.equal(event.callsign, 'Delta-1');
    assert.equal(event.raised_by, 'server');
    assert.equal(event.acknowledged_at, null);
    assert.ok(event.still_s >= 3 && event.still_s < 6, `still ${event.still_s} s`);
    assert.equal(event.level, 0);
    const deadline = Date.now() + 3000;
    while (!cot.includes('b-a-o-tbl') && Date.now() < deadline) await sleep(100);
    assert.match(cot, new RegExp(`uid="lantern-incident${incident}-m1-alarm${event.id}" type="b-a-o-tbl"`));
    assert.match(cot, /<emergency type="911 Alert">Delta-1<\/emergency>/);

    // A viewer opened now shows it at the top, red, to acknowledge.
    tab = await browser.newPage({ viewport: { width: 960, height: 600 } });
    tab.on('pageerror', (e) => console.error('page error:', e.message));
    const keepReporting = setInterval(() => { send('m1', 0).catch(() => {}); }, 1000);
    try {
      await tab.goto(`${other.base}/?incident=${incident}&token=${TOKENS.commander}`);
      const alarmRow = (t) => t.waitForFunction(() => document.querySelector('#responders li[data-responder="m1"]')?.dataset.status === 'alarm', null, { timeout: 8000 });
      await alarmRow(tab);
      const row = await tab.$eval('#responders li[data-responder="m1"]', (li) => ({
        chip: li.querySelector('.chip').textContent, ack: !li.querySelector('.ack').hidden, first: li.parentNode.firstElementChild === li,
      }));
      assert.match(row.chip, /^NO MOTION \d+ s$/);
      assert.ok(row.ack && row.first, JSON.stringify(row));
      await shot('no-motion-alarm', tab);
      await tab.click('#responders li[data-responder="m1"] .ack');
      await tab.waitForFunction(() => document.querySelector('#responders li[data-responder="m1"]').dataset.status !== 'alarm', null, { timeout: 3000 });
      const acknowledged = await events();
      assert.equal(acknowledged.length, 1);
      assert.equal(acknowledged[0].acknowledged_by, 'commander');
      assert.ok(acknowledged[0].acknowledged_at >= acknowledged[0].at);
      const until = Date.now() + 3000;
      while (!cot.includes('b-a-o-can') && Date.now() < until) await sleep(100);
      assert.match(cot, new RegExp(`uid="lantern-incident${incident}-m1-alarm${event.id}" type="b-a-o-can"`));
      // Standing still counts again from the acknowledgement: 3 s later the next alarm comes to
      // the open page on its live stream, without a reload.
      await alarmRow(tab);
      const again = await events();
      assert.equal(again.length, 2, JSON.stringify(again));
      assert.ok(again[1].at - acknowledged[0].acknowledged_at >= 2500, `raised ${again[1].at - acknowledged[0].acknowledged_at} ms after the acknowledgement`);
      assert.equal(await tab.evaluate(() => window.lantern.responders.items.get('m1').alarm?.id), again[1].id);
    } finally {
      clearInterval(keepReporting);
    }
    // Bad events are refused with the field named.
    await assert.rejects(call(other.base, 'commander', 'POST', `/incidents/${incident}/events`,
      { kind: 'no_motion', responder: 'nobody', still_s: 30, x: 0, y: 0, z: 0, level: 0 }), /422.*responder/);
    await assert.rejects(call(other.base, 'commander', 'POST', `/incidents/${incident}/events`,
      { kind: 'no_motion', responder: 'm1', still_s: -1, x: 0, y: 0, z: 0, level: 0 }), /400.*still_s/);
  } finally {
    await tab?.close();
    other.child.kill();
    tak.close();
  }
});

test('replay is a mode of its own: banner, server time of day, the replayed states, back to live', async () => {
  const live = await marker('r1');
  await page.click('#replay-toggle');
  await page.waitForFunction(() => window.lantern.replay.active, null, { timeout: 5000 });
  const start = await marker('r1');
  const first = await page.evaluate(() => window.lantern.replay.trails.find((r) => r.id === 'r1').points[0]);
  assert.ok(Math.hypot(start.x - first.x, start.y - first.y) < 1e-3, 'replay starts at the first fused position');
  assert.ok(live.x - start.x > 2, `replay start x ${start.x} is not behind the live x ${live.x}`);
  const mode = await page.evaluate(() => ({
    banner: !document.getElementById('replay-banner').hidden,
    clock: document.getElementById('replay-banner-clock').textContent,
    link: document.getElementById('link').textContent,
    fix: document.querySelector('#responders li[data-responder="r1"] .fix').textContent,
    chip: document.querySelector('#responders li[data-responder="r1"] .chip').textContent,
    expected: new Date(window.lantern.replay.t0).toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit', hour12: false }),
  }));
  assert.ok(mode.banner, 'replay banner shown');
  assert.match(mode.clock, /^\d\d:\d\d:\d\d$/);
  assert.equal(mode.clock, mode.expected, 'the clock is the server time of the first fix, as local time of day');
  assert.equal(mode.link, 'replay');
  assert.match(mode.fix, /^fix at \d\d:\d\d:\d\d$/);
  assert.equal(mode.chip, 'REPLAY');
  await page.selectOption('#replay-speed', '32');
  await page.click('#replay-play');
  await page.waitForFunction(() => !window.lantern.replay.playing, null, { timeout: 20_000 });
  const end = await marker('r1');
  assert.ok(Math.abs(end.x - live.x) < 0.5, `replay ends at x ${end.x}, live is ${live.x}`);
  // The whole walk is drawn as breadcrumbs, not the last 60 points.
  const crumbs = await page.evaluate(() => window.lantern.responders.items.get('r1').trailGeometry.drawRange.count);
  assert.equal(crumbs, walk.r1.seq, 'one breadcrumb per fix');
  await shot('replay');
  await page.click('#replay-back');
  assert.equal(await page.isVisible('#replay-banner'), false);
  assert.notEqual(await page.textContent('#link'), 'replay');
});

test('after 30 s without a fix a responder is red and at the top of the board', async () => {
  // Alpha-1 reporting again: of the lost ones Bravo-1 comes first.
  await step();
  await page.waitForFunction(() => document.querySelector('#responders li[data-responder="r1"]').dataset.status === 'ok', null, { timeout: 5000 });
  const wait = ids.r2PostedAt + 31_000 - Date.now();
  if (wait > 0) await sleep(wait);
  await page.waitForFunction(() => document.querySelector('#responders li[data-responder="r2"]').dataset.status === 'lost', null, { timeout: 3000 });
  const order = await page.$$eval('#responders li', (ls) => ls.map((li) => [li.dataset.responder, li.dataset.status]));
  assert.deepEqual(order[0], ['r2', 'lost'], JSON.stringify(order));
  const firstFresh = order.findIndex(([, s]) => s === 'ok' || s === 'late');
  assert.ok(order.slice(firstFresh).every(([, s]) => s === 'ok' || s === 'late'), `red rows below fresh ones: ${JSON.stringify(order)}`);
  assert.match(await page.textContent('#responders li[data-responder="r2"] .chip'), /^LOST \d+ (s|min)$/);
});

test('with nothing changing the page draws no frame', async () => {
  // r1's last fix must be more than 5 s and less than 30 s old (late) so that no status
  // changes in the window: a fresh fix now. The page must hold that fix before its status is
  // read (r1 may still be late from the fix before, and the fresh one turn it green in the
  // window), and every other responder must be lost already or stay as it is for the window.
  await step();
  const seq = walk.r1.seq;
  await page.waitForFunction((s) => window.lantern.responders.items.get('r1')?.state.seq >= s, seq, { timeout: 10_000 });
  // Every node in view loaded: none in flight and none added for 2 s.
  await page.evaluate(() => new Promise((resolve) => {
    const { view } = window.lantern;
    let quiet = 0; let last = -1;
    const iv = setInterval(() => {
      const loaded = view.loadedNodes();
      quiet = view.nodesLoading() === 0 && loaded === last ? quiet + 1 : 0;
      last = loaded;
      if (quiet >= 4) { clearInterval(iv); resolve(); }
    }, 500);
  }));
  // No status can change in the 5 s counted (amber at 5 s, red at 30 s), and the board has
  // shown each status its age gives (it looks once a second, so a fix 5.5 s old may still be
  // shown green and turn amber in the window).
  await page.waitForFunction(() => [...window.lantern.responders.items.values()].every((r) => {
    const age = Date.now() - (r.lastFix ?? -Infinity);
    const settled = age > 30_500 || (age > 5_500 && age < 24_000);
    return settled && r.status === (age > 30_000 ? 'lost' : 'late');
  }), null, { timeout: 40_000 });
  // The frames that change asked for are drawn (a status turned amber draws its icon, and the
  // still view then its sharp layer): none for a second.
  await page.evaluate(() => new Promise((resolve) => {
    const { view } = window.lantern;
    let last = view.frames;
    const iv = setInterval(() => {
      if (view.frames === last && !view.pending) { clearInterval(iv); resolve(); }
      last = view.frames;
    }, 1000);
  }));
  const counted = await page.evaluate(() => new Promise((resolve) => {
    let callbacks = 0;
    // Who asked for each frame, for the failure message.
    const askers = [];
    const original = window.requestAnimationFrame;
    window.requestAnimationFrame = (cb) => {
      askers.push(new Error().stack.split('\n').slice(2, 6).map((l) => l.trim()).join(' < '));
      return original((t) => { callbacks += 1; cb(t); });
    };
    const frames = window.lantern.view.frames;
    const emphasis = () => [...window.lantern.responders.items.values()].map((r) => `${r.id} ${r.emphasis} ${Date.now() - r.lastFix}`).join(', ');
    const before = emphasis();
    setTimeout(() => {
      window.requestAnimationFrame = original;
      askers.push(`before: ${before}; after: ${emphasis()}`);
      resolve({ callbacks, frames: window.lantern.view.frames - frames, askers });
    }, 5000);
  }));
  const { askers, ...idle } = counted;
  figures.idle = idle;
  assert.deepEqual(idle, { callbacks: 0, frames: 0 }, `frames asked for by: ${JSON.stringify(askers)}`);
});

test('a moving camera is drawn frame after frame (frame rate reported)', async () => {
  const measure = () => page.evaluate(() => new Promise((resolve) => {
    const { view } = window.lantern;
    const frames = view.frames;
    const captures = view.captures;
    const started = performance.now();
    const move = () => {
      const t = (performance.now() - started) / 1000;
      view.planControls.target.x = 12 + 4 * Math.sin(t);
      view.plan.position.x = view.planControls.target.x;
      view.invalidate();
      if (t < 3) requestAnimationFrame(move);
      else resolve({ fps: Math.round(((view.frames - frames) / t) * 10) / 10, points: view.stillPoints, captures: view.captures - captures });
    };
    requestAnimationFrame(move);
  }));
  const both = await measure();
  await page.click('#show-walls');
  const walls = await measure();
  await page.click('#show-both');
  await page.click('#edl');
  const noEdl = await measure();
  await page.click('#edl');
  figures.planFramesPerSecond = { both, walls, noEdl };
  // Speed is the benchmark's to judge; here: a moving camera is drawn (on demand, not stalled).
  for (const run of [both, walls, noEdl]) assert.ok(run.fps > 0.5, JSON.stringify(figures.planFramesPerSecond));
  // While it moves the plan view draws the points of no frame: the cloud layer stands in for them.
  assert.equal(both.captures, 0, JSON.stringify(both));
});

test('the plan view draws the cloud layer once still, and that layer while the camera moves', async () => {
  const before = await page.evaluate(() => window.lantern.view.captures);
  await page.evaluate(() => { const { view } = window.lantern; view.plan.position.x += 0.3; view.planControls.target.x += 0.3; view.invalidate(); });
  await page.waitForFunction((n) => window.lantern.view.captures > n, before, { timeout: 5000 });
  await sleep(500);
  const still = await pixelColours();
  // One frame of a moving camera, its pixels read at once: the points are there (the layer's).
  const moved = await page.evaluate(() => new Promise((resolve) => {
    const { view } = window.lantern;
    const frames = view.frames;
    const captures = view.captures;
    view.plan.position.x += 0.2; view.planControls.target.x += 0.2;
    view.invalidate();
    const wait = () => {
      if (view.frames === frames) { requestAnimationFrame(wait); return; }
      const c = view.renderer.domElement;
      const gl = c.getContext('webgl2');
      const px = new Uint8Array(4 * c.width * c.height);
      gl.readPixels(0, 0, c.width, c.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
      let slab = 0;
      for (let i = 0; i < px.length; i += 4) if (px[i] + px[i + 1] + px[i + 2] > 120 && px[i] > px[i + 2] + 20) slab += 1;
      resolve({ slab, captured: view.captures - captures, layer: view.layer.mesh.visible });
    };
    requestAnimationFrame(wait);
  }));
  figures.cloudLayer = { still, moved };
  assert.equal(moved.captured, 0, 'no points drawn in the moving frame');
  assert.ok(moved.layer, 'the layer is drawn');
  assert.ok(still.slab > 1000, `the floor slice: ${still.slab} red-brown pixels`);
  assert.ok(moved.slab > still.slab * 0.7, `moving: ${moved.slab} red-brown pixels against ${still.slab} still`);
});

test('signs in from ?token= in the address (the link `lantern demo` prints) and drops it', async () => {
  const context = await browser.newContext({ viewport: { width: 640, height: 400 } });
  try {
    const tab = await context.newPage();
    // The demo's link names the incident only: its building is opened.
    await tab.goto(`${server.base}/?incident=${ids.incident}&token=${TOKENS.commander}`);
    await tab.waitForFunction(() => window.lantern.incident && window.lantern.timing.firstBuildingFrameMs !== undefined, null, { timeout: 30_000 });
    figures.firstBuildingFrameSincePageOpenMs = Math.round(await tab.evaluate(() => window.lantern.timing.firstBuildingFrameSinceLoadMs));
    assert.equal(await tab.evaluate(() => window.location.search), `?incident=${ids.incident}`);
    assert.equal(await tab.$eval('#building', (s) => s.value), String(ids.building));
    assert.equal(await tab.$eval('#incident', (s) => s.value), String(ids.incident));
    assert.equal(await tab.isVisible('#login'), false);
    assert.equal((await fetch(`${server.base}/favicon.svg`)).status, 200);
    // A building without a point cloud: "Cloud" says so instead of a blank view.
    const bare = await call(server.base, 'operator', 'POST', '/buildings?id=bare', { ...plan(), name: 'Bare office' });
    await tab.goto(`${server.base}/?building=${bare.id}&token=${TOKENS.commander}`);
    await tab.waitForFunction(() => window.lantern.buildingLoaded === 'bare', null, { timeout: 10_000 });
    assert.equal(await tab.isVisible('#view-note'), false);
    await tab.evaluate(() => document.getElementById('show-cloud').click());
    assert.match(await tab.textContent('#view-note'), /no point cloud/);
    assert.equal(await tab.isVisible('#view-note'), true);
    // A refused token in the address shows the form with the reason, and is dropped as well.
    await tab.goto(`${server.base}/?building=${ids.building}&token=not-a-token`);
    await tab.waitForFunction(() => document.getElementById('login-error').textContent.length > 0, null, { timeout: 5000 });
    assert.equal(await tab.textContent('#login-error'), 'That token is not accepted.');
    assert.equal(await tab.evaluate(() => window.location.search), `?building=${ids.building}`);
  } finally {
    await context.close();
  }
});

test('a token the server stops accepting leads to the sign-in, not to endless retries', async () => {
  const created = await call(server.base, 'admin', 'POST', '/tokens', { name: 'commander-2', role: 'commander' });
  const context = await browser.newContext({ viewport: { width: 640, height: 400 } });
  try {
    const tab = await context.newPage();
    await tab.goto(`${server.base}/?incident=${ids.incident}&token=${created.token}`);
    await tab.waitForFunction(() => window.lantern.live?.status === 'open', null, { timeout: 10_000 });
    await call(server.base, 'admin', 'DELETE', `/tokens/${created.id}`);
    // The connection drops (a server restart, a network change); reconnecting is refused.
    await tab.evaluate(() => window.lantern.live.socket.close());
    await tab.waitForFunction(() => !document.getElementById('login').hidden, null, { timeout: 10_000 });
    assert.match(await tab.textContent('#login-error'), /refused this token/);
    const reconnects = await tab.evaluate(() => window.lantern.live.reconnects);
    await sleep(2000);
    assert.equal(await tab.evaluate(() => window.lantern.live.reconnects), reconnects, 'no retries after the refusal');
    assert.equal(await tab.evaluate(() => window.lantern.live.closed), true);
  } finally {
    await context.close();
  }
});

test('the stream going quiet is said, not shown as live', async () => {
  // No responder has posted for a while: the badge is not "live" and the banner says since when.
  const state = await page.evaluate(() => ({ link: document.getElementById('link').textContent, banner: document.getElementById('banner').textContent, hidden: document.getElementById('banner').hidden }));
  assert.equal(state.link, 'no updates');
  assert.equal(state.hidden, false);
  assert.match(state.banner, /^No update since \d\d:\d\d:\d\d \(\d+ s ago\)/);
  await step();
  await page.waitForFunction(() => document.getElementById('link').textContent === 'live', null, { timeout: 3000 });
  assert.equal(await page.isVisible('#banner'), false);
});

test('phone width: the view is full width, nothing scrolls sideways, panels fold', async () => {
  const context = await browser.newContext({ viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true });
  try {
    const tab = await context.newPage();
    await tab.goto(`${server.base}/?incident=${ids.incident}&token=${TOKENS.commander}`);
    await tab.waitForFunction(() => window.lantern.buildingLoaded && window.lantern.responders?.items.size === 6, null, { timeout: 15_000 });
    await sleep(800);
    const layout = await tab.evaluate(() => ({
      scrollWidth: document.documentElement.scrollWidth,
      viewWidth: document.getElementById('view').getBoundingClientRect().width,
      viewHeight: document.getElementById('view').getBoundingClientRect().height,
      levelsHeight: document.getElementById('levels').getBoundingClientRect().height,
      options: getComputedStyle(document.getElementById('options')).display,
    }));
    figures.phone = layout;
    assert.ok(layout.scrollWidth <= 390, `page is ${layout.scrollWidth} px wide`);
    assert.ok(layout.viewWidth >= 388, `view is ${layout.viewWidth} px wide`);
    assert.ok(layout.viewHeight >= 300, `view is ${layout.viewHeight} px high`);
    assert.ok(layout.levelsHeight <= 48, `level chips take ${layout.levelsHeight} px`);
    assert.equal(layout.options, 'none', 'options folded away');
    await tab.click('#more');
    assert.equal(await tab.$eval('#options', (o) => getComputedStyle(o).display), 'flex');
    assert.ok(await tab.evaluate(() => document.documentElement.scrollWidth) <= 390);
    await tab.click('#more');
    await shot('phone', tab);
    await tab.click('#side-toggle');
    assert.equal(await tab.isVisible('#responders'), false);
    await tab.click('#side-toggle');
    assert.equal(await tab.isVisible('#responders'), true);
  } finally {
    await context.close();
  }
});
