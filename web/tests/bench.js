// The viewer under load, for the figures in docs/viewer.md: BENCH_RESPONDERS (50) responders
// posting once a second for BENCH_SECONDS (60) over a BENCH_POINTS (2,000,000) point scan, in
// headless Chromium with software GL at 1280 x 800. Measures the first frame after the page
// opens, frames drawn while idle, a click on a board row until its frame, frames per second
// while the plan view's camera moves (and where a moving frame's time goes), and for every fix:
// POST -> update received by the page (the server's share) -> icon drawn (the page's share), and
// the fixes never drawn; and, for where the server's share goes, its own counters (filter
// update and queue wait per fix, the particles). `npm run bench`; prints the targets
// against the figures side by side, then one JSON object.
//
// BENCH_BEFORE=<git commit>: the page as it was at that commit is built too (served under
// /before/ by the same server) and measured first, then this page, each with an incident and 50
// responders of its own over the same building and scan: a before/after comparison in one run
// on one host.

import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import { cpSync, mkdtempSync, mkdirSync, readdirSync, readFileSync, symlinkSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { startServer, call, TOKENS, WEB, ROOT } from './server.js';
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

// The server's Prometheus text: sum and count of a histogram (or summary), a gauge's value.
async function serverCounters(base) {
  const text = await (await fetch(`${base}/metrics`)).text();
  const value = (name) => {
    const line = text.split('\n').find((l) => l.startsWith(`${name} `) || l.startsWith(`${name}{`));
    return line ? Number(line.trim().split(/\s+/).pop()) : null;
  };
  const raw = (name) => ({ sum: value(`${name}_sum`) ?? 0, count: value(`${name}_count`) ?? 0 });
  return {
    filterUpdate: raw('lantern_tracker_update_seconds'),
    queueWait: raw('lantern_tracker_wait_seconds'),
    commitGroupPosts: raw('lantern_commit_group_posts'),
    filterParticles: value('lantern_filter_particles'),
  };
}

// The counters' means between two readings (one page's run).
function counterMeans(before, after) {
  const mean = (k, scale) => {
    const count = after[k].count - before[k].count;
    return count ? { count, mean: Math.round(((after[k].sum - before[k].sum) / count) * scale * 10) / 10 } : null;
  };
  return { filterUpdateMs: mean('filterUpdate', 1000), queueWaitMs: mean('queueWait', 1000), commitGroupPosts: mean('commitGroupPosts', 1), filterParticles: after.filterParticles };
}

// The page as it was at `commit`, built to be served under /before/.
function buildPageAt(commit) {
  const dir = mkdtempSync(path.join(tmpdir(), 'lantern-page-'));
  const source = path.join(dir, 'web');
  mkdirSync(source);
  const archive = execFileSync('git', ['archive', '--format=tar', commit, 'web/index.html', 'web/src', 'web/public', 'web/vite.config.js'], { cwd: ROOT, maxBuffer: 1 << 28 });
  execFileSync('tar', ['-x', '-C', dir], { input: archive });
  symlinkSync(path.join(WEB, 'node_modules'), path.join(source, 'node_modules'));
  const out = path.join(dir, 'out');
  execFileSync(path.join(WEB, 'node_modules', '.bin', 'vite'), ['build', '--base', '/before/', '--outDir', out, '--emptyOutDir', '--logLevel', 'warn'], { cwd: source, stdio: 'inherit' });
  return out;
}

// CPU seconds (user + system) used so far by this run's Chromium, by process type (browser,
// gpu-process, renderer...): a moving frame's cost in CPU, which a busy host does not inflate as it
// does the wall-clock time. (Linux /proc; the processes descending from this one.)
function chromiumCpu() {
  const procs = new Map();
  for (const entry of readdirSync('/proc')) {
    if (!/^\d+$/.test(entry)) continue;
    try {
      const stat = readFileSync(`/proc/${entry}/stat`, 'utf8');
      const fields = stat.slice(stat.lastIndexOf(')') + 2).split(' ');
      const command = readFileSync(`/proc/${entry}/cmdline`, 'utf8');
      procs.set(Number(entry), { ppid: Number(fields[1]), cpu: (Number(fields[11]) + Number(fields[12])) / 100, command });
    } catch { /* gone meanwhile */ }
  }
  const ours = new Set([process.pid]);
  for (let grew = true; grew;) {
    grew = false;
    for (const [pid, p] of procs) if (!ours.has(pid) && ours.has(p.ppid)) { ours.add(pid); grew = true; }
  }
  const cpu = {};
  for (const pid of ours) {
    const p = procs.get(pid);
    if (!p || !p.command.includes('chrom')) continue;
    const type = (p.command.match(/--type=([a-z-]+)/) ?? [null, 'browser'])[1];
    cpu[type] = (cpu[type] ?? 0) + p.cpu;
  }
  return cpu;
}

// Load average and cores: what else the host was doing.
async function host() {
  const { readFileSync } = await import('node:fs');
  const os = await import('node:os');
  return { cpu: os.cpus()[0]?.model, cores: os.cpus().length, load: readFileSync('/proc/loadavg', 'utf8').split(' ').slice(0, 3).join(' ') };
}

// One page's run: an incident with its own responders, a fresh browser context.
async function measurePage(browser, server, building, name, prefix) {
  const { id: incident } = await call(server.base, 'operator', 'POST', '/incidents', {
    name: `Bench ${name}`, building, start: { x: 2, y: 6, z: 0, heading: 0, level: 0 },
  });
  const walkers = [];
  for (let i = 0; i < RESPONDERS; i += 1) {
    const id = `b${i}`;
    await call(server.base, 'operator', 'POST', `/incidents/${incident}/responders`, {
      id, callsign: `Unit-${i}`, team: `team${i % 5}`, start: { x: 1 + (i % 5) * 2, y: 1 + (Math.floor(i / 5) % 10), z: 0, heading: 0, level: 0 },
    });
    walkers.push({ id, seq: 0, t: 0, x: 0 });
  }
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  let bareContext = null;
  try {
      log(`${name}: opening the page`);
      const page = await context.newPage();
      page.on('pageerror', (e) => console.error('page error:', e.message));
      await page.goto(`${server.base}${prefix}?incident=${incident}&token=${TOKENS.commander}`);
      await page.waitForFunction(() => window.lantern.buildingLoaded && window.lantern.responders?.items.size > 0, null, { timeout: 60_000 });
      const firstFrameMs = await page.evaluate(() => window.lantern.timing.firstBuildingFrameSinceLoadMs);
      const firstFrameSteps = await page.evaluate(() => {
        const t = window.lantern.timing;
        return { script: t.scriptAtMs, view: t.viewAtMs, signedIn: t.signedInAtMs, plan: t.planAtMs, planBuilt: t.planBuiltAtMs, drawn: t.planDrawnAtMs, frame: Math.round(t.firstBuildingFrameSinceLoadMs) };
      });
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
      // A click on a board row until the frame with the floor switched, centred and zoomed.
      const clickMs = await page.evaluate(() => new Promise((resolve) => {
        const { view } = window.lantern;
        const frames = view.frames;
        const clicked = performance.now();
        document.querySelector('#responders li[data-responder]').click();
        const wait = () => (view.frames > frames ? resolve(performance.now() - clicked) : requestAnimationFrame(wait));
        requestAnimationFrame(wait);
      }));
      await page.evaluate(() => window.lantern.levelBar.select('only', 0));
      await sleep(1000);
      // A bare websocket client in a page of its own that draws nothing: when the server delivered
      // each update, whatever the viewer's main thread was doing.
      // (In a context of its own: a second page of the viewer's context makes the viewer a
      // background tab, drawn once a second.)
      const bare = await (bareContext = await browser.newContext()).newPage();
      await bare.goto(`${server.base}/favicon.svg`);
      await bare.evaluate((url) => new Promise((resolve) => {
        window.bareLog = [];
        const socket = new WebSocket(url);
        socket.onopen = resolve;
        socket.onmessage = (event) => {
          const at = Date.now();
          const m = JSON.parse(event.data);
          if (m.type === 'update') window.bareLog.push([m.responder.id, m.responder.seq, at]);
        };
      }), `${server.base.replace(/^http/, 'ws')}/api/v1/incidents/${incident}/live?token=${TOKENS.commander}`);
      const hostBefore = await host();
      await page.evaluate(() => { window.lantern.responders.receivedLog = []; window.lantern.responders.drawnLog = []; });
      const posted = new Map();
      // When the server answered each POST: it answers once the message is committed (before fusion).
      const answered = new Map();
      const stepAll = () => Promise.all(walkers.map((w) => {
        w.seq += 1; w.t += 1;
        const leg = Math.floor(w.seq / 12) % 2;
        w.x += leg ? -0.7 : 0.7;
        const key = `${w.id}:${w.seq}`;
        posted.set(key, Date.now());
        return call(server.base, 'field', 'POST', `/incidents/${incident}/responders/${w.id}/messages`,
          { seq: w.seq, t: w.t, x: w.x, y: 0, z: 0, heading: leg ? Math.PI : 0 }).then(() => answered.set(key, Date.now()));
      }));
      const countersBefore = await serverCounters(server.base);
      log(`${name}: ${RESPONDERS} responders posting for ${SECONDS} s`);
      const end = Date.now() + SECONDS * 1000;
      let moving = null;
      let next = Date.now();
      while (Date.now() < end) {
        await stepAll();
        // Halfway: the camera pans for 5 s while the updates go on.
        if (!moving && Date.now() > end - (SECONDS * 1000) / 2) {
          // BENCH_TRACE=name: a Chromium trace (name.page.json, name.before.json) of the motion (every process's threads), for
          // chrome://tracing or Perfetto.
          if (process.env.BENCH_TRACE) await browser.startTracing(page, { path: `${process.env.BENCH_TRACE}.${prefix === '/' ? 'page' : 'before'}.json`, categories: ['devtools.timeline', 'disabled-by-default-devtools.timeline', 'gpu', 'viz', 'cc', 'blink', 'v8.execute', 'toplevel'] });
          const cpuBefore = chromiumCpu();
          moving = page.evaluate(() => new Promise((resolve) => {
            const { view } = window.lantern;
            const frames = view.frames;
            const captures = view.captures;
            const started = performance.now();
            const x = view.planControls.target.x;
            const move = () => {
              const t = (performance.now() - started) / 1000;
              view.planControls.target.x = x + 4 * Math.sin(t * 2);
              view.plan.position.x = view.planControls.target.x;
              view.invalidate();
              if (t < 5) requestAnimationFrame(move);
              else {
                // Where the moving frames' main-thread time went, and the time between frames
                // (the rest: the GPU process's fill, the live stream, the board, style and layout).
                const steps = (view.stepMs ?? []).filter((s) => s.at >= started);
                const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)] ?? null;
                const of = (k) => Math.round(median(steps.map((s) => s[k])) * 10) / 10;
                const gaps = steps.slice(1).map((s, i) => s.at - steps[i].at);
                resolve({
                  fps: (view.frames - frames) / t, points: view.stillPoints, pointCaptures: view.captures - captures,
                  frameMs: { n: steps.length, between: Math.round(median(gaps) ?? 0), before: of('before'), scene: of('scene'), overlay: of('overlay'), after: of('after') },
                  resolution: view.resolution,
                });
              }
            };
            requestAnimationFrame(move);
          })).then((camera) => {
            const cpuAfter = chromiumCpu();
            const frames = camera.fps * 5;
            camera.cpuMsPerFrame = Object.fromEntries(Object.keys(cpuAfter).map((k) => [k, Math.round(((cpuAfter[k] - (cpuBefore[k] ?? 0)) * 1000) / frames)]));
            return camera;
          });
        }
        next += 1000;
        await sleep(Math.max(0, next - Date.now()));
      }
      await sleep(3000);
      const camera = await moving;
      if (process.env.BENCH_TRACE) await browser.stopTracing();
      const counters = counterMeans(countersBefore, await serverCounters(server.base));
      const hostAfter = await host();
      const still = await page.evaluate(() => ({ captures: window.lantern.view.captures, captureMs: window.lantern.view.captureMs }));
      const { receivedLog, drawnLog } = await page.evaluate(() => ({ receivedLog: window.lantern.responders.receivedLog, drawnLog: window.lantern.responders.drawnLog }));
      const received = new Map(receivedLog.map(([id, seq, at]) => [`${id}:${seq}`, at]));
      const bareLog = await bare.evaluate(() => window.bareLog);
      const delivered = new Map(bareLog.map(([id, seq, at]) => [`${id}:${seq}`, at]));
      const delivery = []; const viewerAfterDelivery = [];
      for (const [key, at] of delivered) if (posted.has(key)) delivery.push(at - posted.get(key));
      for (const [id, seq, at] of drawnLog) {
        const d = delivered.get(`${id}:${seq}`);
        if (d !== undefined) viewerAfterDelivery.push(at - d);
      }
      const server_ = []; const pageShare = []; const total = [];
      const answer = [...answered].map(([key, at]) => at - posted.get(key));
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
      return {
        page: name, responders: RESPONDERS, seconds: SECONDS, points: POINTS, fixes: posted.size,
        host: { ...hostBefore, load: `${hostBefore.load} before, ${hostAfter.load} after` },
        firstFrameSincePageOpenMs: Math.round(firstFrameMs), firstFrameStepsMs: firstFrameSteps, idleFramesPerSecond: idle, clickToFrameMs: Math.round(clickMs),
        cameraMoving: { fps: Math.round(camera.fps * 10) / 10, stillPointBudget: camera.points, pointCapturesWhileMoving: camera.pointCaptures, frameMs: camera.frameMs, resolution: camera.resolution, cpuMsPerFrame: camera.cpuMsPerFrame },
        stillFrames: { captures: still.captures, captureMs: summary(still.captureMs) },
        postToDrawnMs: summary(total), serverShareMs: summary(server_), postAnsweredMs: summary(answer), pageShareMs: summary(pageShare),
        bareClientReceivedMs: summary(delivery), viewerAfterBareClientMs: summary(viewerAfterDelivery),
        fixesNeverDrawn: skipped, fixesNeverReceived: notReceived,
        server: counters,
      };
  } finally {
    await bareContext?.close();
    await context.close();
  }
}

