// replay.html in a real browser (Debian's chromium through playwright-core): runs
// scenarios/etoile-20.toml with the built binary, opens the run's replay.html from a
// file:// URL and checks what it draws against trajectories.csv.
//
//   node --test tests/browser/replay.test.mjs
//
// LANEFREE_BIN: the lanefree binary (default build/lanefree); LANEFREE_TEST_OUT: where the
// screenshot goes (default build/test-output/browser).
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, statSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, beforeEach, describe, test } from 'node:test';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { launch, openReplay } from './lib.mjs';

const repo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.LANEFREE_BIN || path.join(repo, 'build', 'lanefree');
const outDir = process.env.LANEFREE_TEST_OUT || path.join(repo, 'build', 'test-output', 'browser');

// trajectories.csv by time (the printed t) -> rows
function readTrajectories(file) {
  const lines = readFileSync(file, 'utf8').trim().split('\n');
  const head = lines[0].split(',');
  const col = Object.fromEntries(head.map((h, i) => [h, i]));
  const byTime = new Map();
  for (const line of lines.slice(1)) {
    const f = line.split(',');
    const row = { id: +f[col.id], x: +f[col.x], y: +f[col.y], theta: +f[col.theta], v: +f[col.v],
                  phase: f[col.phase], inCorridor: f[col.in_corridor] === '1' };
    const t = f[col.t];
    if (!byTime.has(t)) byTime.set(t, []);
    byTime.get(t).push(row);
  }
  return byTime;
}

// a hash of every pixel of the view canvas, and the colour at a few points (CSS px)
async function canvasState(page, points = []) {
  return page.evaluate((pts) => {
    const c = document.getElementById(window.lanefreeReplay.canvasId);
    const ctx = c.getContext('2d');
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    let h = 2166136261;
    for (let i = 0; i < d.length; i += 4) h = Math.imul(h ^ (d[i] | d[i + 1] << 8 | d[i + 2] << 16), 16777619);
    const k = c.width / c.clientWidth;
    const colours = pts.map((p) => Array.from(ctx.getImageData(Math.floor(p.x * k), Math.floor(p.y * k), 1, 1).data.slice(0, 3)));
    return { hash: h >>> 0, colours };
  }, points);
}

const near = (a, b, tol) => a.every((v, i) => Math.abs(v - b[i]) <= tol);

