// An invalid placement is refused: the ghost says so before the click, the click changes
// nothing, the player is told why, and nothing is logged.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, selectTool, hover, clickWorld, rows } from './helpers.mjs';

test('placements the checker refuses are not placed and not logged', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Chaining');
    const before = await page.evaluate(() => Array.from(window.vtools.player.game.frame()));
    // Without a tool, a click only asks for one.
    await clickWorld(page, 300, 500);
    assert.match(await page.textContent('#tip'), /Choose a tool/);
    await selectTool(page, 'obj1');
    // Chaining: a grey blocker covers x 100..500; Pillar1 fills 0..100 x 0..290.
    const [bx, by] = [300, 400];
    const cases = [
      [bx, by, /grey areas/],
      [50, 150, /overlap an object/],
    ];
    for (const [x, y, why] of cases) {
      assert.equal(await hover(page, x, y), 'invalid', `ghost at (${x}, ${y})`);
      await clickWorld(page, x, y);
      assert.equal(await page.getAttribute('#stage', 'data-phase'), 'idle');
      assert.match(await page.textContent('#tip'), why);
    }
    // The checker is the crate's: the same answer as wasm's own check, reason included.
    const verdict = await page.evaluate(([x, y]) => window.vtools.player.game.check('obj1', x, y), [bx, by]);
    assert.deepEqual([verdict.valid, verdict.what], [false, 'forbidden region']);
    assert.equal(await page.textContent('#attempt-count'), '0');
    assert.equal(await page.getAttribute('#stage', 'data-refusals'), '2');
    assert.deepEqual(await rows(page), []);
    assert.deepEqual(await page.evaluate(() => Array.from(window.vtools.player.game.frame())), before, 'nothing moved');
    assert.equal((await page.evaluate(() => window.vtools.events())).filter((e) => e.Event === 'placed').length, 0);
    // A valid spot next to it turns the ghost valid.
    assert.equal(await hover(page, 50, 500), 'valid');
  } finally {
    await env.close();
  }
});
