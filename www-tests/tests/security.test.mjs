// What a file or URL may do (issue 12, item 5), in Chromium:
//  - a level from `levelUrl` is data only: markup in its goal text, object and tool names (and
//    in a broken file's field names) is shown as text in play and watch mode, logged as text,
//    and never becomes an element or runs;
//  - the pages' Content-Security-Policy (web/index.html) is in force (inline script and eval
//    refused) and still lets the wasm and the model's worker run: no violation in play,
//    experiment and watch modes;
//  - `resultsUrl`, `redirectUrl` and `declineRedirectUrl` only https: or same-origin: anything
//    else stops the page with a message naming the key, and nothing is sent there;
//  - the README's section for study operators says what is stored where and for how long.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { launch, open, waitReady, selectTool, clickWorld, findValidSpot, waitRowDone, rows, REPO, WEB } from './helpers.mjs';
import { openWatch, configure } from './watch-helpers.mjs';

const PWN = (n) => `<img src="x:${n}" onerror="window.__pwned=(window.__pwned||[]).concat(${n})">`;
const GOAL_TEXT = `Get the <b>ball</b> in ${PWN(1)}<script>window.__pwned=[0]</script>`;
const BALL = `Ball${PWN(2)}`;
const TOOLS = [`<i>hook</i>${PWN(3)}`, 'wedge" onclick="x', '</button><svg onload="window.__pwned=[4]">'];

/** Basic, with markup in the goal text, the ball's name and the tools' names. */
async function markupLevel() {
  const d = JSON.parse(await readFile(path.join(REPO, 'levels/original/Basic.json'), 'utf8'));
  d.sucText = GOAL_TEXT;
  d.world.objects[BALL] = d.world.objects.Ball;
  delete d.world.objects.Ball;
  d.world.gcond.obj = BALL;
  const tools = {};
  Object.values(d.tools).forEach((v, i) => (tools[TOOLS[i]] = v));
  d.tools = tools;
  d.toolNames = TOOLS;
  return JSON.stringify(d);
}

/** Records CSP violations (DOM events from the start of every document, and console lines). */
async function watchCsp(page) {
  const console_ = [];
  page.on('console', (m) => {
    if (/Content[- ]Security[- ]Policy/i.test(m.text())) console_.push(m.text());
  });
  await page.addInitScript(() => {
    window.__csp = [];
    document.addEventListener('securitypolicyviolation', (e) => window.__csp.push(`${e.violatedDirective} ${e.blockedURI}`));
  });
  return async () => [...console_, ...(await page.evaluate(() => window.__csp))];
}

/** No element, attribute or script of the level's text made it into the document. */
async function assertNoInjection(page) {
  const found = await page.evaluate(() => ({
    pwned: window.__pwned ?? null,
    imgs: [...document.querySelectorAll('img')].map((e) => e.outerHTML),
    svgs: document.querySelectorAll('svg').length,
    scripts: [...document.scripts].map((s) => s.src || s.textContent.slice(0, 40)).filter((s) => !/\/main\.js$/.test(s)),
    bold: document.querySelectorAll('#goal-text *, #model-goal-text *, #tools b, #tools i, #model-tools i').length,
    onattrs: [...document.querySelectorAll('*')].filter((e) => [...e.attributes].some((a) => /^on/i.test(a.name))).length,
  }));
  assert.deepEqual(found, { pwned: null, imgs: [], svgs: 0, scripts: [], bold: 0, onattrs: 0 });
}

