// Soak: 50 live responders, each stepping once a second, for SOAK_MINUTES (default 10); the
// page's JavaScript heap after garbage collection, its DOM nodes and its event listeners must not
// grow. Run with `npm run soak`; the samples (one a minute) are printed as JSON.

import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { startServer, call, TOKENS } from './server.js';
import { plan } from './building.js';

const MINUTES = Number(process.env.SOAK_MINUTES ?? 10);
const RESPONDERS = 50;
const FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];
let server; let browser;

after(async () => {
  await browser?.close();
  server?.child.kill();
});

test(`${RESPONDERS} responders for ${MINUTES} min: the heap does not grow`, { timeout: (MINUTES + 3) * 60_000 }, async () => {
  server = await startServer();
  const { id: building } = await call(server.base, 'operator', 'POST', '/buildings', plan());
  const { id: incident } = await call(server.base, 'operator', 'POST', '/incidents', {
    name: 'Soak', building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 },
  });
  const walkers = [];
  for (let i = 0; i < RESPONDERS; i += 1) {
    const id = `s${i}`;
    const y = 1 + (i % 10);
    await call(server.base, 'operator', 'POST', `/incidents/${incident}/responders`, {
      id, callsign: `Unit-${i}`, team: `team${i % 5}`, grade: 'mtw', start: { x: 1, y, z: 0, heading: 0, level: 0 },
    });
    walkers.push({ id, seq: 0, t: 0, x: 0, heading: 0 });
  }
  browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  const page = await browser.newPage({ viewport: { width: 1280, height: 760 } });
  const cdp = await page.context().newCDPSession(page);
  await cdp.send('Performance.enable');
  await page.goto(`${server.base}/?building=${building}&incident=${incident}`);
  await page.fill('#token', TOKENS.commander);
  await page.click('#login button');
  const started = Date.now();
  const sample = async () => {
    await cdp.send('HeapProfiler.collectGarbage');
    const { metrics } = await cdp.send('Performance.getMetrics');
    const metric = (name) => metrics.find((m) => m.name === name).value;
    const frames = await page.evaluate(() => window.lantern.view?.frames ?? 0);
    return {
      minute: Math.round((Date.now() - started) / 6000) / 10,
      heapMB: Math.round(metric('JSHeapUsedSize') / 1e5) / 10,
      nodes: metric('Nodes'),
      listeners: metric('JSEventListeners'),
      frames,
    };
  };
  // Walk back and forth along x (10 m legs) so positions stay inside the building.
  const stepAll = () => Promise.all(walkers.map((w) => {
    w.seq += 1; w.t += 1;
    const leg = Math.floor(w.seq / 14) % 2;
    w.heading = leg ? Math.PI : 0;
    w.x += leg ? -0.7 : 0.7;
    return call(server.base, 'field', 'POST', `/incidents/${incident}/responders/${w.id}/messages`,
      { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: w.heading });
  }));
  const samples = [];
  const end = Date.now() + MINUTES * 60_000;
  let next = Date.now();
  while (Date.now() < end) {
    await stepAll();
    if (Date.now() >= next) {
      samples.push(await sample());
      next += 60_000;
    }
    await new Promise((r) => setTimeout(r, 1000));
  }
  samples.push(await sample());
  const listed = await page.$$eval('#responders li', (li) => li.length);
  const moved = await page.evaluate(() => window.lantern.responders.movedAt.size);
  console.log(`soak samples: ${JSON.stringify(samples)}`);
  console.log(`responders listed: ${listed}, moved on screen: ${moved}, steps per responder: ${walkers[0].seq}`);
  assert.equal(listed, RESPONDERS);
  assert.equal(moved, RESPONDERS);
  // The first minute fills caches; compare the last sample to the one after it.
  const settled = samples[Math.min(1, samples.length - 1)];
  const last = samples.at(-1);
  assert.ok(last.heapMB <= settled.heapMB * 1.2 + 2, `heap grew from ${settled.heapMB} MB to ${last.heapMB} MB`);
  assert.ok(last.nodes <= settled.nodes * 1.1 + 50, `DOM nodes grew from ${settled.nodes} to ${last.nodes}`);
  assert.ok(last.listeners <= settled.listeners * 1.1 + 50, `event listeners grew from ${settled.listeners} to ${last.listeners}`);
});
