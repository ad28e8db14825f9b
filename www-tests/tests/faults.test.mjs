// The experiment page broken on purpose in Chromium (issue 12, item 4), each time with every
// placement accounted for: the rows in localStorage, in the download and on the results
// server are compared with the placements the test made.
//  - localStorage full from the start: a visible warning with a download, nothing dropped, the
//    warning goes when space is back and returns when it is gone; the finish page asks for the
//    download before it shows the completion code.
//  - the same participant in a second tab: the later tab says so, takes no placements, writes
//    nothing, and continues the session once the first tab is closed.
//  - the tab's renderer crashed mid-run, and the whole browser killed (SIGKILL) mid-run: the
//    reopened page resumes with every row.
//  - a results server (node, same origin) that fails the first POSTs with 500, answers after the
//    page's timeout, or closes the connection before or after storing: exactly one stored copy,
//    by the session's idempotency key (sessionKey), with every row.
//  - a soak: the whole protocol (Intro and 15 levels) at speed 20 with 300 placements: zero rows
//    lost (localStorage, download, server, and `vtools replay` agreeing with every outcome), the
//    JS heap after forced GC at the start and the end, and the frame times while physics runs.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import http from 'node:http';
import { mkdtemp, rm, readFile, writeFile } from 'node:fs/promises';
import { readFileSync, readdirSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { serve } from '../server.mjs';
import {
  WEB, waitReady, selectTool, clickWorld, worldToClient, rows, nativeRun, nativeReplay, artifact, percentile,
  measureLevelFrames,
} from './helpers.mjs';
import { toCSV, ROW_COLUMNS } from '../../web/log.js';
import { protocolSequence } from '../../web/prng.js';

const ARGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync'];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * One origin for the page, its settings and a results endpoint (so that `resultsUrl` is
 * same-origin): GET /cfg/NAME.json answers `configs[NAME]`, POST /results goes to `results`
 * (a FlakyResults), everything else is web/.
 */
async function origin() {
  const statics = await serve(WEB, 0);
  const files = statics.listeners('request')[0];
  await new Promise((r) => statics.close(r));
  const configs = {};
  const site = { configs, results: null };
  const server = http.createServer((req, res) => {
    const url = new URL(req.url, 'http://x');
    const cfg = url.pathname.match(/^\/cfg\/([\w-]+)\.json$/);
    if (cfg && configs[cfg[1]]) {
      res.writeHead(200, { 'Content-Type': 'application/json', 'Cache-Control': 'no-store' });
      return res.end(JSON.stringify(configs[cfg[1]]));
    }
    if (url.pathname === '/results' && site.results) return site.results.handle(req, res);
    if (url.pathname === '/blank.html') {
      res.writeHead(200, { 'Content-Type': 'text/html' });
      return res.end('<!doctype html><title>blank</title>');
    }
    return files(req, res);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  site.base = `http://127.0.0.1:${server.address().port}/`;
  site.close = () => new Promise((r) => {
    server.closeAllConnections?.();
    server.close(r);
  });
  return site;
}

/**
 * A results server that stores one document per idempotency key (the document's sessionKey),
 * keeping the highest revision, and misbehaves on purpose: `fault(n)` for the n-th POST (from
 * 1) returns 'fail' (500, nothing stored), 'slow' (stored, answered after `slowMs`), 'drop'
 * (the connection closed before storing), 'drop-after' (stored, then the connection closed) or
 * null (stored, 200).
 */
class FlakyResults {
  constructor(fault = () => null, { slowMs = 2500 } = {}) {
    this.fault = fault;
    this.slowMs = slowMs;
    this.byKey = new Map();
    this.attempts = 0;
    this.log = [];
  }

  handle(req, res) {
    const chunks = [];
    req.on('data', (c) => chunks.push(c));
    req.on('end', async () => {
      const n = ++this.attempts;
      const what = this.fault(n);
      let doc;
      try {
        doc = JSON.parse(Buffer.concat(chunks).toString('utf8'));
      } catch {
        this.log.push([n, 'bad json']);
        return res.writeHead(400).end('bad json');
      }
      if (typeof doc.sessionKey !== 'string' || !doc.sessionKey) {
        this.log.push([n, 'no key']);
        return res.writeHead(400).end('no sessionKey');
      }
      const store = () => {
        const had = this.byKey.get(doc.sessionKey);
        const action = !had ? 'inserted' : doc.revision > had.revision ? 'replaced' : 'duplicate';
        if (action !== 'duplicate') this.byKey.set(doc.sessionKey, doc);
        return action;
      };
      if (what === 'fail') {
        this.log.push([n, '500']);
        return res.writeHead(500).end('failing on purpose');
      }
      if (what === 'drop') {
        this.log.push([n, 'closed before storing']);
        return req.socket.destroy();
      }
      const action = store();
      if (what === 'drop-after') {
        this.log.push([n, `${action}, then closed`]);
        return req.socket.destroy();
      }
      if (what === 'slow') {
        this.log.push([n, `${action}, answered after ${this.slowMs} ms`]);
        await sleep(this.slowMs);
      } else {
        this.log.push([n, action]);
      }
      if (!res.destroyed) res.writeHead(200, { 'Content-Type': 'application/json' }).end(JSON.stringify({ action }));
    });
  }

  /** The stored copies of one participant's sessions. */
  copies(pid) {
    return [...this.byKey.values()].filter((d) => d.participant === pid);
  }
}

async function browser(profile) {
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium', headless: true,
    viewport: { width: 1100, height: 820 }, acceptDownloads: true, args: ARGS,
  });
  const errors = [];
  const watch = (page) => page.on('pageerror', (e) => errors.push(e));
  context.on('page', watch);
  context.pages().forEach(watch);
  return { context, errors, page: context.pages()[0] ?? (await context.newPage()) };
}

