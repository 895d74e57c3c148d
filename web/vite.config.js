// Build: one bundle in web/dist that the server serves at `/` (bare imports such as "three"
// and "potree-core" are resolved from node_modules here, so the browser needs no import map).
import { defineConfig } from 'vite';

export default defineConfig({
  base: '/',
  build: { outDir: 'dist', emptyOutDir: true, chunkSizeWarningLimit: 2000 },
  server: { proxy: { '/api': { target: process.env.LANTERN_URL ?? 'http://127.0.0.1:8080', ws: true } } },
});