// Target, wanted, then one column per page measured; `met` judges the last page.
function printTable(results) {
  const rows = [
    ['POST -> marker drawn, median / p95', '150 / 300 ms', (r) => `${r.postToDrawnMs.median} / ${r.postToDrawnMs.p95} ms`, (r) => r.postToDrawnMs.median <= 150 && r.postToDrawnMs.p95 <= 300],
    ['  the POST answered (committed), median / p95', '', (r) => `${r.postAnsweredMs.median} / ${r.postAnsweredMs.p95} ms`],
    ['  a bare websocket page received it', '', (r) => `${r.bareClientReceivedMs.median} / ${r.bareClientReceivedMs.p95} ms`],
    ['  the viewer received it (the server)', '', (r) => `${r.serverShareMs.median} / ${r.serverShareMs.p95} ms`],
    ['  the page: received -> drawn', '', (r) => `${r.pageShareMs.median} / ${r.pageShareMs.p95} ms`],
    ['fixes never received / never drawn', '0 / 0', (r) => `${r.fixesNeverReceived} / ${r.fixesNeverDrawn} of ${r.fixes}`, (r) => r.fixesNeverReceived === 0 && r.fixesNeverDrawn === 0],
    ['frames/s while idle', '0', (r) => `${r.idleFramesPerSecond}`, (r) => r.idleFramesPerSecond === 0],
    ['frames/s, plan camera moving', '>= 20', (r) => `${r.cameraMoving.fps}`, (r) => r.cameraMoving.fps >= 20],
    ['  moving frame: between / before / scene / overlay / after', '', (r) => { const f = r.cameraMoving.frameMs; return `${f.between} / ${f.before} / ${f.scene} / ${f.overlay} / ${f.after} ms`; }],
    ['  CPU a moving frame: GPU process / renderers / browser', '', (r) => { const c = r.cameraMoving.cpuMsPerFrame ?? {}; return `${c['gpu-process'] ?? '-'} / ${c.renderer ?? '-'} / ${c.browser ?? '-'} ms`; }],
    ['first frame with the building after open', '<= 1000 ms', (r) => `${r.firstFrameSincePageOpenMs} ms`, (r) => r.firstFrameSincePageOpenMs <= 1000],
    ['  bundle run / view made / signed in / plan received / built / drawn', '', (r) => { const t = r.firstFrameStepsMs; return [t.script, t.view, t.signedIn, t.plan, t.planBuilt, t.drawn].map((v) => v ?? '-').join(' / '); }],
    ['click on a row -> its frame', '<= 100 ms', (r) => `${r.clickToFrameMs} ms`, (r) => r.clickToFrameMs <= 100],
    ['host load average (1, 5, 15 min)', '', (r) => r.host.load.split(' before')[0]],
  ];
  const line = (cells) => console.error(cells.map((c, i) => String(c).padEnd(i === 0 ? 58 : 30)).join(' ').trimEnd());
  line(['target', 'wanted', ...results.map((r) => r.page)]);
  for (const [what, wanted, show, met] of rows) {
    const last = results.at(-1);
    line([what, wanted, ...results.map(show), met ? (met(last) ? 'met' : 'NOT met') : '']);
  }
}

