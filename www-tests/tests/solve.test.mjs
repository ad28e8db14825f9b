// A known solution: the Intro level's obvious placement (a tool dropped on the ramp). The run
// plays at real-time speed, success shows at the level time the native simulation reports,
// one row is logged with SuccessPlace true, and Reset restores the level.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, selectTool, hover, clickWorld, waitRunEnd, rows, nativeVtools } from './helpers.mjs';
import { execFileSync } from 'node:child_process';

test('the Intro solution succeeds in real time and logs one successful row', async (t) => {
  const native = JSON.parse(execFileSync(nativeVtools(), ['run', 'Intro', 'obj2', '60', '540'], { encoding: 'utf8' }));
  assert.equal(native.outcome.status, 'solved', 'the native simulation solves it (levels/intro/Intro.json)');
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Intro');
    const rest = await page.evaluate(() => Array.from(window.vtools.player.game.frame()));
    await selectTool(page, 'obj2');
    assert.equal(await hover(page, 60, 540), 'valid');
    const t0 = Date.now();
    await clickWorld(page, 60, 540);
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    assert.equal(await page.textContent('#attempt-count'), '1');
    // One second in, about ten ticks of level time have been shown.
    await page.waitForTimeout(1000);
    const early = await page.evaluate(() => window.vtools.player.clock);
    assert.ok(early > 0.8 && early < 1.25, `level time after 1 s of wall time: ${early}`);
    assert.equal(await waitRunEnd(page, 30000), 'solved');
    const wall = (Date.now() - t0) / 1000;
    const shown = await page.evaluate(() => ({ clock: window.vtools.player.clock, end: window.vtools.player.endTime }));
    t.diagnostic(`solved at level time ${shown.end.toFixed(1)} s after ${wall.toFixed(2)} s of wall time`);
    assert.ok(Math.abs(shown.end - native.outcome.time_s) < 1e-9, `same end time as native: ${shown.end} vs ${native.outcome.time_s}`);
    assert.ok(Math.abs(shown.clock - shown.end) < 1e-9, 'the banner appears when the display reaches that tick');
    assert.ok(Math.abs(wall - native.outcome.time_s) < 0.6, `real-time speed: ${wall} s for ${native.outcome.time_s} s`);
    assert.equal(await page.textContent('#banner'), 'Success!');

    const logged = await rows(page);
    assert.equal(logged.length, 1);
    const r = logged[0];
    assert.deepEqual(
      [r.Trial, r.AttemptNum, r.Tool, r.PosX, r.PosY, r.SuccessPlace, r.SuccessTrial, r.RunEnd],
      ['Intro', 0, 'obj2', 60, 540, true, true, 'solved']);
    assert.ok(r.Time > 0 && r.Time < 60000);

    await page.click('#reset-btn');
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'idle');
    assert.deepEqual(await page.evaluate(() => Array.from(window.vtools.player.game.frame())), rest, 'the level is back at rest');
    assert.equal(await page.evaluate(() => window.vtools.player.scene.objects.some((o) => o.kind === 'tool')), false);
    assert.equal(await page.textContent('#attempt-count'), '1', 'the attempt counter keeps counting');
    const events = (await page.evaluate(() => window.vtools.events())).map((e) => e.Event);
    assert.deepEqual(events.filter((e) => e !== 'level_start'), ['tool_select', 'reset']);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('Reset during a run stops it; the row still records what the placement does', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Intro');
    await selectTool(page, 'obj1');
    await clickWorld(page, 60, 540);
    await page.waitForTimeout(300);
    await page.keyboard.press('r');
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'idle');
    const [r] = await rows(page);
    assert.deepEqual([r.RunEnd, r.SuccessPlace, r.SuccessTrial], ['reset', true, false],
      'solved by the simulation, but the player stopped it before seeing it');
  } finally {
    await env.close();
  }
});
