// Headless Chromium against a running `ductus studio`: add and drag targets, watch the trajectory
// and the speed plot change, change the seed, set θ by hand, take a screenshot, plot to sim:grbl,
// generate a tag from a shape model.
// Usage: node studio.test.mjs URL OUT_DIR
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import assert from 'node:assert/strict';

const [url, outDir] = process.argv.slice(2);
const profile = mkdtempSync(join(tmpdir(), 'ductus-chromium-'));
const args = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync'];

const step = (what) => console.log(`studio.test: ${what}`);
let context;
try {
  // A fresh profile (the user-data-dir) per run; playwright passes it as --user-data-dir.
  context = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium', args, headless: true, timeout: 60000, viewport: { width: 1280, height: 860 },
  });
  const page = await context.newPage();
  page.setDefaultTimeout(20000);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  await page.waitForSelector('body[data-ready="1"]');
  assert.equal(await page.inputValue('#model'), 'jules.dpp', 'the --model is chosen');

  const updates = async () => Number(await page.evaluate(() => document.body.dataset.updates || 0));
  const paths = async () => ({
    traj: await page.getAttribute('#traj-path', 'd'),
    speed: await page.getAttribute('#speed-path', 'd'),
  });
  // Waits for a reply newer than `after` and for the page to have nothing in flight or pending.
  const settled = async (after) => {
    await page.waitForFunction((n) => Number(document.body.dataset.updates || 0) > n && document.body.dataset.busy === '0', after);
  };

  const box = await page.locator('#canvas').boundingBox();
  const at = (fx, fy) => [box.x + fx * box.width, box.y + fy * box.height];
  step('add targets (two gestures)');
  let n = await updates();
  for (const [fx, fy] of [[0.2, 0.45], [0.3, 0.3], [0.4, 0.5], [0.5, 0.32], [0.6, 0.48]]) {
    await page.mouse.click(...at(fx, fy));
  }
  await page.keyboard.down('Shift');
  await page.mouse.click(...at(0.3, 0.72));
  await page.keyboard.up('Shift');
  await page.mouse.click(...at(0.55, 0.7));
  await settled(n);
  assert.equal(await page.textContent('#target-count'), '7');
  assert.equal(await page.textContent('#stroke-count'), '5');
  const before = await paths();
  assert.ok(before.traj && before.traj.split('M').length - 1 === 2, 'two pen-down runs drawn');
  assert.ok(before.speed && before.speed.length > 100, 'speed plot drawn');
  await page.waitForFunction(() => document.getElementById('plot-time').textContent.endsWith(' s'));

  step('drag a target');
  const c = await page.locator('circle[data-g="0"][data-i="2"]').boundingBox();
  n = await updates();
  await page.mouse.move(c.x + c.width / 2, c.y + c.height / 2);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) await page.mouse.move(c.x + c.width / 2 + 6 * k, c.y + c.height / 2 + 9 * k);
  await page.mouse.up();
  await settled(n);
  const dragged = await paths();
  assert.notEqual(dragged.traj, before.traj, 'trajectory follows the drag');
  assert.notEqual(dragged.speed, before.speed, 'speed plot follows the drag');
  assert.equal(await page.textContent('#target-count'), '7', 'a drag adds nothing');

  step('change the seed');
  n = await updates();
  await page.fill('#seed', '2');
  await settled(n);
  const seed2 = await paths();
  assert.notEqual(seed2.traj, dragged.traj, 'another seed, another stylisation');
  n = await updates();
  await page.fill('#seed', '1');
  await settled(n);
  assert.equal((await paths()).traj, dragged.traj, 'the same seed gives the same stylisation');

  step('screenshot');
  await page.screenshot({ path: join(outDir, 'studio.png') });

  step('own dynamics: θ slider');
  n = await updates();
  await page.selectOption('#model', '');
  await settled(n);
  const own = await paths();
  const t = await page.locator('circle[data-g="0"][data-i="3"]').boundingBox();
  n = await updates();
  await page.mouse.move(t.x + t.width / 2, t.y + t.height / 2);
  await page.mouse.down();
  await page.mouse.up();
  await page.evaluate(() => {
    const s = document.getElementById('theta');
    s.value = '0.9';
    s.dispatchEvent(new Event('input', { bubbles: true }));
  });
  await settled(n);
  assert.equal(await page.inputValue('#theta'), '0.9');
  assert.notEqual((await paths()).traj, own.traj, 'θ bends the stroke');

  step('plot to sim:grbl');
  await page.click('#plot');
  await page.waitForSelector('#plot-state[data-state="running"], #plot-state[data-state="done"]');
  await page.waitForSelector('#plot-state[data-state="done"], #plot-state[data-state="failed"]', { timeout: 90000 });
  const final = await page.textContent('#plot-state');
  assert.equal(await page.getAttribute('#plot-state', 'data-state'), 'done', final);
  assert.equal(await page.evaluate(() => document.getElementById('plot-progress').value), 1);
  await page.screenshot({ path: join(outDir, 'studio-plotted.png') });

  step('generate a tag from the shape model, primed with an example');
  assert.equal(await page.inputValue('#vtp'), 'shapes.vtp', 'the shape model is listed apart from the style models');
  n = await updates();
  await page.selectOption('#prime-vtp', ['A.gml']);
  await page.fill('#gen-targets', '24');
  await page.click('#generate');
  await settled(n);
  assert.match(await page.textContent('#generate-message'), /^generated \d+ targets/);
  assert.notEqual(await page.textContent('#target-count'), '7', 'the tag replaces the drawing');
  assert.ok(Number(await page.textContent('#target-count')) >= 2);
  assert.notEqual((await paths()).traj, own.traj, 'the tag is drawn');
  await page.screenshot({ path: join(outDir, 'studio-generated.png') });
  assert.deepEqual(errors, [], 'no script errors');
  step(`ok (${final})`);
} finally {
  if (context) await context.close();
  rmSync(profile, { recursive: true, force: true });
}
