// What a newcomer trips over, each checked where it used to go wrong: a refusal's tip hides as
// soon as the pointer is somewhere valid or a run starts; free play keeps its placements over a
// reload (and says so truthfully when something breaks); participants see no developer status
// line; the experiment's error page has no stray attempt counter.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, selectTool, hover, clickWorld, rows, waitRowDone, waitReady } from './helpers.mjs';

const tipShown = (page) => page.evaluate(() => !document.getElementById('tip').hidden);

test('a refusal tip goes as soon as the pointer is on a valid place, and when a run starts', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Chaining&speed=50');
    await selectTool(page, 'obj1');
    // Chaining: Pillar1 fills 0..100 x 0..290, so (50, 150) overlaps it.
    await clickWorld(page, 50, 150);
    assert.match(await page.textContent('#tip'), /overlap an object/);
    assert.equal(await hover(page, 55, 160), 'invalid');
    assert.ok(await tipShown(page), 'still about an invalid place: the tip stays');
    assert.equal(await hover(page, 50, 500), 'valid');
    assert.ok(!(await tipShown(page)), 'gone at once on a valid place (it used to stay 2.2 s)');
    // Refused again, then a valid click right away: the run starts without the tip.
    await clickWorld(page, 50, 150);
    assert.ok(await tipShown(page));
    await page.evaluate(() => window.vtools.player.place(50, 500));
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    assert.ok(!(await tipShown(page)), 'a run starts without the last refusal\'s tip');
  } finally {
    await env.close();
  }
});

test('free play keeps its placements over a reload, completes a cut-off run, and Clear forgets them', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Basic&speed=50&scale=1');
    await selectTool(page, 'obj2');
    await clickWorld(page, 82, 416); // a recorded solution
    await waitRowDone(page, 1);
    await page.click('#reset-btn').catch(() => {});
    await page.waitForFunction(() => document.getElementById('stage').dataset.phase === 'idle');
    // A second placement whose run the reload cuts off (speed 1: still running).
    await page.evaluate(() => { window.vtools.player.speed = 1; });
    await selectTool(page, 'obj1');
    await clickWorld(page, 85, 252); // a recorded miss
    assert.equal((await rows(page)).at(-1).RunEnd, 'pending');
    await page.reload();
    await waitReady(page);
    const after = await rows(page);
    assert.equal(after.length, 2, 'both placements are still there');
    assert.deepEqual(after.map((r) => [r.Trial, r.Tool, r.PosX, r.PosY]), [['Basic', 'obj2', 82, 416], ['Basic', 'obj1', 85, 252]]);
    assert.deepEqual(after.map((r) => [r.SuccessPlace, r.RunEnd]), [[true, 'solved'], [false, 'interrupted']]);
    assert.equal(await page.textContent('#data-count'), '2');
    // A placement after the reload gets a new trial order (a new visit), not the old one's.
    await selectTool(page, 'obj3');
    await page.evaluate(() => { window.vtools.player.speed = 50; });
    await clickWorld(page, 300, 500);
    await waitRowDone(page, 3);
    const third = (await rows(page)).at(-1);
    assert.ok(third.TrialOrder > after[1].TrialOrder, `trial order ${third.TrialOrder} after ${after[1].TrialOrder}`);
    page.once('dialog', (d) => d.accept());
    await page.click('#data-clear');
    assert.deepEqual(await rows(page), []);
    await page.reload();
    await waitReady(page);
    assert.deepEqual(await rows(page), [], 'cleared for good');
  } finally {
    await env.close();
  }
});

test('the error page says what is true of free play, and of the experiment', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await open(env, '?level=Basic');
    await page.evaluate(() => setTimeout(() => { throw new Error('boom for the test'); }));
    await page.waitForSelector('#page[data-page="error"]');
    const text = await page.textContent('#page');
    assert.match(text, /boom for the test/);
    assert.doesNotMatch(text, /continues where you were/, 'free play does not resume a level');
    assert.match(text, /kept in this browser/);
    assert.ok(await page.isHidden('#attempts-box'), 'no attempt counter on an error page');

    // The experiment resumes, and says so; its error page has no "Attempts: 0" either.
    await page.goto(`${env.base}?experiment=1&participant=err-1`);
    await waitReady(page);
    await page.evaluate(() => setTimeout(() => { throw new Error('boom in the experiment'); }));
    await page.waitForSelector('#page[data-page="error"]');
    assert.match(await page.textContent('#page'), /continues where you were/);
    assert.ok(await page.isHidden('#attempts-box'));
  } finally {
    await env.close();
  }
});

test('participants see no developer status line; free play and debug=1 do', async () => {
  const env = await launch();
  try {
    const { page } = env;
    const visible = () => page.evaluate(() => {
      const s = document.getElementById('status');
      return getComputedStyle(s).visibility !== 'hidden' && s.getBoundingClientRect().height > 0;
    });
    await open(env, '?experiment=1&participant=status-1');
    assert.match(await page.textContent('#status'), /Ready/, 'the seam is still there for tests');
    assert.ok(!(await visible()), 'a participant does not see "Ready (… ms)"');
    await open(env, '?experiment=1&participant=status-1&debug=1');
    assert.ok(await visible());
    await open(env, '?level=Basic');
    assert.ok(await visible());
  } finally {
    await env.close();
  }
});
