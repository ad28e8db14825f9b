// Inside JATOS (window.jatos present) the results go through jatos.appendResultData, the
// study's URL parameters come from jatos.urlQueryParameters, and the study ends only after
// the data were appended.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, selectTool, clickWorld, findValidSpot, waitRowDone, waitReady } from './helpers.mjs';

test('results are appended to the JATOS result before the study ends', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    await page.addInitScript(() => {
      // A stand-in for jatos.js (3.x API): records calls; appending takes a moment.
      window.__jatosCalls = [];
      window.jatos = {
        urlQueryParameters: { PROLIFIC_PID: 'jatos-worker-7', STUDY_ID: 'jst', SESSION_ID: 'jse' },
        appendResultData(data) {
          window.__jatosCalls.push(['append', JSON.parse(data)]);
          return new Promise((r) => setTimeout(r, 300));
        },
        endStudy(ok) {
          window.__jatosCalls.push(['end', ok]);
        },
      };
    });
    await page.route('**/jatos-config.json', (r) => r.fulfill({
      contentType: 'application/json',
      body: JSON.stringify({ levels: ['Basic'], intro: null, timeLimitS: 1, completionCode: 'JC-1', resultsUrl: `${base}never` }),
    }));
    let posted = false;
    await page.route('**/never', (r) => {
      posted = true;
      return r.fulfill({ status: 200 });
    });
    await page.goto(`${base}?experiment=1&config=jatos-config.json`);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    await selectTool(page, 'obj1');
    const spot = await findValidSpot(page);
    await clickWorld(page, spot.x, spot.y);
    await page.click('#reset-btn');
    await waitRowDone(page, 1);
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');
    await page.waitForSelector('.card[data-saved="yes"]');
    const calls = await page.evaluate(() => window.__jatosCalls);
    assert.deepEqual(calls.map((c) => c[0]), ['append', 'end'], 'append first, then end the study');
    const doc = calls[0][1];
    assert.equal(doc.participant, 'jatos-worker-7');
    assert.equal(doc.rows.length, 1);
    assert.deepEqual([doc.rows[0].StudyID, doc.rows[0].SessionID, doc.rows[0].Trial], ['jst', 'jse', 'Basic']);
    assert.equal(posted, false, 'JATOS replaces the results URL');
    assert.match(await page.textContent('#completion'), /JC-1/);
  } finally {
    await env.close();
  }
});
