// A whole experiment with the time limit shortened by configuration: consent, instructions
// and the Intro level, then the paper's protocol for a Prolific participant. Every level gets
// logged rows in the published schema, in the seeded order; the data are POSTed with retry,
// downloadable as CSV that `vtools replay` reads, and the redirect waits for the save.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import { launch, selectTool, clickWorld, findValidSpot, waitRowDone, waitReady, rows, nativeReplay, artifact } from './helpers.mjs';
import { protocolSequence } from '../../web/prng.js';

const COLUMNS = 'ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace';

test('a full experiment run logs every level in order and saves before redirecting', async (t) => {
  const env = await launch();
  const { page, base } = env;
  const pid = 'PID-e2e-0001';
  const expected = protocolSequence(pid);
  const posts = [];
  let releaseSave;
  const csvTaken = new Promise((r) => (releaseSave = r));
  let savedAt = null;
  try {
    await page.route('**/e2e-config.json', (r) => r.fulfill({
      contentType: 'application/json',
      body: JSON.stringify({
        levels: 'protocol', timeLimitS: 1, speed: 60, autoResetMs: 50, completionCode: 'VT-E2E-42',
        redirectUrl: `${base}done.html?cc=VT-E2E-42`, resultsUrl: `${base}results`,
      }),
    }));
    // The results endpoint fails twice, then waits until the test has downloaded the CSV.
    await page.route('**/results', async (r) => {
      posts.push(JSON.parse(r.request().postData()));
      if (posts.length <= 2) return r.fulfill({ status: 503, body: 'busy' });
      await csvTaken;
      savedAt = Date.now();
      return r.fulfill({ status: 200, body: 'ok' });
    });
    await page.route('**/done.html*', (r) => r.fulfill({ contentType: 'text/html', body: '<p>done</p>' }));

    await page.goto(`${base}?experiment=1&config=e2e-config.json&PROLIFIC_PID=${pid}&STUDY_ID=S-77&SESSION_ID=sess-9`);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    assert.equal(await page.textContent('#progress'), 'Practice level');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Intro');
    assert.ok(await page.isDisabled('#next-btn'), 'Next is locked at first');
    await selectTool(page, 'obj2');
    await clickWorld(page, 60, 540);
    await waitRowDone(page, 1);
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'solved');
    await page.click('#next-btn');
    await page.click('#ready-start');

    for (let order = 1; order <= expected.length; order++) {
      await page.waitForSelector(`#progress[data-order="${order}"]`);
      assert.equal(await page.getAttribute('#scene', 'data-level'), expected[order - 1], `level ${order}`);
      assert.equal(await page.textContent('#progress'), `Level ${order} of 15`);
      await selectTool(page, ['obj1', 'obj2', 'obj3'][order % 3]);
      const spot = await findValidSpot(page);
      const n = (await rows(page)).length;
      await clickWorld(page, spot.x, spot.y);
      await waitRowDone(page, n + 1);
      await page.waitForSelector('#next-btn[data-unlocked="true"]');
      await page.click('#next-btn');
    }

    await page.waitForSelector('#page[data-page="finish"]');
    assert.ok(posts.length >= 1, 'the page posts the results');
    // The save is not confirmed yet: no completion code, no redirect.
    assert.equal(await page.isHidden('#completion'), true);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="csv"]')]);
    const csvFile = await dl.path();
    const csv = await readFile(csvFile, 'utf8');
    await artifact('experiment_placements.csv', csv);
    assert.match(page.url(), /experiment=1/, 'still on the page while the save is pending');
    releaseSave();
    await page.waitForURL(/done\.html\?cc=VT-E2E-42/, { timeout: 15000 });
    assert.ok(savedAt && Date.now() >= savedAt, 'redirected after the save succeeded');
    assert.equal(posts.length, 3, 'two failures, then the retry that succeeded');

    // The data: POSTed document and CSV agree, one or more rows per level, in order.
    const doc = posts.at(-1);
    assert.equal(doc.participant, pid);
    assert.deepEqual(doc.sequence, expected);
    const lines = csv.trim().split('\n');
    assert.ok(lines[0].startsWith(COLUMNS + ','), `header: ${lines[0]}`);
    assert.equal(lines.length - 1, doc.rows.length);
    const trials = [...new Set(doc.rows.map((r) => `${r.TrialOrder}:${r.Trial}`))];
    assert.deepEqual(trials, ['0:Intro', ...expected.map((id, i) => `${i + 1}:${id}`)]);
    for (const r of doc.rows) {
      assert.equal(r.ID, pid);
      assert.equal(r.StudyID, 'S-77');
      assert.equal(r.SessionID, 'sess-9');
      assert.ok(['obj1', 'obj2', 'obj3'].includes(r.Tool));
      assert.ok(Number.isFinite(r.PosX) && Number.isFinite(r.PosY) && r.PosX > 0 && r.PosY > 0);
      assert.ok(Number.isInteger(r.Time) && r.Time >= 0);
      assert.equal(typeof r.SuccessPlace, 'boolean');
      assert.ok(['solved', 'failed'].includes(r.RunEnd), r.RunEnd);
      // SuccessTrial: the level was eventually solved, on every row of it.
      const same = doc.rows.filter((q) => q.TrialOrder === r.TrialOrder);
      assert.equal(r.SuccessTrial, same.some((q) => q.RunEnd === 'solved'));
    }
    assert.equal(doc.rows[0].SuccessPlace, true, 'the Intro solution');
    const events = doc.events.map((e) => e.Event);
    for (const e of ['session_start', 'consent', 'level_start', 'tool_select', 'next']) assert.ok(events.includes(e), e);
    assert.equal(doc.events.filter((e) => e.Event === 'level_start').length, 16);

    // `vtools replay` reads the page's CSV (columns by name, extra ones ignored) and, with
    // the same physics, agrees with every logged outcome.
    const rep = nativeReplay(csvFile);
    t.diagnostic(`vtools replay on the page's CSV: ${rep.agree}/${rep.total} agree`);
    assert.equal(rep.total, doc.rows.length);
    assert.equal(rep.agree, rep.total);
    assert.deepEqual(env.errors, []);
  } finally {
    releaseSave?.();
    await env.close();
  }
});
