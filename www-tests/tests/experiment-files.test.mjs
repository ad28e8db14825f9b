// Level files in the experiment's `levels` list (issue 13, item 4): `{"url": "study/MyBasic.json"}`
// beside built-in ids. The file is fetched and parsed by the crate before the study starts, its
// placements are logged under the file's name without .json, a reload mid-run resumes on the
// text the session started with (the interrupted run completed on it), and the document carries
// the file. A bad entry (missing file, invalid level, other origin, a bare file name, a name that
// is a built-in id, an unknown key) stops the page with a message naming the entry and the reason,
// before any consent page or session.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { launch, selectTool, clickWorld, findValidSpot, waitRowDone, waitReady, rows, REPO } from './helpers.mjs';

const BASIC = path.join(REPO, 'levels/original/Basic.json');

/** Basic under another name: the same level, with its own goal text (to tell the versions apart). */
async function basicCopy(sucText) {
  const d = JSON.parse(await readFile(BASIC, 'utf8'));
  d.sucText = sucText;
  return JSON.stringify(d);
}

/** The outcome of a placement on the built-in Basic, by the page's own wasm module. */
async function basicOutcome(page, tool, x, y) {
  return page.evaluate(([tool, x, y]) => {
    const g = new window.vtools.player.wasm.Game('Basic');
    try {
      return g.place(tool, x, y).valid && g.finish().status === 'solved';
    } finally {
      g.free();
    }
  }, [tool, x, y]);
}

