// `spikelane serve` in a real browser: headless Chromium (Debian's `chromium` package, driven
// by playwright-core) opens the page against a server started on a free port, waits until
// vehicles are drawn and the panel's counters move, clicks a vehicle, checks that its curve
// appears and grows (and an ESN's next to it), saves a screenshot, and stops the server with
// SIGINT (README, Live demo).
//
// Environment: SPIKELANE_BIN (default target/debug/spikelane), CHROMIUM (default
// /usr/bin/chromium), SCREENSHOT (default target/browser/serve-demo.png), MINUTES (of the
// synthetic highway, default 1.5), EPOCHS (of the SNN, default 3), FOLLOW (updates the followed
// curve must grow by, default 3).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const BIN = process.env.SPIKELANE_BIN || join(root, 'target', 'debug', 'spikelane');
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SHOT = process.env.SCREENSHOT || join(root, 'target', 'browser', 'serve-demo.png');
// The README's screenshot: MINUTES=6 EPOCHS=100 FOLLOW=60 SCREENSHOT=../../docs/serve-demo.png npm test
const MINUTES = process.env.MINUTES || '1.5';  // of synthetic highway
const EPOCHS = process.env.EPOCHS || '3';
const FOLLOW = Number(process.env.FOLLOW || '3');  // updates the curve must grow by
// Without the background-networking flags Chromium's own connections are refused by a
// closed network and slow it down.
const FLAGS = ['--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync'];

function spikelane(args) {
  execFileSync(BIN, args, { stdio: ['ignore', 'ignore', 'inherit'] });
}

/// The URL the server prints on its first stdout line.
function url(server) {
  return new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (chunk) => {
      out += chunk;
      const m = out.match(/spikelane serve: (http:\/\/\S+)/);
      if (m) resolve(m[1]);
    });
    server.on('exit', (code) => reject(new Error(`spikelane serve exited (${code}) before printing its URL`)));
  });
}

test('the page draws the stream, moves its panel and follows a clicked vehicle', { timeout: 120_000 }, async () => {
  assert.ok(existsSync(CHROMIUM),
    `no Chromium at ${CHROMIUM}: install Debian's package (apt-get update && apt-get install -y chromium) or set CHROMIUM`);
  assert.ok(existsSync(BIN), `no spikelane binary at ${BIN}: cargo build first, or set SPIKELANE_BIN`);
  const dir = mkdtempSync(join(tmpdir(), 'spikelane-browser-'));
  let server, context;
  try {
    // A short synthetic highway and a briefly trained SNN (seeded: the same every run).
    spikelane(['synth', '--minutes', MINUTES, '--seed', '3', '--out', join(dir, 'data')]);
    spikelane(['extract', '--format', 'highd', '--input', join(dir, 'data'), '--out', join(dir, 'w.csv')]);
    spikelane(['train', '--model', 'snn', '--windows', join(dir, 'w.csv'), '--epochs', EPOCHS,
      '--balance', 'undersample', '--out', join(dir, 'snn.ron')]);
    // An ESN (its readout by ridge regression) whose curves are drawn next to the SNN's.
    spikelane(['train', '--model', 'esn', '--windows', join(dir, 'w.csv'), '--ridge', '--epochs', '1',
      '--out', join(dir, 'esn.ron')]);
    server = spawn(BIN, ['serve', '--port', '0', '--model', join(dir, 'snn.ron'), '--baseline',
      join(dir, 'esn.ron'), '--format', 'highd', '--input', join(dir, 'data'), '--speed', '2'],
    { stdio: ['ignore', 'pipe', 'pipe'] });
    let log = '';
    server.stderr.on('data', (chunk) => { log += chunk; });
    const exited = new Promise((resolve) => server.on('exit', (code, signal) => resolve({ code, signal })));
    const address = await url(server);

    context = await chromium.launchPersistentContext(join(dir, 'profile'), {
      executablePath: CHROMIUM, headless: true, chromiumSandbox: false, args: FLAGS,
      viewport: { width: 1500, height: 900 },
    });
    const page = context.pages()[0] || await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    await page.goto(address);

    // Vehicles are drawn on the road.
    await page.waitForFunction(() => window.demo.drawn > 0 && window.demo.road !== null, null, { timeout: 30_000 });
    const outside = await page.evaluate(() => {
      const c = document.getElementById('road');
      return window.demo.hits.filter((h) => h.x < 0 || h.y < 0 || h.x + h.w > c.width || h.y + h.h > c.height);
    });
    assert.deepEqual(outside, [], 'vehicles drawn off the road canvas');
    // The panel's counters move.
    const before = await page.textContent('#updates');
    await page.waitForFunction((b) => {
      const now = document.getElementById('updates').textContent;
      return now !== '–' && now !== b && Number(now.replace(/,/g, '')) > 0;
    }, before, { timeout: 30_000 });
    const panel = await page.evaluate(() => Object.fromEntries(
      ['updates-per-s', 'latency-p99', 'sops-per-s', 'energy-event', 'energy-dense', 'false-alarms']
        .map((id) => [id, document.getElementById(id).textContent])));
    assert.match(panel['latency-p99'], /µs$/);
    assert.match(panel['energy-event'], /pJ$/);
    assert.ok(parseFloat(panel['energy-dense']) > parseFloat(panel['energy-event']), JSON.stringify(panel));
    assert.match(panel['false-alarms'], /^[\d,]+$/);

    // Click a vehicle that has updates: its curve appears and grows as updates arrive.
    await page.waitForFunction(() => window.demo.hits.some((h) => window.demo.history.has(h.name)), null, { timeout: 30_000 });
    const spot = await page.evaluate(() => {
      const c = document.getElementById('road'), r = c.getBoundingClientRect();
      // Preferably one that changes lane (its t_s and t_c are marked on the curve).
      const updated = window.demo.hits.filter((v) => window.demo.history.has(v.name));
      const h = updated.find((v) => window.demo.truth.has(v.name)) || updated[0];
      return { x: r.left + (h.x + h.w / 2) * r.width / c.width, y: r.top + (h.y + h.h / 2) * r.height / c.height };
    });
    await page.mouse.click(spot.x, spot.y);
    const selected = await page.waitForFunction(() => window.demo.selected, null, { timeout: 5_000 });
    const name = await selected.jsonValue();
    assert.match(await page.textContent('#chart-title'), new RegExp(`vehicle ${name}:`));
    const points = await (await page.waitForFunction(() => window.demo.curvePoints > 0 && window.demo.curvePoints,
      null, { timeout: 10_000 })).jsonValue();
    await page.waitForFunction(([n, more]) => window.demo.curvePoints > n + more, [points, FOLLOW],
      { timeout: 60_000 });
    // The ESN's curve of the same vehicle too.
    await page.waitForFunction((v) => (window.demo.baselines.get(v) || {}).esn?.length > 0, name,
      { timeout: 10_000 });

    mkdirSync(dirname(SHOT), { recursive: true });
    await page.screenshot({ path: SHOT });
    assert.deepEqual(errors, []);
    await context.close();
    context = null;

    // Ctrl-C stops the server cleanly: the stream's summary, exit status 130.
    server.kill('SIGINT');
    const { code } = await exited;
    server = null;
    assert.equal(code, 130, log);
    assert.match(log, /stream \(windowed mode/);
  } finally {
    if (context) await context.close();
    if (server) server.kill('SIGKILL');
    rmSync(dir, { recursive: true, force: true });
  }
});