/** Site, profile and browser, with one cleanup. */
async function setup() {
  const site = await origin();
  const profile = await mkdtemp(path.join(os.tmpdir(), 'vtools-faults-'));
  const b = await browser(profile);
  return {
    site, profile, ...b,
    async close() {
      await this.context.close().catch(() => {});
      await site.close();
      await rm(profile, { recursive: true, force: true });
    },
  };
}

const expUrl = (site, cfg, pid) => `${site.base}?experiment=1&config=cfg/${cfg}.json&participant=${pid}`;

/** Consent, instructions, and the first level of the sequence on screen. */
async function enterLevels(page) {
  await page.click('#consent-yes');
  await page.click('#instructions-start');
  await page.waitForSelector('#progress[data-order="1"]');
}

/** Valid spots for each tool of the level on screen, from the game's own placement check. */
async function validSpots(page) {
  return page.evaluate(() => {
    const p = window.vtools.player;
    const out = {};
    for (const t of p.scene.tools) {
      out[t.name] = [];
      for (let y = 560; y >= 60; y -= 25) {
        for (let x = 40; x <= 560; x += 25) if (p.game.check(t.name, x, y).valid) out[t.name].push([x, y]);
      }
    }
    return out;
  });
}

/** The session saved in this origin's localStorage for `pid`, or null. */
async function storedSession(page, pid) {
  return page.evaluate((pid) => {
    const key = Object.keys(localStorage).find((k) => k.startsWith('vtools:session:') && k.endsWith(`:${pid}`));
    return key ? JSON.parse(localStorage.getItem(key)) : null;
  }, pid);
}

/**
 * Places `tool` at a valid spot (the i-th one of its list) and records what was placed;
 * `reset` stops the run at once, else it waits for the run's end (and the auto-reset).
 */