test('a level file in the levels list is played, logged under its name and resumed after a reload', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    const v1 = await basicCopy('Get the red ball into the green goal (study copy)');
    let served = v1;
    const fetched = [];
    await page.route('**/study/MyBasic.json', (r) => {
      fetched.push(r.request().url());
      return r.fulfill({ contentType: 'application/json', body: served });
    });
    await page.route('**/files-config.json', (r) => r.fulfill({
      contentType: 'application/json',
      body: JSON.stringify({ levels: ['Gap', { url: 'study/MyBasic.json' }, 'Catapult'], shuffle: false, intro: null,
        timeLimitS: 1 }),
    }));
    await page.goto(`${base}?experiment=1&config=files-config.json&participant=files-p1`);
    await waitReady(page);
    assert.equal(fetched.length, 1, 'the file is fetched before the study starts');
    await page.click('#consent-yes');
    await page.click('#instructions-start');

    // Level 1, built in: Next after the time limit.
    await page.waitForSelector('#progress[data-order="1"]');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Gap');
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');

    // Level 2, the file: place, and reload while the tool is still falling.
    await page.waitForSelector('#progress[data-order="2"]');
    assert.equal(await page.textContent('#progress'), 'Level 2 of 3');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'MyBasic');
    assert.equal(await page.textContent('#goal-text'), 'Get the red ball into the green goal (study copy)');
    await selectTool(page, 'obj1');
    const s1 = await findValidSpot(page);
    await clickWorld(page, s1.x, s1.y);
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    const before = await rows(page);
    assert.deepEqual(before.map((r) => [r.Trial, r.TrialOrder, r.AttemptNum, r.RunEnd]), [['MyBasic', 2, 0, 'pending']]);
    // The file changes on the server meanwhile: the session keeps the text it started with.
    served = await basicCopy('CHANGED');
    await page.reload();
    await waitReady(page);

    assert.equal(await page.getAttribute('#progress', 'data-order'), '2', 'same level');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'MyBasic');
    assert.equal(await page.textContent('#goal-text'), 'Get the red ball into the green goal (study copy)',
      'the level as the session started it');
    assert.equal(await page.textContent('#attempt-count'), '1', 'the attempt counter continues');
    const after = await rows(page);
    assert.equal(after.length, 1, 'no row lost, none duplicated');
    assert.deepEqual([after[0].Trial, after[0].Tool, after[0].PosX, after[0].PosY, after[0].Time],
      [before[0].Trial, before[0].Tool, before[0].PosX, before[0].PosY, before[0].Time]);
    assert.equal(after[0].RunEnd, 'interrupted');
    assert.equal(after[0].SuccessPlace, await basicOutcome(page, 'obj1', s1.x, s1.y),
      'the interrupted run completed on the file level (a copy of Basic: the same outcome)');
    assert.ok((await page.evaluate(() => window.vtools.events())).some((e) => e.Event === 'resume'));

    // Play on after the reload: a placement to its end, logged under the file's name.
    await selectTool(page, 'obj2');
    const s2 = await findValidSpot(page);
    await clickWorld(page, s2.x, s2.y);
    await waitRowDone(page, 2);
    const more = await rows(page);
    assert.deepEqual([more[1].Trial, more[1].TrialOrder, more[1].AttemptNum], ['MyBasic', 2, 1]);
    assert.equal(more[1].SuccessPlace, await basicOutcome(page, 'obj2', s2.x, s2.y));
    assert.ok(more[1].Time > more[0].Time, 'the level clock continues across the reload');
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');

    // Level 3, built in again, then the end.
    await page.waitForSelector('#progress[data-order="3"]');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Catapult');
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');
    await page.waitForSelector('#page[data-page="finish"] .card[data-saved="yes"]');
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="json"]')]);
    const doc = JSON.parse(await readFile(await dl.path(), 'utf8'));
    assert.deepEqual(doc.sequence, ['Gap', 'MyBasic', 'Catapult']);
    assert.deepEqual(doc.config.levels, ['Gap', { url: 'study/MyBasic.json' }, 'Catapult'], 'the settings as given');
    assert.deepEqual(Object.keys(doc.levelFiles), ['MyBasic']);
    assert.equal(doc.levelFiles.MyBasic.url, `${base}study/MyBasic.json`);
    assert.equal(doc.levelFiles.MyBasic.file, 'MyBasic.json');
    assert.equal(doc.levelFiles.MyBasic.json, v1, 'the document carries the level the participant played');
    assert.deepEqual(doc.rows.map((r) => [r.Trial, r.TrialOrder, r.AttemptNum]), [['MyBasic', 2, 0], ['MyBasic', 2, 1]]);
    const starts = doc.events.filter((e) => e.Event === 'level_start').map((e) => [e.Trial, e.Detail]);
    assert.deepEqual(starts, [['Gap', ''], ['MyBasic', `${base}study/MyBasic.json`], ['Catapult', '']]);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a bad level file entry stops the page with a message naming the entry and the reason', async (t) => {
  const env = await launch();
  const { page, base } = env;
  try {
    const broken = JSON.parse(await readFile(BASIC, 'utf8'));
    broken.world.objects.Ball.radius = 0;
    const files = {
      'study/Broken.json': JSON.stringify(broken),
      'study/Basic.json': await readFile(BASIC, 'utf8'),
      'study/Good.json': await basicCopy('fine'),
      'other/Good.json': await basicCopy('fine too'),
    };
    const requests = [];
    page.on('request', (r) => requests.push(r.url()));
    await page.route('**/study/**', (r) => {
      const body = files[new URL(r.request().url()).pathname.slice(1)];
      return body ? r.fulfill({ contentType: 'application/json', body }) : r.fulfill({ status: 404, body: 'not found' });
    });
    await page.route('**/other/**', (r) => r.fulfill({ contentType: 'application/json', body: files['other/Good.json'] }));
    const cases = [
      [{ url: 'study/Missing.json' }, "'levels[1]': could not load the level file study/Missing.json: 404"],
      [{ url: 'study/Broken.json' }, "'levels[1]': the level file study/Broken.json is not a valid level: " +
        'Broken.json: world.objects.Ball.radius: radius must be positive'],
      [{ url: 'https://levels.example.org/Mine.json' }, "'levels[1]'.url must be on this page's own server"],
      ['study/Good.json', `'levels[1]': 'study/Good.json' is not a level id; a level file is written {"url": "study/Good.json"}`],
      [{ url: 'study/Basic.json' }, "'levels[1]': the level file study/Basic.json would be logged as 'Basic', the id of a built-in level"],
      [{ url: 'study/Good.json', id: 'Mine' }, "'levels[1]': unknown key 'id' in a level file entry"],
      [{ file: 'study/Good.json' }, "'levels[1]': a level file entry needs \"url\""],
      [{ url: 'study/' }, "'levels[1]'.url must name a file"],
      [42, "'levels[1]' must be a level id or a level file"],
    ];
    for (const [i, [entry, want]] of cases.entries()) {
      const name = `bad-config-${i}.json`;
      await page.route(`**/${name}`, (r) => r.fulfill({
        contentType: 'application/json', body: JSON.stringify({ levels: ['Gap', entry], intro: null }),
      }));
      requests.length = 0;
      await page.goto(`${base}?experiment=1&config=${name}&participant=bad-p${i}`);
      assert.equal(await waitReady(page, { ready: false }), 'error', `case ${i}: the page stops`);
      const msg = await page.textContent('#error-message');
      t.diagnostic(msg);
      assert.ok(msg.startsWith(`${name}: `), `case ${i}: the message names the settings file: ${msg}`);
      assert.ok(msg.includes(want), `case ${i}: expected …${want}…, got: ${msg}`);
      assert.equal(await page.getAttribute('#page', 'data-page'), 'error');
      assert.equal(await page.isHidden('#game'), true, 'no level is shown');
      const stored = await page.evaluate(() => Object.keys(localStorage).filter((k) => k.startsWith('vtools:session:')));
      assert.deepEqual(stored, [], `case ${i}: no session was started`);
      assert.ok(!requests.some((u) => u.includes('example.org')), 'nothing is fetched from another origin');
    }
    // Two files that would be logged under the same id.
    await page.route('**/dup-config.json', (r) => r.fulfill({
      contentType: 'application/json',
      body: JSON.stringify({ levels: [{ url: 'study/Good.json' }, 'Gap', { url: 'other/Good.json' }], intro: null }),
    }));
    await page.goto(`${base}?experiment=1&config=dup-config.json&participant=bad-dup`);
    assert.equal(await waitReady(page, { ready: false }), 'error');
    const msg = await page.textContent('#error-message');
    assert.ok(msg.includes("'levels[2]': the level files study/Good.json and other/Good.json would both be logged as 'Good'"), msg);
    // The same file twice is one level, played twice.
    await page.route('**/twice-config.json', (r) => r.fulfill({
      contentType: 'application/json',
      body: JSON.stringify({ levels: [{ url: 'study/Good.json' }, { url: 'study/Good.json' }], shuffle: false, intro: null }),
    }));
    await page.goto(`${base}?experiment=1&config=twice-config.json&participant=twice`);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    await page.waitForSelector('#progress[data-order="1"]');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Good');
    assert.equal(await page.textContent('#progress'), 'Level 1 of 2');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});
