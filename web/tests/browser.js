// What the browser tests and scripts share: Chromium's flags for software GL (SwiftShader, as on
// a laptop without a GPU driver) and waiting for a server job.

import { call } from './server.js';

export const FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--use-gl=angle', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];

// Waits for a job (prior, point-cloud conversion) to finish; throws if it failed.
export async function waitForJob(base, job, timeoutMs = 120_000) {
  const deadline = Date.now() + timeoutMs;
  while (Date.now() < deadline) {
    const state = await call(base, 'operator', 'GET', `/jobs/${job}`);
    if (state.state === 'done') return state;
    if (state.state === 'failed') throw new Error(`job ${job} failed: ${state.message}`);
    await new Promise((r) => setTimeout(r, 200));
  }
  throw new Error(`job ${job} not done within ${timeoutMs} ms`);
}
