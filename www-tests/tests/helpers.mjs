// Shared set-up of the browser tests: the static server on 127.0.0.1, a fresh Chromium
// profile per browser, waiting on the page's #status seam, world <-> pixel mapping, and the
// native `vtools` binary for expected outcomes.

import { chromium } from 'playwright-core';
import { mkdtemp, rm, mkdir, writeFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { execFileSync, execFile } from 'node:child_process';
import { promisify } from 'node:util';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { serve } from '../server.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
export const REPO = path.resolve(here, '../..');
export const WEB = path.join(REPO, 'web');
export const ARTIFACTS = path.join(REPO, 'www-tests', 'artifacts');

/** Serves web/ and launches headless Chromium; `close()` undoes both. */
export async function launch({ viewport = { width: 1100, height: 820 }, deviceScaleFactor = 1, hasTouch = false } = {}) {
  if (!existsSync(path.join(WEB, 'pkg', 'vtools.js'))) {
    throw new Error('web/pkg is missing: run `bash web/build.sh` first');
  }
  const server = await serve(WEB, 0);
  const base = `http://127.0.0.1:${server.address().port}/`;
  const profile = await mkdtemp(path.join(os.tmpdir(), 'vtools-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    viewport,
    deviceScaleFactor,
    hasTouch,
    acceptDownloads: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync'],
  });
  const page = context.pages()[0] ?? (await context.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(e));
  return {
    base, context, page, errors,
    async close() {
      await context.close();
      await new Promise((r) => server.close(r));
      await rm(profile, { recursive: true, force: true });
    },
  };
}

/** Opens `query` (e.g. "?level=Basic") and waits until the page reports ready (or fails with
 * the page's own error message). */
export async function open(env, query = '', { ready = true } = {}) {
  await env.page.goto(env.base + query);
  return waitReady(env.page, { ready });
}

export async function waitReady(page, { ready = true } = {}) {
  // attached, not visible: participants' pages keep the status line out of sight.
  await page.waitForSelector('#status[data-state="ready"], #status[data-state="error"]', { timeout: 30000, state: 'attached' });
  const state = await page.getAttribute('#status', 'data-state');
  if (ready && state !== 'ready') throw new Error(`page reported an error: ${await page.textContent('#status')}`);
  return state;
}

/** Client (CSS px) coordinates of a world point on the scene canvas. */
export async function worldToClient(page, x, y) {
  return page.evaluate(([x, y]) => {
    const c = document.getElementById('scene');
    const r = c.getBoundingClientRect();
    const s = window.vtools.player.scene;
    return { x: r.left + (x * r.width) / s.width, y: r.top + ((s.height - y) * r.height) / s.height };
  }, [x, y]);
}

/** The RGB of the canvas' backing-store pixel under world point (x, y). */
export async function pixelAt(page, x, y) {
  return page.evaluate(([x, y]) => {
    const c = document.getElementById('scene');
    const s = window.vtools.player.scene;
    const px = Math.floor((x * c.width) / s.width), py = Math.floor(((s.height - y) * c.height) / s.height);
    const d = c.getContext('2d').getImageData(px, py, 1, 1).data;
    return [d[0], d[1], d[2]];
  }, [x, y]);
}

/** Selects `tool` in the palette (a click on the selected tool would deselect it). */
export async function selectTool(page, tool) {
  const sel = `button.tool[data-tool="${tool}"]`;
  if ((await page.getAttribute(sel, 'aria-pressed')) !== 'true') await page.click(sel);
  await page.waitForSelector(`${sel}[aria-pressed="true"]`);
}

/** Moves the pointer to the world point and reports the ghost's verdict. */
export async function hover(page, x, y) {
  const p = await worldToClient(page, x, y);
  await page.mouse.move(p.x, p.y);
  return page.getAttribute('#scene', 'data-ghost');
}

/** Clicks at the world point (pointer down and up at the same pixel). */
export async function clickWorld(page, x, y) {
  const p = await worldToClient(page, x, y);
  await page.mouse.move(p.x, p.y);
  await page.mouse.down();
  await page.mouse.up();
}

/** Waits for the run of the last placement to end; returns 'solved' or 'failed' from the UI. */
export async function waitRunEnd(page, timeout = 60000) {
  await page.waitForFunction(() => {
    const ph = document.getElementById('stage').dataset.phase;
    return ph === 'solved' || ph === 'failed';
  }, null, { timeout, polling: 'raf' });
  return page.getAttribute('#stage', 'data-phase');
}

export async function rows(page) {
  return page.evaluate(() => window.vtools.rows());
}

let nativeBin = null;
/** The native CLI, built (or found up to date) once per test process. */
export function nativeVtools() {
  if (nativeBin) return nativeBin;
  execFileSync('cargo', ['build', '--release', '--quiet', '--bin', 'vtools'], { cwd: REPO, stdio: 'inherit' });
  nativeBin = path.join(REPO, 'target', 'release', 'vtools');
  return nativeBin;
}

const execFileP = promisify(execFile);
/** `vtools run LEVEL TOOL X Y` -> the outcome status (solved / not_solved / invalid). */
export async function nativeRun(level, tool, x, y) {
  const { stdout } = await execFileP(nativeVtools(), ['run', level, tool, String(x), String(y)], { cwd: REPO });
  return JSON.parse(stdout).outcome.status;
}

export async function artifact(name, data) {
  const file = path.join(ARTIFACTS, name);
  await mkdir(path.dirname(file), { recursive: true });
  await writeFile(file, data);
  return file;
}

/** Percentile (0..100) by nearest rank. */
export function percentile(values, p) {
  if (!values.length) return NaN;
  const s = [...values].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.max(0, Math.ceil((p / 100) * s.length) - 1))];
}