async function place(page, spots, tool, i, placed, { reset = true } = {}) {
  await selectTool(page, tool);
  const list = spots[tool];
  const [x, y] = list[(i * 7) % list.length];
  const n = (await rows(page)).length;
  await clickWorld(page, x, y);
  await page.waitForFunction((n) => window.vtools.rows().length === n + 1, n, { timeout: 10000, polling: 20 });
  const row = (await rows(page)).at(-1);
  placed.push({ Trial: row.Trial, TrialOrder: row.TrialOrder, AttemptNum: row.AttemptNum, Tool: tool, x, y });
  assert.equal(row.Tool, tool);
  assert.ok(Math.abs(row.PosX - x) <= 1 && Math.abs(row.PosY - y) <= 1, `placed at (${x}, ${y}), logged (${row.PosX}, ${row.PosY})`);
  if (reset) {
    // A run can end before the click (a solution locks Reset; a failure at speed 20 can reset
    // itself within the click's latency on a loaded machine): then there is nothing to stop.
    await page.click('#reset-btn', { timeout: 2000 }).catch(async (e) => {
      if (!['solved', 'idle'].includes(await page.getAttribute('#stage', 'data-phase'))) throw e;
    });
  } else {
    await page.waitForFunction(() => ['solved', 'idle'].includes(document.getElementById('stage').dataset.phase),
      null, { timeout: 30000, polling: 20 });
  }
  await page.waitForFunction(() => window.vtools.rows().at(-1).RunEnd !== 'pending', null, { timeout: 30000, polling: 20 });
  return row;
}

/** Every placement made is in `got` once, in order, with its tool and position. */
function assertAllRows(got, placed, where) {
  assert.equal(got.length, placed.length, `${where}: ${got.length} rows for ${placed.length} placements`);
  got.forEach((r, i) => {
    const p = placed[i];
    assert.deepEqual([r.Trial, r.TrialOrder, r.AttemptNum, r.Tool], [p.Trial, p.TrialOrder, p.AttemptNum, p.Tool], `${where}: row ${i}`);
    assert.ok(Math.abs(r.PosX - p.x) <= 1 && Math.abs(r.PosY - p.y) <= 1, `${where}: row ${i} position`);
    assert.notEqual(r.RunEnd, 'pending', `${where}: row ${i} has its outcome`);
  });
}

async function downloadJson(page, selector) {
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click(selector)]);
  return JSON.parse(await readFile(await dl.path(), 'utf8'));
}

/** Fills this origin's localStorage to the last character (keys `fill:N`). */
async function fillStorage(page) {
  return page.evaluate(() => {
    let size = 1 << 20;
    let n = 0;
    let chars = 0;
    while (size >= 1) {
      try {
        localStorage.setItem(`fill:${n}`, 'x'.repeat(size));
        n++;
        chars += size;
      } catch {
        size >>= 1;
      }
    }
    return chars;
  });
}

async function freeStorage(page) {
  await page.evaluate(() => Object.keys(localStorage).filter((k) => k.startsWith('fill:')).forEach((k) => localStorage.removeItem(k)));
}

