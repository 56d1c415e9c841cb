// What both browser tests (e2e.mjs, e2e_coaxial.mjs) share: the command line, the skip rule (exit
// 77 without chromium or playwright-core), the check log, and a free local port.
import fs from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import path from 'node:path';

/** `--key value` pairs of the command line as an object. */
export const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));

export function skip(why) {
  console.log(`SKIP: ${why}`);
  process.exit(77);
}

/** playwright-core's chromium launcher, or a skip naming what is missing. */
export function loadChromium() {
  const CHROMIUM = process.env.AF_CHROMIUM ?? '/usr/bin/chromium';
  if (!fs.existsSync(CHROMIUM)) skip(`${CHROMIUM} not found (apt-get install chromium; scripts/install-deps.sh test)`);
  const nodeModules = process.env.AF_WEB_NODE_MODULES;
  if (!nodeModules || !fs.existsSync(path.join(nodeModules, 'playwright-core'))) skip('playwright-core not installed (build the web_assets target: npm ci)');
  const { chromium } = createRequire(path.join(nodeModules, 'noop.js'))('playwright-core');
  return { chromium, CHROMIUM };
}

/** Every failed check's description, in order. */
export const failures = [];
export function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}