/** Hovers candidate points from the top of the scene down until the ghost of the selected
 * tool is valid; returns that world point. */
export async function findValidSpot(page) {
  for (let y = 560; y >= 100; y -= 40) {
    for (let x = 60; x <= 540; x += 60) {
      if ((await hover(page, x, y)) === 'valid') return { x, y };
    }
  }
  throw new Error('no valid spot found for the selected tool');
}

/** The intervals (ms) between the page's animation frames for the next `ms`. */
export function frameIntervals(page, ms) {
  return page.evaluate((ms) => new Promise((resolve) => {
    const out = [];
    let last = null;
    const end = performance.now() + ms;
    const step = (now) => {
      if (last != null) out.push(now - last);
      last = now;
      if (now < end) requestAnimationFrame(step);
      else resolve(out);
    };
    requestAnimationFrame(step);
  }), ms);
}

/** The perf test's measurement of one level, on the game page already open in `page`: `tool`
 * placed at the first valid spot, then the intervals between animation frames for `ms` while
 * physics runs, the page's work per frame, and the level time that ran. */
export async function measureLevelFrames(page, id, { tool = 'obj1', ms = 1500 } = {}) {
  await page.selectOption('#level-chooser', id);
  await page.waitForSelector(`#scene[data-level="${id}"]`);
  await selectTool(page, tool);
  const spot = await findValidSpot(page);
  await page.evaluate(() => window.vtools.player.stats.work.splice(0));
  await clickWorld(page, spot.x, spot.y);
  const intervals = await frameIntervals(page, ms);
  const work = await page.evaluate(() => window.vtools.player.stats.work.slice());
  const ran = await page.evaluate(() => window.vtools.player.clock);
  await page.click('#reset-btn').catch(() => {});
  return { intervals, work, ran };
}

/** Waits until the last logged row has its outcome. */
export async function waitRowDone(page, count) {
  await page.waitForFunction((n) => {
    const r = window.vtools.rows();
    return r.length >= n && r[r.length - 1].RunEnd !== 'pending';
  }, count, { timeout: 30000, polling: 50 });
}

/** `vtools replay --placements FILE --json` -> the summary object (the last output line). */
export function nativeReplay(file) {
  const out = execFileSync(nativeVtools(), ['replay', '--placements', file, '--json'], { cwd: REPO, encoding: 'utf8' });
  return JSON.parse(out.trim().split('\n').at(-1));
}
