// Screenshots of the viewer for docs/viewer.md: the plan view, the 3D view, replay and the
// phone layout, with five responders (three together at the entrance, one walking east, one
// on the first floor gone silent). `npm run screens` writes them to web/test-results/;
// LANTERN_UPDATE_SCREENSHOT=1 copies them to docs/.

import { mkdirSync, copyFileSync } from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { startServer, call, TOKENS, WEB, ROOT } from './server.js';
import { plan, scanPly } from './building.js';
import { FLAGS, waitForJob } from './browser.js';

const RESULTS = path.join(WEB, 'test-results');
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const UNITS = [
  { id: 'e1', callsign: 'Engine-1', team: 'Engine', start: { x: 1.6, y: 6, z: 0, level: 0 }, steps: 2 },
  { id: 'e2', callsign: 'Engine-2', team: 'Engine', start: { x: 1.6, y: 6.6, z: 0, level: 0 }, steps: 2 },
  { id: 'l1', callsign: 'Ladder-1', team: 'Ladder', start: { x: 1.6, y: 5.4, z: 0, level: 0 }, steps: 2 },
  { id: 'r1', callsign: 'Rescue-1', team: 'Rescue', start: { x: 4, y: 4, z: 0, level: 0 }, steps: 8 },
  { id: 'b1', callsign: 'Bravo-1', team: 'Ladder', start: { x: 3, y: 9, z: 3, level: 1 }, steps: 6 },
];

async function main() {
  mkdirSync(RESULTS, { recursive: true });
  const server = await startServer();
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  try {
    const { id: building } = await call(server.base, 'operator', 'POST', '/buildings', plan());
    const upload = await call(server.base, 'operator', 'PUT', `/buildings/${building}/pointcloud?format=ply`, scanPly(300_000), 'application/octet-stream');
    await waitForJob(server.base, upload.job);
    const { id: incident } = await call(server.base, 'operator', 'POST', '/incidents', {
      name: 'Office fire', building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 },
    });
    for (const u of UNITS) {
      await call(server.base, 'operator', 'POST', `/incidents/${incident}/responders`,
        { id: u.id, callsign: u.callsign, team: u.team, start: { ...u.start, heading: 0 } });
    }
    const post = (u, seq, x) => call(server.base, 'field', 'POST', `/incidents/${incident}/responders/${u.id}/messages`,
      { seq, t: seq * 0.6, x, y: 0, z: 0, heading: 0 });
    for (const u of UNITS) for (let s = 1; s <= u.steps; s += 1) await post(u, s, s * 0.7);
    const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
    await page.goto(`${server.base}/?incident=${incident}&token=${TOKENS.commander}`);
    await page.waitForFunction(() => window.lantern.buildingLoaded && window.lantern.responders?.items.size === 5, null, { timeout: 20_000 });
    // The rest report on; Bravo-1 stays silent and escalates.
    const keepPosting = setInterval(() => {
      for (const u of UNITS.slice(0, 4)) {
        u.seq = (u.seq ?? u.steps) + 1;
        post(u, u.seq, u.id === 'r1' ? Math.min(u.seq, 22) * 0.7 : u.steps * 0.7).catch(() => {});
      }
    }, 1000);
    await sleep(7000);
    await page.screenshot({ path: path.join(RESULTS, 'viewer-plan.png') });
    await page.click('#view-3d');
    await page.evaluate(() => window.lantern.view.lookAt([-6, -12, 14], [12, 6, 0]));
    await sleep(2500);
    await page.screenshot({ path: path.join(RESULTS, 'viewer-3d.png') });
    await page.click('#view-plan');
    await page.click('#replay-toggle');
    await page.waitForFunction(() => window.lantern.replay.active);
    await page.evaluate(() => window.lantern.replay.seek(window.lantern.replay.t0 + (window.lantern.replay.t1 - window.lantern.replay.t0) * 0.6));
    await sleep(1500);
    await page.screenshot({ path: path.join(RESULTS, 'viewer-replay.png') });
    await page.click('#replay-back');
    await page.close();
    const phone = await browser.newPage({ viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true, deviceScaleFactor: 1 });
    await phone.goto(`${server.base}/?incident=${incident}&token=${TOKENS.commander}`);
    await phone.waitForFunction(() => window.lantern.buildingLoaded && window.lantern.responders?.items.size === 5, null, { timeout: 60_000 })
      .catch(async (error) => { throw new Error(`phone page: ${error.message}; ${await phone.evaluate(() => JSON.stringify(window.lantern.errors))}`); });
    await sleep(2500);
    await phone.screenshot({ path: path.join(RESULTS, 'viewer-phone.png'), fullPage: true });
    clearInterval(keepPosting);
    if (process.env.LANTERN_UPDATE_SCREENSHOT) {
      for (const name of ['viewer-plan', 'viewer-3d', 'viewer-replay', 'viewer-phone']) {
        copyFileSync(path.join(RESULTS, `${name}.png`), path.join(ROOT, 'docs', `${name}.png`));
      }
    }
    console.log(`screenshots in ${RESULTS}`);
  } finally {
    await browser.close();
    server.child.kill();
  }
}

main().catch((error) => {
  console.error(error);
  process.exitCode = 1;
});