test('a level whose texts hold markup is shown and logged as text (play and watch)', async (t) => {
  const env = await launch();
  const { page } = env;
  try {
    const json = await markupLevel();
    await page.route('**/mine/Markup.json', (r) => r.fulfill({ contentType: 'application/json', body: json }));
    const violations = await watchCsp(page);

    await open(env, '?levelUrl=mine/Markup.json');
    assert.equal(await page.textContent('#goal-text'), GOAL_TEXT, 'the goal text, character for character');
    const tools = await page.$$eval('#tools button.tool', (bs) => bs.map((b) => b.dataset.tool));
    assert.deepEqual(tools, TOOLS, 'the tool names, as data');
    await assertNoInjection(page);
    // A placement with a markup-named tool: the row keeps the name as it is.
    // (Selected by position: the name is no CSS selector.)
    await page.locator('#tools button.tool').nth(1).click();
    await page.waitForSelector('#tools button.tool:nth-child(2)[aria-pressed="true"]');
    const spot = await findValidSpot(page);
    await clickWorld(page, spot.x, spot.y);
    await waitRowDone(page, 1);
    assert.equal((await rows(page))[0].Tool, TOOLS[1]);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('[data-download="csv"]')]);
    const csv = await readFile(await dl.path(), 'utf8');
    assert.ok(csv.includes('"wedge"" onclick=""x"'), 'the CSV quotes the name');
    await page.keyboard.press('1'); // selects the first tool by key: its name is only data
    await assertNoInjection(page);

    // Watch mode: the model's side shows the same texts as text, the worker runs the level.
    await openWatch(env, 'watch=1&levelUrl=mine/Markup.json&speed=50');
    assert.equal(await page.textContent('#model-goal-text'), GOAL_TEXT);
    await configure(page, { seed: 1 });
    await page.click('#watch-start');
    await page.waitForFunction(() => Number(document.getElementById('watch-attempts').dataset.count) >= 1, null,
      { timeout: 120000, polling: 200 });
    assert.deepEqual(await page.$$eval('#model-tools button.tool', (bs) => bs.map((b) => b.dataset.tool)), TOOLS,
      "the model's palette keeps the names as data");
    await assertNoInjection(page);
    const v = await violations();
    console.log(`markup level: goal text and ${TOOLS.length} tool names shown as text in play and watch mode; ` +
      `0 elements injected; CSP violations: ${v.length}`);
    assert.deepEqual(v, []);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a broken level with markup in its field names fails with the message as text', async () => {
  const env = await launch();
  const { page } = env;
  try {
    const d = JSON.parse(await markupLevel());
    d.world.objects[BALL].type = `<b>${PWN(5)}</b>`;
    await page.route('**/mine/Broken.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(d) }));
    await page.goto(`${env.base}?levelUrl=mine/Broken.json`);
    assert.equal(await waitReady(page, { ready: false }), 'error');
    const msg = await page.textContent('#error-message');
    assert.ok(msg.includes('Broken.json'), msg);
    assert.ok(msg.includes('<b>') || msg.includes(BALL), `the message quotes the markup as text: ${msg}`);
    assert.equal(await page.$$eval('#error-message *', (es) => es.length), 0);
    await assertNoInjection(page);
  } finally {
    await env.close();
  }
});

