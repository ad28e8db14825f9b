// Recorded human placements (tests/data/humans_original.csv) driven through the UI with
// pointer events at the canvas pixels of their world coordinates give the same outcome as the
// native simulation (`vtools run`, computed now, so the expectation follows the physics).
//
// The page runs at 1 CSS px per world unit (?scale=1) on whole-pixel offsets, so the pixel
// (x, 600 - y) from the canvas corner is exactly the world point (x, y); the rows chosen have
// whole-number coordinates, and the test checks that the logged position is the recorded one.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { launch, open, selectTool, clickWorld, rows, nativeRun, artifact, REPO } from './helpers.mjs';

const PER_LEVEL = { success: 2, failure: 1 };

function parseCSV(text) {
  const [head, ...lines] = text.trim().split('\n');
  const cols = head.split(',');
  return lines.map((l) => Object.fromEntries(l.split(',').map((v, i) => [cols[i], v])));
}

/** The first recorded successes and failures per level with whole-pixel coordinates. */
async function choosePlacements() {
  const all = parseCSV(await readFile(path.join(REPO, 'tests/data/humans_original.csv'), 'utf8'));
  const picked = [];
  const counts = new Map();
  for (const r of all) {
    const x = Number(r.PosX), y = Number(r.PosY);
    if (!Number.isInteger(x) || !Number.isInteger(y)) continue;
    const kind = r.SuccessPlace === 'True' ? 'success' : 'failure';
    const key = `${r.Trial}:${kind}`;
    if ((counts.get(key) ?? 0) >= PER_LEVEL[kind]) continue;
    counts.set(key, (counts.get(key) ?? 0) + 1);
    picked.push({ level: r.Trial, tool: r.Tool, x, y });
  }
  return picked.sort((a, b) => a.level.localeCompare(b.level));
}

async function mapLimit(items, n, fn) {
  const out = new Array(items.length);
  let next = 0;
  await Promise.all(Array.from({ length: n }, async () => {
    while (next < items.length) {
      const i = next++;
      out[i] = await fn(items[i]);
    }
  }));
  return out;
}

test('recorded placements give the native outcome when played through the page', async (t) => {
  const placements = await choosePlacements();
  assert.ok(placements.length >= 50, `${placements.length} placements`);
  const t0 = Date.now();
  const expected = await mapLimit(placements, 2, (p) => nativeRun(p.level, p.tool, p.x, p.y));
  t.diagnostic(`native outcomes in ${Date.now() - t0} ms`);
  const t1 = Date.now();
  const env = await launch({ viewport: { width: 1000, height: 800 } });
  const results = [];
  try {
    const { page } = env;
    await open(env, `?level=${placements[0].level}&scale=1&speed=400`);
    const rect = await page.evaluate(() => document.getElementById('scene').getBoundingClientRect().toJSON());
    assert.equal(rect.width, 600, 'one CSS px per world unit');
    assert.ok(Number.isInteger(rect.left) && Number.isInteger(rect.top), `canvas on whole pixels: ${rect.left}, ${rect.top}`);
    for (const [i, p] of placements.entries()) {
      if ((await page.inputValue('#level-chooser')) !== p.level) {
        await page.selectOption('#level-chooser', p.level);
      } else if ((await page.getAttribute('#stage', 'data-phase')) !== 'idle') {
        await page.click('#reset-btn');
      }
      await page.waitForSelector(`#scene[data-level="${p.level}"]`);
      await selectTool(page, p.tool);
      const before = (await rows(page)).length;
      const refusalsBefore = Number((await page.getAttribute('#stage', 'data-refusals')) ?? 0);
      await clickWorld(page, p.x, p.y);
      let ui;
      const refusals = Number((await page.getAttribute('#stage', 'data-refusals')) ?? 0);
      if (refusals > refusalsBefore) {
        ui = 'invalid';
      } else {
        await page.waitForFunction((n) => {
          const r = window.vtools.rows();
          return r.length > n && r[r.length - 1].RunEnd !== 'pending';
        }, before, { timeout: 30000, polling: 50 });
        const row = (await rows(page)).at(-1);
        assert.deepEqual([row.Trial, row.Tool, row.PosX, row.PosY], [p.level, p.tool, p.x, p.y], 'logged exactly');
        const phase = await page.getAttribute('#stage', 'data-phase');
        assert.equal(phase === 'solved', row.SuccessPlace, 'the banner agrees with the row');
        ui = row.SuccessPlace ? 'solved' : 'not_solved';
      }
      results.push({ ...p, native: expected[i], ui });
    }
  } finally {
    await env.close();
  }
  t.diagnostic(`played through the page in ${Date.now() - t1} ms`);
  const agree = results.filter((r) => r.native === r.ui).length;
  const solved = results.filter((r) => r.native === 'solved').length;
  t.diagnostic(`replay: ${agree}/${results.length} agree (${solved} solved natively, ${results.filter((r) => r.native === 'invalid').length} invalid)`);
  await artifact('replay.json', JSON.stringify({ agree, total: results.length, results }, null, 1));
  assert.ok(solved >= 10 && solved <= results.length - 10, 'the sample has both outcomes');
  assert.deepEqual(results.filter((r) => r.native !== r.ui), [], 'every placement agrees');
});
