#!/usr/bin/env node
// A PNG of a run's replay.html at one moment:
//   node tests/browser/screenshot.mjs RUN_DIR OUT.png [--time T | --busiest] [--width W] [--height H]
//                                     [--trails] [--select ID] [--zoom Z] [--center X,Y]
// RUN_DIR may also be the replay.html itself. --busiest (the default) picks the first frame with
// the most vehicles on the road; --zoom is relative to the fitted view, --center in m.
// Exit status 2 on bad arguments, 1 when the page reports an error.
import { existsSync, statSync } from 'node:fs';
import path from 'node:path';
import { launch, openReplay } from './lib.mjs';

function usage(msg) {
  if (msg) console.error(`screenshot.mjs: ${msg}`);
  console.error('usage: node tests/browser/screenshot.mjs RUN_DIR OUT.png [--time T | --busiest] [--width W] [--height H] [--trails] [--select ID] [--zoom Z] [--center X,Y]');
  process.exit(2);
}

const args = process.argv.slice(2);
const pos = [];
const opt = { time: null, width: 1400, height: 1000, trails: false, select: null, zoom: 1, center: [0, 0] };
for (let i = 0; i < args.length; i++) {
  const a = args[i];
  const value = () => { if (i + 1 >= args.length) usage(`${a} needs a value`); return args[++i]; };
  const number = () => { const v = Number(value()); if (!Number.isFinite(v)) usage(`${a}: expected a number`); return v; };
  if (a === '--time') opt.time = number();
  else if (a === '--busiest') opt.time = null;
  else if (a === '--width') opt.width = number();
  else if (a === '--height') opt.height = number();
  else if (a === '--trails') opt.trails = true;
  else if (a === '--select') opt.select = number();
  else if (a === '--zoom') opt.zoom = number();
  else if (a === '--center') {
    opt.center = value().split(',').map(Number);
    if (opt.center.length !== 2 || !opt.center.every(Number.isFinite)) usage('--center: expected X,Y in m');
  }
  else if (a.startsWith('--')) usage(`unknown option ${a}`);
  else pos.push(a);
}
if (pos.length !== 2) usage('expected RUN_DIR and OUT.png');
const [src, out] = pos;
const html = existsSync(src) && statSync(src).isDirectory() ? path.join(src, 'replay.html') : src;
if (!existsSync(html)) usage(`${html}: no such file (make one with: lanefree replay RUN_DIR)`);

const browser = await launch();
try {
  const { page, errors } = await openReplay(browser, html, { width: opt.width, height: opt.height });
  const t = await page.evaluate(({ time, trails, select, zoom, center }) => {
    const r = window.lanefreeReplay;
    r.setView({ x: center[0], y: center[1], zoom });
    const at = time === null ? r.busiestTime() : time;
    if (trails) document.getElementById('trails').click();
    if (select !== null) r.select(select);
    r.seek(at);
    return { at: r.time(), n: r.vehicles().length };
  }, opt);
  await page.screenshot({ path: out });
  if (errors.length) throw new Error(errors.join('\n'));
  console.log(`${out}: t = ${t.at.toFixed(2)} s, ${t.n} vehicles on the road`);
} finally {
  await browser.close();
}