test('the Content-Security-Policy is in force and lets the wasm and the worker run', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    const html = await readFile(path.join(WEB, 'index.html'), 'utf8');
    const meta = html.match(/<meta http-equiv="Content-Security-Policy" content="([^"]+)">/);
    assert.ok(meta, 'index.html has a CSP meta tag');
    const csp = meta[1];
    for (const d of ["script-src 'self' 'wasm-unsafe-eval'", "worker-src 'self'", "object-src 'none'", "base-uri 'self'"]) {
      assert.ok(csp.includes(d), `${d} in ${csp}`);
    }
    assert.ok(!/unsafe-eval'|unsafe-inline'[^;]*;/.test(csp.replace("'wasm-unsafe-eval'", '').replace(/style-src[^;]*;/, '')),
      'no unsafe-inline or unsafe-eval for scripts');
    const violations = await watchCsp(page);
    // Play mode: the wasm compiled and a run works.
    await open(env, '?level=Basic');
    await selectTool(page, 'obj1');
    const spot = await findValidSpot(page);
    await clickWorld(page, spot.x, spot.y);
    await waitRowDone(page, 1);
    // The policy is in force: an injected inline script and eval are refused (and reported).
    // (Eval is probed with a string timer: code evaluated by the test itself is exempt.)
    const probe = await page.evaluate(() => new Promise((resolve) => {
      const s = document.createElement('script');
      s.textContent = 'window.__inline = 1';
      document.body.append(s);
      const d = document.createElement('div');
      d.setAttribute('onclick', 'window.__handler = 1');
      document.body.append(d);
      d.click();
      d.remove();
      setTimeout('window.__timer = 1', 0);
      setTimeout(() => resolve({ inline: window.__inline ?? null, handler: window.__handler ?? null, timer: window.__timer ?? null }), 200);
    }));
    assert.deepEqual(probe, { inline: null, handler: null, timer: null });
    await page.waitForFunction(() => window.__csp.length >= 3);
    const refused = await violations();
    assert.ok(refused.some((v) => v.startsWith('script-src')), refused.join('\n'));
    console.log(`CSP: the probe's inline script and eval refused (${refused.length} reports); now the three modes`);

    // Experiment mode (with a same-origin resultsUrl), then watch mode with the worker.
    const fresh = await watchCsp(page);
    await page.route('**/csp-config.json', (r) => r.fulfill({ contentType: 'application/json',
      body: JSON.stringify({ levels: ['Basic'], intro: null, timeLimitS: 1, speed: 20, resultsUrl: `${base}results` }) }));
    await page.route('**/results', (r) => r.fulfill({ status: 200, body: 'ok' }));
    await page.goto(`${base}?experiment=1&config=csp-config.json&participant=csp-p1`);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    await selectTool(page, 'obj2');
    const s2 = await findValidSpot(page);
    await clickWorld(page, s2.x, s2.y);
    await waitRowDone(page, 1);
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');
    await page.waitForSelector('#page .card[data-saved="yes"]');
    await openWatch(env, 'watch=split&level=Basic&speed=50');
    await configure(page, { seed: 2 });
    await page.click('#watch-start');
    await page.waitForFunction(() => Number(document.getElementById('watch-attempts').dataset.count) >= 1, null,
      { timeout: 120000, polling: 200 });
    const v = await fresh();
    console.log(`CSP: play, experiment and watch (worker) modes ran with ${v.length} violations`);
    assert.deepEqual(v, []);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('resultsUrl, redirectUrl and declineRedirectUrl: only https: or this origin', async () => {
  const env = await launch();
  const { page, base } = env;
  const origin = new URL(base).origin;
  const other = [];
  try {
    await page.route((u) => !u.href.startsWith(origin), (r) => {
      other.push(r.request().url());
      return r.abort();
    });
    const cases = [
      [{ resultsUrl: 'http://collector.example/results' }, 'resultsUrl'],
      [{ resultsUrl: 'http://127.0.0.1:1/results' }, 'resultsUrl'],
      [{ redirectUrl: 'javascript:alert(document.domain)' }, 'redirectUrl'],
      [{ redirectUrl: 'data:text/html,<script>alert(1)</script>' }, 'redirectUrl'],
      [{ declineRedirectUrl: 'http://app.prolific.example/decline' }, 'declineRedirectUrl'],
      [{ resultsUrl: '//collector.example/results' }, 'resultsUrl'],
      [{ resultsUrl: 'ftp://collector.example/results' }, 'resultsUrl'],
    ];
    let n = 0;
    for (const [cfg, key] of cases) {
      const name = `url-${n++}`;
      await page.route(`**/${name}.json`, (r) => r.fulfill({ contentType: 'application/json',
        body: JSON.stringify({ levels: ['Basic'], intro: null, ...cfg }) }));
      await page.goto(`${base}?experiment=1&config=${name}.json&participant=url-p`);
      assert.equal(await waitReady(page, { ready: false }), 'error', JSON.stringify(cfg));
      const msg = await page.textContent('#error-message');
      assert.ok(msg.includes(`'${key}'`) && /https: URL or on this page's own server/.test(msg), msg);
      assert.equal(await page.isVisible('#consent-yes'), false, 'the study does not start');
      console.log(`refused ${key} ${Object.values(cfg)[0]}: ${msg}`);
    }
    // Allowed: https anywhere, and this origin (relative or absolute).
    const ok = [
      { resultsUrl: 'results', redirectUrl: 'https://app.prolific.com/submissions/complete?cc=X' },
      { resultsUrl: `${base}api/results`, redirectUrl: `${base}done.html`, declineRedirectUrl: 'https://example.org/' },
      { resultsUrl: 'https://collector.example/results' },
    ];
    for (const cfg of ok) {
      const name = `url-${n++}`;
      await page.route(`**/${name}.json`, (r) => r.fulfill({ contentType: 'application/json',
        body: JSON.stringify({ levels: ['Basic'], intro: null, ...cfg }) }));
      await page.goto(`${base}?experiment=1&config=${name}.json&participant=url-ok`);
      assert.equal(await waitReady(page, { ready: false }), 'ready', JSON.stringify(cfg));
      await page.waitForSelector('#consent-yes');
    }
    assert.deepEqual(other, [], 'no request left this origin');
  } finally {
    await env.close();
  }
});

test("the README's section for study operators says what is stored where and for how long", async () => {
  const readme = await readFile(path.join(REPO, 'README.md'), 'utf8');
  const ops = readme.slice(readme.indexOf('#### For study operators'));
  assert.ok(ops.length > 0 && readme.includes('#### For study operators'));
  for (const re of [/localStorage/, /IndexedDB/, /until/, /Content-Security-Policy/, /https:/, /What is stored/, /Retention/]) {
    assert.match(ops.slice(0, 12000), re);
  }
});