describe('replay.html of etoile-20', () => {
  let tmp, runDir, byTime, browser, page, errors, requests, interval;

  before(async () => {
    assert.ok(existsSync(bin), `lanefree binary not found at ${bin} (build it first, or set LANEFREE_BIN)`);
    tmp = mkdtempSync(path.join(os.tmpdir(), 'lanefree-browser-'));
    runDir = path.join(tmp, 'run');
    execFileSync(bin, ['run', path.join(repo, 'scenarios', 'etoile-20.toml'), '--out', runDir, '--quiet'], { stdio: 'inherit' });
    byTime = readTrajectories(path.join(runDir, 'trajectories.csv'));
    browser = await launch();
    ({ page, errors, requests } = await openReplay(browser, path.join(runDir, 'replay.html')));
    interval = await page.evaluate(() => window.lanefreeReplay.interval);
  });

  after(async () => {
    if (browser) await browser.close();
    if (tmp) rmSync(tmp, { recursive: true, force: true });
  });

  // every test starts paused at speed x1 on the fitted view, nothing selected
  beforeEach(async () => {
    await page.evaluate(() => {
      const r = window.lanefreeReplay;
      r.pause(); r.setSpeed(1); r.select(-1); r.setView({ zoom: 1 });
    });
  });

  // the rows of trajectories.csv at frame time t
  const rowsAt = (t) => byTime.get(t.toFixed(3)) || [];

  test('loads from file:// with no error and no request but the file itself', async () => {
    assert.deepEqual(errors, []);
    assert.ok(requests.length >= 1);
    for (const url of requests) assert.ok(url.startsWith('file://'), `request to ${url}`);
    const info = await page.evaluate(() => {
      const r = window.lanefreeReplay;
      return { n: r.frameCount, interval: r.interval, duration: r.duration, scenario: r.scenario, title: document.title };
    });
    assert.equal(info.scenario, 'etoile-20');
    assert.ok(info.title.includes('etoile-20'));
    assert.ok(Math.abs(info.interval - 0.2) < 1e-12);
    // the last frame is the last multiple of 0.2 s with a vehicle on the road
    const times = [...byTime.keys()].map(Number).filter((t) => Math.abs(t / 0.2 - Math.round(t / 0.2)) < 1e-6);
    assert.equal(info.n, Math.round(Math.max(...times) / 0.2) + 1);
    assert.ok(Math.abs(info.duration - Math.max(...times)) < 1e-9);
  });

  test('vehicles are drawn where trajectories.csv puts them', async () => {
    const t = await page.evaluate(() => window.lanefreeReplay.busiestTime());
    await page.evaluate((at) => window.lanefreeReplay.seek(at), t);
    const { vs, scale, w, h } = await page.evaluate(() => {
      const r = window.lanefreeReplay, c = document.getElementById(r.canvasId);
      return { vs: r.vehicles(), scale: r.scale(), w: c.clientWidth, h: c.clientHeight };
    });
    const want = rowsAt(t);
    assert.ok(want.length >= 10, `only ${want.length} vehicles at ${t}`);
    assert.deepEqual(vs.map((v) => v.id).sort((a, b) => a - b), want.map((r) => r.id).sort((a, b) => a - b));
    for (const r of want) {
      const v = vs.find((u) => u.id === r.id);
      assert.ok(Math.abs(v.x - r.x) <= 0.0051 && Math.abs(v.y - r.y) <= 0.0051, `vehicle ${r.id}: ${v.x},${v.y} vs ${r.x},${r.y}`);
      assert.ok(Math.abs(v.theta - r.theta) <= 0.000051, `vehicle ${r.id} heading`);
      assert.ok(Math.abs(v.v - r.v) <= 0.0051, `vehicle ${r.id} speed`);
      assert.equal(v.phase, r.phase);
      assert.equal(v.inCorridor, r.inCorridor);
      // the fitted view is centred on the roundabout, y up
      assert.ok(Math.abs(v.screen.x - (w / 2 + r.x * scale)) < 0.05 && Math.abs(v.screen.y - (h / 2 - r.y * scale)) < 0.05);
    }
    // the canvas really shows each body in its destination's colour at its centre,
    // and the island where there is no vehicle
    const island = { x: w / 2, y: h / 2 };
    const { colours } = await canvasState(page, [...vs.map((v) => v.center), island]);
    vs.forEach((v, i) => assert.ok(near(colours[i], v.color, 12), `vehicle ${v.id}: pixel ${colours[i]} is not ${v.color}`));
    assert.ok(vs.every((v) => !near(colours[vs.length], v.color, 40)), 'a vehicle colour on the island');
  });

  test('decodes the same without Uint8Array.fromBase64 (older browsers)', async (ctx) => {
    // the comparison means something only where the page above decoded natively
    if (!(await page.evaluate(() => typeof Uint8Array.fromBase64 === 'function'))) {
      ctx.skip('this browser has no Uint8Array.fromBase64: both pages would take the fallback');
      return;
    }
    const t = await page.evaluate(() => window.lanefreeReplay.busiestTime());
    await page.evaluate((at) => window.lanefreeReplay.seek(at), t);
    const want = await page.evaluate(() => window.lanefreeReplay.vehicles());
    const old = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    const oldErrors = [];
    old.on('pageerror', (err) => oldErrors.push(err.message));
    await old.addInitScript(() => { delete Uint8Array.fromBase64; });
    await old.goto(pathToFileURL(path.join(runDir, 'replay.html')).href);
    await old.waitForFunction(() => window.lanefreeReplay && window.lanefreeReplay.ready);
    assert.equal(await old.evaluate(() => typeof Uint8Array.fromBase64), 'undefined');
    await old.evaluate((at) => window.lanefreeReplay.seek(at), t);
    const got = await old.evaluate(() => window.lanefreeReplay.vehicles());
    await old.close();
    assert.deepEqual(oldErrors, []);
    assert.deepEqual(got, want);
  });

  test('without DecompressionStream the page says why it shows nothing', async () => {
    const old = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    const oldErrors = [];
    old.on('pageerror', (err) => oldErrors.push(err.message));
    await old.addInitScript(() => { delete window.DecompressionStream; });
    await old.goto(pathToFileURL(path.join(runDir, 'replay.html')).href);
    await old.waitForFunction(() => getComputedStyle(document.getElementById('error')).display !== 'none');
    const text = await old.textContent('#error');
    const api = await old.evaluate(() => typeof window.lanefreeReplay);
    await old.close();
    assert.ok(text.includes('DecompressionStream'), text);
    assert.equal(api, 'undefined');
    assert.ok(oldErrors.some((m) => m.includes('DecompressionStream')), `page errors: ${oldErrors}`);
  });

  test('a body is the true rectangle ahead of its rear-edge midpoint', async () => {
    const t = 20;
    await page.evaluate((at) => window.lanefreeReplay.seek(at), t);
    const vs = await page.evaluate(() => window.lanefreeReplay.vehicles());
    // a vehicle with no other within 15 m, seen close up
    const lone = vs.find((v) => vs.every((u) => u === v || Math.hypot(u.x - v.x, u.y - v.y) > 15));
    assert.ok(lone, 'no lone vehicle at 20 s');
    const L = await page.evaluate(() => window.lanefreeReplay.vehicleLength);
    const W = await page.evaluate(() => window.lanefreeReplay.vehicleWidth);
    const cx = lone.x + Math.cos(lone.theta) * L / 2, cy = lone.y + Math.sin(lone.theta) * L / 2;
    await page.evaluate(({ x, y }) => window.lanefreeReplay.setView({ x, y, zoom: 12 }), { x: cx, y: cy });
    const at = (u, s) => ({ x: lone.x + Math.cos(lone.theta) * u - Math.sin(lone.theta) * s,
                            y: lone.y + Math.sin(lone.theta) * u + Math.cos(lone.theta) * s });
    const inside = [[0.1 * L, 0.35 * W], [0.1 * L, -0.35 * W], [0.5 * L, 0], [0.6 * L, 0.35 * W], [0.95 * L, -0.35 * W]];
    const outside = [[-0.5, 0], [L + 0.5, 0], [0.5 * L, W / 2 + 0.4], [0.5 * L, -W / 2 - 0.4]];
    const pts = await page.evaluate((world) => world.map((p) => window.lanefreeReplay.worldToScreen(p.x, p.y)),
      [...inside, ...outside].map(([u, s]) => at(u, s)));
    const { colours } = await canvasState(page, pts);
    inside.forEach((p, i) => assert.ok(near(colours[i], lone.color, 12), `inside ${p}: ${colours[i]} vs ${lone.color}`));
    outside.forEach((p, i) => assert.ok(!near(colours[inside.length + i], lone.color, 40), `outside ${p}: ${colours[inside.length + i]}`));
  });

  test('play moves time and pixels forward, pause holds them', async () => {
    await page.evaluate(() => { window.lanefreeReplay.seek(10); window.lanefreeReplay.setSpeed(4); });
    const before = await canvasState(page);
    await page.click('#play');
    await page.waitForTimeout(700);
    const playing = await page.evaluate(() => ({ t: window.lanefreeReplay.time(), p: window.lanefreeReplay.playing() }));
    assert.ok(playing.p, 'not playing after a click on play');
    assert.ok(playing.t > 10.5, `time ${playing.t} did not advance`);
    await page.click('#play');
    const paused = await page.evaluate(() => ({ t: window.lanefreeReplay.time(), p: window.lanefreeReplay.playing() }));
    assert.equal(paused.p, false);
    const held = await canvasState(page);
    assert.notEqual(held.hash, before.hash, 'the picture did not change while playing');
    await page.waitForTimeout(400);
    assert.equal(await page.evaluate(() => window.lanefreeReplay.time()), paused.t);
    assert.equal((await canvasState(page)).hash, held.hash, 'the picture changed while paused');
    // keyboard: space plays and pauses too
    await page.keyboard.press('Space');
    await page.waitForTimeout(300);
    await page.keyboard.press('Space');
    assert.ok(await page.evaluate((t0) => window.lanefreeReplay.time() > t0, paused.t));
  });

  test('the scrub bar shows the chosen frame and its time', async () => {
    await page.evaluate(() => window.lanefreeReplay.seek(5));
    const before = await canvasState(page);
    await page.locator('#scrub').fill('150');
    const t = await page.evaluate(() => window.lanefreeReplay.time());
    assert.ok(Math.abs(t - 150 * interval) < 1e-9, `time ${t} after scrubbing to frame 150`);
    assert.ok((await page.textContent('#time')).includes(`t = ${(150 * interval).toFixed(1)} s`));
    const after = await canvasState(page);
    assert.notEqual(after.hash, before.hash);
    const ids = await page.evaluate(() => window.lanefreeReplay.vehicles().map((v) => v.id).sort((a, b) => a - b));
    assert.deepEqual(ids, rowsAt(t).map((r) => r.id).sort((a, b) => a - b));
  });

  test('step buttons and arrow keys move one frame', async () => {
    await page.evaluate(() => window.lanefreeReplay.seek(30));
    await page.click('#next');
    assert.ok(Math.abs(await page.evaluate(() => window.lanefreeReplay.time()) - (30 + interval)) < 1e-9);
    await page.keyboard.press('ArrowRight');
    await page.keyboard.press('ArrowRight');
    assert.ok(Math.abs(await page.evaluate(() => window.lanefreeReplay.time()) - (30 + 3 * interval)) < 1e-9);
    await page.click('#prev');
    await page.keyboard.press('ArrowLeft');
    assert.ok(Math.abs(await page.evaluate(() => window.lanefreeReplay.time()) - (30 + interval)) < 1e-9);
  });

  test('clicking a vehicle shows its id, trip, speed, phase and corridor status', async () => {
    await page.evaluate(() => window.lanefreeReplay.seek(20));
    const vs = await page.evaluate(() => window.lanefreeReplay.vehicles());
    const lone = vs.find((v) => vs.every((u) => u === v || Math.hypot(u.x - v.x, u.y - v.y) > 8));
    const box = await page.locator('#view').boundingBox();
    await page.mouse.click(box.x + lone.center.x, box.y + lone.center.y);
    assert.equal(await page.evaluate(() => window.lanefreeReplay.selected()), lone.id);
    await page.waitForFunction((id) => document.getElementById('info').dataset.vehicle === String(id), lone.id);
    const text = await page.textContent('#info');
    const row = rowsAt(20).find((r) => r.id === lone.id);
    assert.ok(text.includes(`id${lone.id}`), text);
    assert.ok(text.includes(`(${lone.origin}) → `) && text.includes(`(${lone.destination})`), text);
    assert.ok(text.includes(`${row.v.toFixed(2)} m/s`), text);
    assert.ok(text.includes(row.phase), text);
    assert.ok(text.includes(row.inCorridor ? 'inside' : 'outside'), text);
    await page.keyboard.press('Escape');
    assert.equal(await page.evaluate(() => window.lanefreeReplay.selected()), -1);
  });

  test('wheel zooms about the cursor, drag pans, trails draw paths', async () => {
    await page.evaluate(() => window.lanefreeReplay.seek(20));
    const box = await page.locator('#view').boundingBox();
    const s0 = await page.evaluate(() => window.lanefreeReplay.scale());
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.wheel(0, -400);
    await page.waitForFunction((s) => window.lanefreeReplay.scale() > s * 1.5, s0);
    const p0 = await page.evaluate(() => window.lanefreeReplay.worldToScreen(0, 0));
    await page.mouse.down();
    await page.mouse.move(box.x + box.width / 2 + 60, box.y + box.height / 2 + 30, { steps: 5 });
    await page.mouse.up();
    const p1 = await page.evaluate(() => window.lanefreeReplay.worldToScreen(0, 0));
    assert.ok(Math.abs(p1.x - p0.x - 60) < 1 && Math.abs(p1.y - p0.y - 30) < 1, `pan moved ${p1.x - p0.x}, ${p1.y - p0.y}`);
    await page.click('#fit');
    const plain = await canvasState(page);
    await page.check('#trails');
    await page.evaluate(() => window.lanefreeReplay.render());
    assert.notEqual((await canvasState(page)).hash, plain.hash, 'trails changed nothing');
    await page.uncheck('#trails');
  });

  test('the series strip follows the current time', async () => {
    await page.evaluate(() => window.lanefreeReplay.seek(20));
    const text = await page.textContent('#stripvalues');
    const onRing = rowsAt(20).filter((r) => { const d = Math.hypot(r.x, r.y); return d >= 46 && d <= 84; }).length;
    assert.ok(text.startsWith(`at 20.0 s: ${onRing} ·`), `${text} (expected ${onRing} on the ring)`);
    const options = await page.locator('#leftseries option').allTextContents();
    assert.ok(options.includes('vehicles on the ring (frames)'));
  });

  test('a screenshot is saved', async () => {
    mkdirSync(outDir, { recursive: true });
    const file = path.join(outDir, 'etoile-20-replay.png');
    await page.evaluate(() => { const r = window.lanefreeReplay; r.seek(r.busiestTime()); });
    await page.screenshot({ path: file });
    assert.ok(statSync(file).size > 20000, `${file} is too small`);
    assert.deepEqual(errors, [], 'errors while testing');
  });
});
