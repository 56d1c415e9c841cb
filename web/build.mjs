// Bundles the training view with esbuild: src/main.js (+ its CSS, three.js, uPlot) into
// <outdir>/app.js and app.css, and copies index.html and the icon. Usage:
//   node build.mjs [--outdir <folder>] [--dev]
import * as esbuild from 'esbuild';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outIndex = args.indexOf('--outdir');
const outdir = path.resolve(outIndex >= 0 ? args[outIndex + 1] : path.join(here, 'dist'));
const dev = args.includes('--dev');

// build into a fresh temporary folder and swap it in, so a failed build never leaves a
// half-written asset folder behind and stale files never linger
const tmp = `${outdir}.tmp-${process.pid}`;
fs.rmSync(tmp, { recursive: true, force: true });
fs.mkdirSync(tmp, { recursive: true });
try {
  await esbuild.build({
    entryPoints: { app: path.join(here, 'src/main.js') },
    bundle: true,
    format: 'esm',
    target: ['es2020'],
    minify: !dev,
    sourcemap: true,
    outdir: tmp,
    legalComments: 'linked',
    logLevel: 'warning',
  });
  for (const f of ['index.html', 'favicon.svg']) {
    fs.copyFileSync(path.join(here, 'src', f), path.join(tmp, f));
  }
  fs.rmSync(outdir, { recursive: true, force: true });
  fs.renameSync(tmp, outdir);
} catch (e) {
  fs.rmSync(tmp, { recursive: true, force: true });
  console.error(`web build failed: ${e.message}`);
  process.exit(1);
}