test('localStorage full: a warning with the download, and no placement dropped', async (t) => {
  const env = await setup();
  const { site, page } = env;
  try {
    const pid = 'full-p1';
    site.configs.full = { levels: ['Basic', 'Gap'], shuffle: false, intro: null, timeLimitS: 1, speed: 20, autoResetMs: 50,
      completionCode: 'FULL-1' };
    await page.goto(`${site.base}blank.html`);
    const filled = await fillStorage(page);
    t.diagnostic(`localStorage filled with ${filled} characters before the page opens`);
    console.log(`storage full: filled ${filled} characters`);

    await page.goto(expUrl(site, 'full', pid));
    await waitReady(page);
    await page.waitForSelector('#warning[data-kind="storage"]:not([hidden])');
    assert.match(await page.textContent('#warning'), /storage is full.*do not reload/s);
    assert.ok(await page.isVisible('#warning-download'), 'the warning offers the download');
    await enterLevels(page);
    const placed = [];
    let spots = await validSpots(page);
    await place(page, spots, 'obj1', 0, placed);
    await place(page, spots, 'obj2', 1, placed);
    await place(page, spots, 'obj3', 2, placed, { reset: false });
    assert.equal(await storedSession(page, pid), null, 'nothing could be stored');
    // The download from the warning, mid-level: every placement so far.
    const mid = await downloadJson(page, '#warning-download');
    assertAllRows(mid.rows, placed, 'download from the warning');
    assert.ok(mid.events.some((e) => e.Event === 'storage_failed'));

    await page.waitForSelector('#next-btn[data-unlocked="true"]');
    await page.click('#next-btn');
    await page.waitForSelector('#progress[data-order="2"]');
    spots = await validSpots(page);
    // Space is back: the next save succeeds, the warning goes, storage holds every row.
    await freeStorage(page);
    await place(page, spots, 'obj1', 3, placed);
    assert.equal(await page.isHidden('#warning'), true, 'the warning goes once the session is saved');
    assertAllRows((await storedSession(page, pid)).rows, placed, 'localStorage once space is back');
    // And gone again (another page of the origin filled it): the warning comes back.
    await fillStorage(page);
    await place(page, spots, 'obj2', 4, placed);
    await page.waitForSelector('#warning[data-kind="storage"]:not([hidden])');
    assert.equal((await storedSession(page, pid)).rows.length, placed.length - 1, 'the last row is only in memory');
    await page.click('#next-btn');

    // No server: the finish page asks for the download; the code comes after it.
    await page.waitForSelector('#page[data-page="finish"] .card[data-saved="download"]');
    assert.match(await page.textContent('#save-status'), /storage is full.*download/s);
    assert.equal(await page.isHidden('#completion'), true, 'no completion code before the data are safe');
    const end = await downloadJson(page, '#page [data-download="json"]');
    assertAllRows(end.rows, placed, 'download at the end');
    await page.waitForSelector('#page .card[data-saved="yes"]');
    assert.match(await page.textContent('#completion'), /FULL-1/);
    const events = end.events.map((e) => e.Event);
    assert.deepEqual(events.filter((e) => e.startsWith('storage_')), ['storage_failed', 'storage_ok', 'storage_failed']);
    console.log(`storage full: ${placed.length} placements, ${mid.rows.length} in the mid-level download, ` +
      `${end.rows.length} in the final download, 0 lost`);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a second tab of the same participant takes no placements and continues after the first closes', async () => {
  const env = await setup();
  const { site, page: a, context } = env;
  try {
    const pid = 'tabs-p1';
    site.configs.tabs = { levels: ['Basic', 'Gap'], shuffle: false, intro: null, timeLimitS: 60, speed: 20, autoResetMs: 50 };
    await a.goto(expUrl(site, 'tabs', pid));
    await waitReady(a);
    await enterLevels(a);
    const spots = await validSpots(a);
    const placed = [];
    await place(a, spots, 'obj1', 0, placed);

    const b = await context.newPage();
    const t0 = Date.now();
    await b.goto(expUrl(site, 'tabs', pid));
    await waitReady(b);
    await b.waitForSelector('#page[data-page="other-tab"]');
    console.log(`second tab: told after ${Date.now() - t0} ms that the study is open in another tab`);
    assert.match(await b.textContent('#page'), /already open in another tab/);
    assert.equal(await b.isHidden('#game'), true, 'no scene in the second tab');
    // A click where the scene would be, and the tool keys: nothing is placed, nothing written.
    const before = await storedSession(a, pid);
    await b.mouse.click(300, 300);
    await b.keyboard.press('1');
    await b.mouse.click(300, 300);
    assert.deepEqual(await rows(b), before.rows, 'the second tab shows the saved rows, read-only');
    await sleep(300);
    const after = await storedSession(a, pid);
    assert.equal(after.rows.length, 1);
    assert.ok(after.events.some((e) => e.Event === 'other_tab'), 'the first tab logged the second one');
    // The first tab goes on as before (in front again: a hidden tab gets no animation frames).
    await a.bringToFront();
    await place(a, spots, 'obj2', 1, placed);
    assertAllRows((await storedSession(a, pid)).rows, placed, 'first tab, after the second opened');

    // The first tab closes: the second continues the session where it was.
    await a.close();
    await b.bringToFront();
    await b.waitForSelector('#progress[data-order="1"]', { timeout: 15000 });
    await waitReady(b);
    assert.equal(await b.textContent('#attempt-count'), '2');
    assertAllRows(await rows(b), placed, 'second tab after taking over');
    await place(b, await validSpots(b), 'obj3', 2, placed);
    assertAllRows((await storedSession(b, pid)).rows, placed, 'localStorage after the takeover');
    console.log(`second tab: ${placed.length} placements across the two tabs, ${placed.length} rows stored, 0 lost`);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

/** The pid of the Chromium browser process using `profile` (started by this test). */
function browserPid(profile) {
  for (const d of readdirSync('/proc')) {
    if (!/^\d+$/.test(d)) continue;
    let cmd;
    try {
      cmd = readFileSync(`/proc/${d}/cmdline`, 'utf8').split('\0');
    } catch {
      continue;
    }
    if (cmd.some((a) => a === `--user-data-dir=${profile}`) && !cmd.some((a) => a.startsWith('--type='))) return Number(d);
  }
  return null;
}

test('killed mid-run (the tab, then the whole browser) and reopened: every row', async (t) => {
  const env = await setup();
  const { site, profile } = env;
  let { page, context } = env;
  try {
    const pid = 'kill-p1';
    site.configs.kill = { levels: ['Basic', 'Gap', 'Catapult'], shuffle: false, intro: null, timeLimitS: 60, speed: 1,
      autoResetMs: 50 };
    const url = expUrl(site, 'kill', pid);
    await page.goto(url);
    await waitReady(page);
    await enterLevels(page);
    const placed = [];
    let spots = await validSpots(page);
    await place(page, spots, 'obj1', 0, placed);
    // Mid-run: the row is saved at the placement, its outcome pending.
    await selectTool(page, 'obj2');
    const [x, y] = spots.obj2[3];
    await clickWorld(page, x, y);
    await page.waitForFunction(() => window.vtools.rows().length === 2);
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    placed.push({ Trial: 'Basic', TrialOrder: 1, AttemptNum: 1, Tool: 'obj2', x, y });

    // 1. The tab's renderer crashes.
    const cdp = await context.newCDPSession(page);
    const crashed = new Promise((r) => page.once('crash', r));
    cdp.send('Page.crash').catch(() => {});
    await crashed;
    page = await context.newPage();
    await page.goto(url);
    await waitReady(page);
    assert.equal(await page.getAttribute('#progress', 'data-order'), '1', 'same level after the crash');
    let got = await rows(page);
    assertAllRows(got, placed, 'after the renderer crash');
    assert.equal(got[1].RunEnd, 'interrupted');
    assert.equal(got[1].SuccessPlace, (await nativeRun('Basic', 'obj2', got[1].PosX, got[1].PosY)) === 'solved');
    console.log(`renderer crash mid-run: ${got.length}/${placed.length} rows after reopening, the cut run completed (interrupted)`);

    // 2. The whole browser is killed (SIGKILL) mid-run, a moment after the placement: as soon as
    // its save is on disk (a kill inside those few ms could lose it, as it could any write).
    spots = await validSpots(page);
    await selectTool(page, 'obj3');
    const [x3, y3] = spots.obj3[5];
    const clicked = Date.now();
    await clickWorld(page, x3, y3);
    await page.waitForFunction(() => window.vtools.rows().length === 3);
    assert.equal(await page.evaluate(() => window.vtools.flushed()), true, 'the placement was written to IndexedDB');
    const savedMs = Date.now() - clicked;
    placed.push({ Trial: 'Basic', TrialOrder: 1, AttemptNum: 2, Tool: 'obj3', x: x3, y: y3 });
    assert.equal(await page.getAttribute('#stage', 'data-phase'), 'running');
    const bpid = browserPid(profile);
    assert.ok(bpid, 'found the browser process');
    const exited = new Promise((r) => context.once('close', r));
    process.kill(bpid, 'SIGKILL');
    await exited;
    const again = await browser(profile);
    ({ context, page } = again);
    env.context = context;
    env.errors = again.errors;
    await page.goto(url);
    await waitReady(page);
    got = await rows(page);
    console.log(`browser SIGKILL mid-run: ${got.length}/${placed.length} rows after relaunching on the same profile (killed ${savedMs} ms after the click, once saved)`);
    assert.equal(await page.getAttribute('#progress', 'data-order'), '1', 'same level after the browser was killed');
    assertAllRows(got, placed, 'after the browser was killed');
    assert.equal(got[2].RunEnd, 'interrupted');
    assert.equal(got[2].SuccessPlace, (await nativeRun('Basic', 'obj3', got[2].PosX, got[2].PosY)) === 'solved');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

/** Consent, instructions, `n` placements on the one level (stopped with Reset), Finish. */
async function shortSession(page, url, n) {
  await page.goto(url);
  await waitReady(page);
  await enterLevels(page);
  const spots = await validSpots(page);
  const placed = [];
  for (let i = 0; i < n; i++) await place(page, spots, ['obj1', 'obj2', 'obj3'][i % 3], i, placed);
  await page.waitForSelector('#next-btn[data-unlocked="true"]');
  await page.click('#next-btn');
  return placed;
}

test('a results server that fails, answers late or closes the connection ends with exactly one copy', async (t) => {
  const env = await setup();
  const { site, page } = env;
  const scenarios = [
    ['500 for the first 3 POSTs', (n) => (n <= 3 ? 'fail' : null), 4],
    ['the first answer 2.5 s late (the page waits 1 s)', (n) => (n === 1 ? 'slow' : null), 2],
    ['the connection closed before storing, twice', (n) => (n <= 2 ? 'drop' : null), 3],
    ['the connection closed after storing, twice', (n) => (n <= 2 ? 'drop-after' : null), 3],
    ['500, closed after storing, late, then fine', (n) => [null, 'fail', 'drop-after', 'slow'][n] ?? null, 4],
  ];
  const report = [];
  try {
    for (const [i, [name, fault, attempts]] of scenarios.entries()) {
      const pid = `flaky-p${i}`;
      site.configs.flaky = { levels: ['Basic'], intro: null, timeLimitS: 1, speed: 20, autoResetMs: 50, uploadTimeoutS: 1,
        resultsUrl: `${site.base}results`, completionCode: 'FLAKY-1' };
      const server = (site.results = new FlakyResults(fault));
      const t0 = Date.now();
      const placed = await shortSession(page, expUrl(site, 'flaky', pid), 3);
      await page.waitForSelector('#page .card[data-saved="yes"]', { timeout: 60000 });
      const ms = Date.now() - t0;
      assert.match(await page.textContent('#completion'), /FLAKY-1/);
      const copies = server.copies(pid);
      const line = `${name}: ${server.attempts} POSTs (${server.log.map((l) => l[1]).join('; ')}), ` +
        `${copies.length} stored copy, ${copies[0]?.rows.length} of ${placed.length} rows, saved after ${ms} ms`;
      console.log(`results server: ${line}`);
      report.push({ name, attempts: server.attempts, log: server.log, copies: copies.length, rows: copies[0]?.rows.length, ms });
      assert.equal(server.attempts, attempts, `${name}: POST attempts`);
      assert.equal(copies.length, 1, `${name}: exactly one stored copy`);
      assertAllRows(copies[0].rows, placed, `${name}: the stored copy`);
      assert.deepEqual(copies[0].rows, await rows(page), `${name}: the stored rows are the page's`);
      assert.match(copies[0].sessionKey, /^[0-9a-f]{32}$/);
      report.at(-1).sessionKey = copies[0].sessionKey;
    }
    assert.equal(new Set(report.map((r) => r.sessionKey)).size, scenarios.length, 'one key per session');
    await artifact('faults/results-server.json', JSON.stringify(report, null, 1));
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

/** The levels of the soak's baseline: Intro and the first five of the participant's sequence. */
const BASELINE_LEVELS = (sequence) => ['Intro', ...sequence.slice(0, 5)];
/** The soak's frame-interval p95 may exceed the baseline's by two 60 Hz frames. Intervals come in
 * whole frames: one run measured baseline 16.8 ms and soak 33.4 ms (speed 20 under load 5), so
 * one frame of slack sat 0.1 ms from failing; a soak p95 of 4 frames (66.8 ms) fails. */
const P95_LIMIT = (baseP95) => baseP95 + 2 * 16.7;

/** JS heap in use after forced garbage collection (CDP). */
async function heapAfterGc(cdp) {
  for (let i = 0; i < 3; i++) await cdp.send('HeapProfiler.collectGarbage');
  return (await cdp.send('Runtime.getHeapUsage')).usedSize;
}

test('soak: the whole protocol at speed 20 with 300 placements loses no row; heap and frame times', async (t) => {
  const env = await setup();
  const { site, page, context } = env;
  const TOTAL = 300;
  const pid = 'soak-p1';
  const sequence = protocolSequence(pid);
  try {
    site.configs.soak = { levels: 'protocol', intro: 'Intro', timeLimitS: 1, speed: 20, autoResetMs: 50,
      resultsUrl: `${site.base}results`, completionCode: 'SOAK-1' };
    const server = (site.results = new FlakyResults());
    // The baseline: the perf test's measurement (speed 1, the game page) in the same tab on the
    // soak's first levels, so that the soak's frame times are compared on this machine, now.
    await page.goto(`${site.base}?level=Intro`);
    await waitReady(page);
    const baseline = [];
    for (const id of BASELINE_LEVELS(sequence)) {
      const m = await measureLevelFrames(page, id);
      assert.ok(m.ran > 0.5, `baseline ${id}: physics ran (${m.ran} s of level time)`);
      baseline.push(...m.intervals);
    }
    const baseP95 = percentile(baseline, 95);
    const t0 = Date.now();
    await page.goto(expUrl(site, 'soak', pid));
    await waitReady(page);
    const cdp = await context.newCDPSession(page);
    await cdp.send('HeapProfiler.enable');
    // Frame intervals while physics runs (both frames of an interval in a run).
    await page.evaluate(() => {
      window.__frames = [];
      let last = null;
      let was = false;
      const f = (now) => {
        const running = document.getElementById('stage').dataset.phase === 'running';
        if (last != null && running && was) window.__frames.push(now - last);
        was = running;
        last = now;
        requestAnimationFrame(f);
      };
      requestAnimationFrame(f);
    });
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    const placed = [];
    let heapStart = null;
    const levels = 1 + sequence.length;
    let fullRuns = 0;
    for (let order = 0; order < levels; order++) {
      await page.waitForSelector(`#progress[data-order="${order}"]`);
      if (order === 1) heapStart = await heapAfterGc(cdp);
      const spots = await validSpots(page);
      const tools = Object.keys(spots).filter((k) => spots[k].length);
      const quota = Math.ceil((TOTAL - placed.length) / (levels - order));
      for (let i = 0; i < quota; i++) {
        // Every sixth run is watched to its end (not on the last level, which a solution
        // would close before its quota).
        const watchIt = i % 6 === 5 && order < levels - 1;
        await place(page, spots, tools[i % tools.length], i, placed, { reset: !watchIt });
        if (watchIt) fullRuns++;
        if ((await page.getAttribute('#stage', 'data-phase')) === 'solved') break;
      }
      await page.waitForSelector('#next-btn[data-unlocked="true"]');
      await page.click('#next-btn');
      if (order === 0) await page.click('#ready-start');
    }
    await page.waitForSelector('#page .card[data-saved="yes"]', { timeout: 30000 });
    const playMs = Date.now() - t0;
    const heapEnd = await heapAfterGc(cdp);
    const frames = await page.evaluate(() => window.__frames);
    const work = await page.evaluate(() => window.vtools.player.stats.work.slice());

    // Zero rows lost: the page, localStorage, the download, the server, and the native replay.
    assert.equal(placed.length, TOTAL);
    assertAllRows(await rows(page), placed, 'the page');
    assertAllRows((await storedSession(page, pid)).rows, placed, 'localStorage');
    const doc = await downloadJson(page, '#page [data-download="json"]');
    assertAllRows(doc.rows, placed, 'the download');
    const copies = server.copies(pid);
    assert.equal(copies.length, 1);
    assertAllRows(copies[0].rows, placed, 'the results server');
    const csvFile = await artifact('faults/soak_placements.csv', toCSV(doc.rows, ROW_COLUMNS));
    const rep = nativeReplay(csvFile);
    assert.equal(rep.total, TOTAL);
    assert.equal(rep.agree, TOTAL, 'vtools replay agrees with every outcome the page logged');

    const docBytes = JSON.stringify(doc).length;
    const growth = heapEnd - heapStart;
    const report = {
      placements: TOTAL, fullRuns, events: doc.events.length, playMs, posts: server.attempts,
      heapStartBytes: heapStart, heapEndBytes: heapEnd, heapGrowthBytes: growth, docJsonBytes: docBytes,
      frames: frames.length, intervalP50: percentile(frames, 50), intervalP95: percentile(frames, 95),
      intervalMax: Math.max(...frames), workP95: percentile(work, 95), workMax: Math.max(...work),
      baselineFrames: baseline.length, baselineP50: percentile(baseline, 50), baselineP95: baseP95, p95Limit: P95_LIMIT(baseP95),
      replay: `${rep.agree}/${rep.total}`,
    };
    await artifact('faults/soak.json', JSON.stringify(report, null, 1));
    const mb = (b) => (b / 1e6).toFixed(2);
    console.log(`soak: ${TOTAL} placements (${fullRuns} runs watched to the end) over ${levels} levels in ${(playMs / 1000).toFixed(0)} s; ` +
      `rows lost: 0 (page, localStorage, download, server: ${TOTAL} each; vtools replay ${rep.agree}/${rep.total})`);
    console.log(`soak: JS heap after GC ${mb(heapStart)} MB at level 1, ${mb(heapEnd)} MB at the end ` +
      `(${growth >= 0 ? '+' : ''}${(growth / 1024).toFixed(0)} KB; the session's JSON is ${(docBytes / 1024).toFixed(0)} KB, ${doc.events.length} events)`);
    console.log(`soak: frame interval while running p50 ${report.intervalP50.toFixed(1)} ms, p95 ${report.intervalP95.toFixed(1)} ms, ` +
      `max ${report.intervalMax.toFixed(1)} ms over ${frames.length} frames; page work p95 ${report.workP95.toFixed(2)} ms` +
      `; baseline (the perf test's measurement at speed 1, ${BASELINE_LEVELS(sequence).join(', ')}): p50 ` +
      `${report.baselineP50.toFixed(1)} ms, p95 ${baseP95.toFixed(1)} ms over ${baseline.length} frames`);
    // Bounded heap: what stays is the session's data (its JSON, a few times over as objects).
    assert.ok(growth < 4 * docBytes + 1024 * 1024, `heap grew by ${growth} bytes (session JSON ${docBytes} bytes)`);
    // The perf test's limits: page work p95 under 8 ms, median interval a 60 Hz frame.
    assert.ok(report.workP95 < 8, `page work p95 ${report.workP95.toFixed(2)} ms`);
    assert.ok(report.intervalP50 < 20, `median frame interval ${report.intervalP50.toFixed(1)} ms`);
    assert.ok(report.intervalP95 <= report.p95Limit,
      `frame interval p95 ${report.intervalP95.toFixed(1)} ms, over ${report.p95Limit.toFixed(1)} ms (baseline p95 ${baseP95.toFixed(1)} ms)`);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});
