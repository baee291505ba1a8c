// Shared by the browser test and the screenshot script: Debian's chromium driven by
// playwright-core (no browser download), and replay.html opened from a file:// URL.
import { existsSync } from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

export const CHROMIUM = process.env.LANEFREE_CHROMIUM || '/usr/bin/chromium';

// flags for a closed network, as root, without a GPU
const FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--disable-extensions', '--mute-audio'];

export async function launch() {
  if (!existsSync(CHROMIUM)) throw new Error(`${CHROMIUM} not found: run scripts/install-deps.sh (Debian package chromium)`);
  return chromium.launch({ executablePath: CHROMIUM, headless: true, args: FLAGS });
}

// opens replay.html in a new page of the given size; collects console errors and page errors
export async function openReplay(browser, htmlPath, { width = 1280, height = 900 } = {}) {
  const page = await browser.newPage({ viewport: { width, height }, deviceScaleFactor: 1 });
  const errors = [];
  page.on('console', (msg) => { if (msg.type() === 'error') errors.push(`console: ${msg.text()}`); });
  page.on('pageerror', (err) => errors.push(`page error: ${err.message}`));
  page.on('requestfailed', (req) => errors.push(`request failed: ${req.url()}`));
  const requests = [];
  page.on('request', (req) => requests.push(req.url()));
  await page.goto(pathToFileURL(path.resolve(htmlPath)).href);
  await page.waitForFunction(() => window.lanefreeReplay && window.lanefreeReplay.ready, null, { timeout: 20000 });
  return { page, errors, requests };
}
