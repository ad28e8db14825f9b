// A short study served by `vtools serve` (the native binary, a fresh SQLite file): the page
// finds the server's results endpoint by itself (no resultsUrl), sends the session after each
// level (so a closed tab leaves the levels played on the server), and at the end; the page
// runs under the server's Content-Security-Policy; `vtools export` then writes a placements CSV
// that `vtools replay` agrees with on every outcome the page showed.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import { mkdtemp, rm, writeFile, readFile } from 'node:fs/promises';
import { createInterface } from 'node:readline';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { REPO, WEB, nativeVtools, selectTool, clickWorld, findValidSpot, waitRowDone, waitReady, rows, nativeReplay, artifact } from './helpers.mjs';

/** `vtools serve` on a free port; resolves once it prints its address. */
async function serve(dir, config) {
  const cfg = path.join(dir, 'study.json');
  await writeFile(cfg, JSON.stringify(config));
  const db = path.join(dir, 'study.sqlite');
  const proc = spawn(nativeVtools(), ['serve', '--dir', WEB, '--db', db, '--addr', '127.0.0.1:0', '--config', cfg],
    { cwd: REPO, stdio: ['ignore', 'pipe', 'pipe'] });
  const log = [];
  createInterface({ input: proc.stderr }).on('line', (l) => log.push(l));
  const base = await new Promise((resolve, reject) => {
    proc.once('exit', (code) => reject(new Error(`vtools serve exited (${code}): ${log.join('\n')}`)));
    createInterface({ input: proc.stdout }).once('line', (l) => resolve(l.replace(/^listening on /, '')));
  });
  return {
    base, db, log,
    async stop() {
      const done = new Promise((r) => proc.once('exit', r));
      proc.kill('SIGTERM');
      return done;
    },
  };
}

function vtools(args) {
  return execFileSync(nativeVtools(), args, { cwd: REPO, encoding: 'utf8' });
}

async function placeAndNext(page) {
  const n = (await rows(page)).length;
  const spot = await findValidSpot(page);
  await clickWorld(page, spot.x, spot.y);
  await waitRowDone(page, n + 1);
  await page.waitForSelector('#next-btn[data-unlocked="true"]');
  await page.click('#next-btn');
}

