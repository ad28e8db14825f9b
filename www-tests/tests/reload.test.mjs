// A reload in the middle of the experiment (even mid-run) loses no row and resumes at the same
// level: the interrupted placement's outcome is computed on resume, the level clock and the
// attempt counter continue, and the session ends with every row in the download.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import { launch, selectTool, clickWorld, findValidSpot, waitRowDone, waitReady, rows, nativeRun } from './helpers.mjs';

async function configRoute(page, cfg) {
  await page.route('**/reload-config.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(cfg) }));
}

test('reload mid-run resumes at the same level with every row', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    await configRoute(page, { levels: ['Basic', 'Gap', 'Catapult'], shuffle: false, intro: null, timeLimitS: 1 });
    const url = `${base}?experiment=1&config=reload-config.json&participant=reload-p1`;
    await page.goto(url);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');

    // Level 1: a placement stopped at once with Reset, then Next after the time limit.
    await page.waitForSelector('#progress[data-order="1"]');
    await selectTool(page, 'obj3');
    const s1 = await findValidSpot(page);
    await clickWorld(page, s1.x, s1.y);
    await page.click('#reset-btn');
    await waitRowDone(page, 1);
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');

    // Level 2: place, and reload while the tool is still falling.
    await page.waitForSelector('#progress[data-order="2"]');
    await selectTool(page, 'obj1');
    const s2 = await findValidSpot(page);
    await clickWorld(page, s2.x, s2.y);
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    const before = await rows(page);
    assert.equal(before.length, 2);
    assert.equal(before[1].RunEnd, 'pending', 'the row is saved at the placement, before the run ends');
    await page.reload();
    await waitReady(page);

    assert.equal(await page.getAttribute('#progress', 'data-order'), '2', 'same level');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Gap');
    assert.equal(await page.textContent('#attempt-count'), '1', 'the attempt counter continues');
    const after = await rows(page);
    assert.equal(after.length, 2, 'no row lost, none duplicated');
    assert.deepEqual(after.map((r) => [r.Trial, r.AttemptNum, r.Tool, r.PosX, r.PosY, r.Time]),
      before.map((r) => [r.Trial, r.AttemptNum, r.Tool, r.PosX, r.PosY, r.Time]));
    const native = await nativeRun('Gap', 'obj1', s2.x, s2.y);
    assert.equal(after[1].RunEnd, 'interrupted');
    assert.equal(after[1].SuccessPlace, native === 'solved', 'outcome of the interrupted run computed on resume');
    assert.equal(after[0].RunEnd, 'reset');
    assert.equal(after[0].SuccessPlace, (await nativeRun('Basic', 'obj3', s1.x, s1.y)) === 'solved');
    assert.ok((await page.evaluate(() => window.vtools.events())).some((e) => e.Event === 'resume'));

    // Play on: the level's clock did not restart, and the attempt number continues.
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await selectTool(page, 'obj2');
    const s3 = await findValidSpot(page);
    await clickWorld(page, s3.x, s3.y);
    const more = await rows(page);
    assert.equal(more.length, 3);
    assert.equal(more[2].AttemptNum, 1);
    assert.ok(more[2].Time > more[1].Time, 'Time counts from the level start, across the reload');
    await page.click('#reset-btn');
    await page.click('#next-btn');
    // Level 3: Finish pressed while the run is still going; the row gets its outcome.
    await page.waitForSelector('#progress[data-order="3"]');
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await selectTool(page, 'obj1');
    const s4 = await findValidSpot(page);
    await clickWorld(page, s4.x, s4.y);
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    assert.equal(await page.textContent('#next-btn'), 'Finish');
    await page.click('#next-btn');

    await page.waitForSelector('#page[data-page="finish"] .card[data-saved="yes"]');
    // Reloading the finish page shows it again, with the same data.
    await page.reload();
    await waitReady(page);
    await page.waitForSelector('#page[data-page="finish"] .card[data-saved="yes"]');
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="json"]')]);
    const doc = JSON.parse(await readFile(await dl.path(), 'utf8'));
    assert.equal(doc.rows.length, 4);
    assert.deepEqual(doc.rows.map((r) => [r.Trial, r.TrialOrder, r.AttemptNum]),
      [['Basic', 1, 0], ['Gap', 2, 0], ['Gap', 2, 1], ['Catapult', 3, 0]]);
    assert.ok(doc.rows.every((r) => r.ID === 'reload-p1' && r.RunEnd !== 'pending'));
    assert.equal(doc.rows[3].RunEnd, 'left');
    assert.equal(doc.rows[3].SuccessPlace, (await nativeRun('Catapult', 'obj1', s4.x, s4.y)) === 'solved');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a session without a participant id keeps its random id across reloads', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    await configRoute(page, { levels: ['Basic'], intro: null, timeLimitS: 1 });
    await page.goto(`${base}?experiment=1&config=reload-config.json`);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.waitForSelector('#page[data-page="instructions"]');
    const id = await page.evaluate(() => localStorage.getItem('vtools:anonymous-participant'));
    assert.match(id, /^anon-[0-9a-f]{16}$/);
    await page.reload();
    await waitReady(page);
    await page.waitForSelector('#page[data-page="instructions"]', { timeout: 5000 });
    assert.equal(await page.evaluate(() => localStorage.getItem('vtools:anonymous-participant')), id);
    const ev = await page.evaluate(() => window.vtools.events());
    assert.ok(ev.every((e) => e.ID === id));
  } finally {
    await env.close();
  }
});