async function main() {
  const pages = [];
  let web;
  if (process.env.BENCH_BEFORE) {
    log(`building the page of ${process.env.BENCH_BEFORE}`);
    const before = buildPageAt(process.env.BENCH_BEFORE);
    web = mkdtempSync(path.join(tmpdir(), 'lantern-pages-'));
    cpSync(path.join(WEB, 'dist'), web, { recursive: true });
    cpSync(before, path.join(web, 'before'), { recursive: true });
    pages.push([`before (${process.env.BENCH_BEFORE.slice(0, 7)})`, '/before/']);
  }
  pages.push(['this page', '/']);
  const server = await startServer({ web });
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, args: FLAGS });
  try {
    const { id: building } = await call(server.base, 'operator', 'POST', '/buildings', plan());
    log(`uploading a ${POINTS}-point scan`);
    const upload = await call(server.base, 'operator', 'PUT', `/buildings/${building}/pointcloud?format=ply`, scanPly(POINTS), 'application/octet-stream');
    await waitForJob(server.base, upload.job, 900_000);
    const results = [];
    for (const [name, prefix] of pages) results.push(await measurePage(browser, server, building, name, prefix));
    console.error('');
    printTable(results);
    if (process.env.BENCH_JSON) writeFileSync(process.env.BENCH_JSON, JSON.stringify(results, null, 1));
    console.log(JSON.stringify(results));
  } finally {
    await browser.close();
    server.child.kill();
  }
}

main().catch((error) => {
  console.error(error);
  process.exitCode = 1;
});