test('a study served by vtools serve lands in SQLite, level by level, and its export replays', async (t) => {
  const dir = await mkdtemp(path.join(os.tmpdir(), 'vtools-serve-'));
  const server = await serve(dir, {
    levels: ['Basic', 'Gap', 'Catapult'], shuffle: false, intro: 'Intro', timeLimitS: 1, speed: 60, autoResetMs: 50,
    completionCode: 'SRV-1',
  });
  const profile = await mkdtemp(path.join(os.tmpdir(), 'vtools-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true, viewport: { width: 1100, height: 820 },
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
  const errors = [];
  const violations = [];
  const watch = (page) => {
    page.on('pageerror', (e) => errors.push(e));
    page.on('console', (m) => {
      if (/Content[- ]Security[- ]Policy/i.test(m.text())) violations.push(m.text());
    });
  };
  const status = async () => (await fetch(`${server.base}api/status`)).json();
  try {
    const url = `${server.base}?experiment=1&PROLIFIC_PID=srv-p1&STUDY_ID=S-srv&SESSION_ID=sess-1`;
    let page = context.pages()[0] ?? (await context.newPage());
    watch(page);
    await page.goto(url);
    await waitReady(page);
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    await selectTool(page, 'obj2');
    await clickWorld(page, 60, 540); // solves the Intro level
    await waitRowDone(page, 1);
    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');
    await page.click('#ready-start');
    await page.waitForSelector('#progress[data-order="1"]');
    await selectTool(page, 'obj1');
    await placeAndNext(page);
    await page.waitForSelector('#progress[data-order="2"]');

    // Mid-study, before any end: the two levels played are on the server.
    let st;
    for (let i = 0; i < 100; i++) {
      st = await status();
      if (st.placements === 2) break;
      await new Promise((r) => setTimeout(r, 100));
    }
    assert.deepEqual([st.sessions, st.partial, st.completed, st.placements], [1, 1, 0, 2], JSON.stringify(st));
    assert.match(vtools(['export', '--db', server.db, '--summary']), /participants 1, sessions 1, completed 0, partial 1, placements 2,/);

    // The participant closes the tab, comes back, and finishes.
    await page.close();
    page = await context.newPage();
    watch(page);
    await page.goto(url);
    await waitReady(page);
    assert.equal(await page.getAttribute('#progress', 'data-order'), '2', 'resumed at the level it left');
    await selectTool(page, 'obj2');
    await placeAndNext(page);
    await page.waitForSelector('#progress[data-order="3"]');
    await selectTool(page, 'obj3');
    await placeAndNext(page);
    await page.waitForSelector('#page[data-page="finish"] .card[data-saved="yes"]', { timeout: 20000 });
    assert.equal(await page.textContent('#save-status'), 'Your data has been saved.');
    assert.match(await page.textContent('#completion'), /SRV-1/);
    const shown = await rows(page);
    const events = await page.evaluate(() => window.vtools.events());
    assert.equal(shown.length, 4);
    assert.ok(events.some((e) => e.Event === 'saved' && e.Detail === 'server'), 'saved by the server');

    // Export: one session, complete; its placements are the ones the page showed, digit for digit.
    const out = path.join(dir, 'export');
    vtools(['export', '--db', server.db, '--out', out]);
    // The stored document is the one the page sent: all but its last event ('saved', logged
    // once the server had accepted it).
    assert.equal(events.at(-1).Event, 'saved');
    assert.equal(vtools(['export', '--db', server.db, '--summary']).trim(),
      `participants 1, sessions 1, completed 1, partial 0, placements 4, events ${events.length - 1}`);
    const csvFile = path.join(out, 'placements.csv');
    const csv = await readFile(csvFile, 'utf8');
    await artifact('server_placements.csv', csv);
    const [header, ...lines] = csv.trim().split('\n');
    const cols = header.split(',');
    assert.deepEqual(cols.slice(0, 10), ['ID', 'Trial', 'AttemptNum', 'Tool', 'PosX', 'PosY', 'Time', 'SuccessTrial', 'TrialOrder', 'SuccessPlace']);
    assert.equal(lines.length, shown.length);
    lines.forEach((line, i) => {
      const f = Object.fromEntries(line.split(',').map((v, j) => [cols[j], v]));
      const r = shown[i];
      assert.deepEqual([f.ID, f.Trial, f.Tool, Number(f.PosX), Number(f.PosY), f.SuccessPlace, f.StudyID, f.SessionID],
        [r.ID, r.Trial, r.Tool, r.PosX, r.PosY, r.SuccessPlace ? 'True' : 'False', 'S-srv', 'sess-1'], `row ${i}`);
    });
    const [doc] = (await readFile(path.join(out, 'documents.jsonl'), 'utf8')).trim().split('\n').map((l) => JSON.parse(l));
    assert.match(doc.sessionKey, /^[0-9a-f]{32}$/);
    assert.ok(doc.finishedAt && doc.revision > 0);
    assert.deepEqual(doc.rows, shown);

    const rep = nativeReplay(csvFile);
    t.diagnostic(`vtools replay on the exported CSV: ${rep.agree}/${rep.total} agree`);
    assert.equal(rep.total, shown.length);
    assert.equal(rep.agree, rep.total, 'the export replays 100% against what the page showed');

    assert.deepEqual(violations, [], 'the page runs under the server\'s Content-Security-Policy');
    assert.deepEqual(errors, []);
    // One log line per request, none with the participant id of the page's URL.
    assert.ok(server.log.some((l) => / POST \/api\/results 200 /.test(l)));
    assert.ok(!server.log.some((l) => l.includes('srv-p1')), 'no participant id in the log');
  } finally {
    await context.close();
    const code = await server.stop();
    assert.equal(code, 0);
    await rm(profile, { recursive: true, force: true });
    await rm(dir, { recursive: true, force: true });
  }
});
