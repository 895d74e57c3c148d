// Starts the real Lantern server for the browser tests: a temporary data folder, a config with
// known tokens, a free loopback port. The binary is $LANTERN_BIN, or built here with cargo.

import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, writeFileSync, existsSync } from 'node:fs';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const WEB = path.resolve(here, '..');
export const ROOT = path.resolve(WEB, '..');
export const TOKENS = { admin: 'test-admin-token', operator: 'test-operator-token', commander: 'test-commander-token', field: 'test-field-token' };

function freePort() {
  return new Promise((resolve, reject) => {
    const server = createServer();
    server.unref();
    server.on('error', reject);
    server.listen(0, '127.0.0.1', () => {
      const { port } = server.address();
      server.close(() => resolve(port));
    });
  });
}

// The server binary: $LANTERN_BIN, else `cargo build --release -p lantern` (once, cached by cargo).
export function serverBinary() {
  if (process.env.LANTERN_BIN) return process.env.LANTERN_BIN;
  execFileSync('cargo', ['build', '--release', '-p', 'lantern'], { cwd: ROOT, stdio: 'inherit' });
  const target = process.env.CARGO_TARGET_DIR ?? path.join(ROOT, 'target');
  return path.join(target, 'release', 'lantern');
}

// `extra`: more lines of the config file (whole tables: they go after the tokens); `web`: the
// folder of the page served (the built viewer by default).
export async function startServer({ extra = [], web } = {}) {
  const dist = web ?? path.join(WEB, 'dist');
  if (!existsSync(path.join(dist, 'index.html'))) throw new Error(`${dist} is not built: run \`npm run build\` in web/`);
  const binary = serverBinary();
  const dir = mkdtempSync(path.join(tmpdir(), 'lantern-web-'));
  const port = await freePort();
  const tokens = Object.entries(TOKENS)
    .map(([role, token]) => `[[tokens]]\nname = "${role}"\nrole = "${role}"\ntoken = "${token}"\n`).join('\n');
  const config = path.join(dir, 'server.toml');
  writeFileSync(config, [
    `listen = "127.0.0.1:${port}"`,
    `database = "${path.join(dir, 'lantern.db')}"`,
    `data_dir = "${path.join(dir, 'assets')}"`,
    `web_dir = "${dist}"`,
    '[limits]', 'requests_per_second = 1000', 'burst = 5000', '', tokens, ...extra,
  ].join('\n'));
  // LANTERN_* variables override the server's config: pass none of ours (LANTERN_BIN...) through.
  const env = Object.fromEntries(Object.entries(process.env).filter(([k]) => !k.startsWith('LANTERN_')));
  const child = spawn(binary, ['serve', '--config', config], { cwd: dir, env, stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  child.stdout.on('data', (d) => { log += d; });
  child.stderr.on('data', (d) => { log += d; });
  const base = `http://127.0.0.1:${port}`;
  const deadline = Date.now() + 30_000;
  while (Date.now() < deadline) {
    if (child.exitCode !== null) throw new Error(`server exited with ${child.exitCode}:\n${log}`);
    try {
      if ((await fetch(`${base}/api/v1/health`)).ok) return { base, child, dir, log: () => log };
    } catch { /* not listening yet */ }
    await new Promise((r) => setTimeout(r, 200));
  }
  child.kill();
  throw new Error(`server not healthy within 30 s:\n${log}`);
}

// JSON request with a role's token; throws with the server's message on an error status.
export async function call(base, role, method, url, body, contentType = 'application/json') {
  const response = await fetch(`${base}/api/v1${url}`, {
    method,
    headers: { Authorization: `Bearer ${TOKENS[role]}`, 'Content-Type': contentType },
    body: body === undefined ? undefined : (typeof body === 'string' ? body : JSON.stringify(body)),
  });
  const text = await response.text();
  if (!response.ok) throw new Error(`${method} ${url}: ${response.status} ${text}`);
  return text ? JSON.parse(text) : null;
}
