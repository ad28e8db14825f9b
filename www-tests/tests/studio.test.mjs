// The level studio (?edit=1, web/studio.js) in Chromium: a level built from blank by pointer
// and keyboard, exported and read by the native CLI, free play, the experiment, Play and Watch;
// every shipped level round-trips through the editor to a file whose simulation digests equal
// the original's; an invalid edit is shown and blocks export, also when the click commits it;
// warnings are highlighted; every object kind through the toolbar, handles and keys; snapping;
// the solution map of Basic at 10 px equals `vtools grid` on the exported file; frame times
// while dragging on the largest level (p95 under 20 ms). Screenshots in artifacts/studio/, numbers in
// artifacts/studio/report.json.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFile, execFileSync } from 'node:child_process';
import { promisify } from 'node:util';
import { readFile, mkdir } from 'node:fs/promises';
import path from 'node:path';
import { launch, open, waitReady, nativeVtools, artifact, percentile, selectTool, clickWorld, waitRunEnd, frameIntervals, ARTIFACTS, REPO } from './helpers.mjs';
import { configure } from './watch-helpers.mjs';

const OUT = path.join(ARTIFACTS, 'studio');
const execFileP = promisify(execFile);
const report = {};

/** Client (CSS px) coordinates of a world point on the studio's canvas. */
async function w2c(page, x, y) {
  return page.evaluate(([x, y]) => {
    const c = document.getElementById('studio-canvas');
    const r = c.getBoundingClientRect();
    const s = window.vtools.studio.scene;
    return { x: r.left + (x * r.width) / s.width, y: r.top + ((s.height - y) * r.height) / s.height };
  }, [x, y]);
}

/** Frame counts and percentiles of a drag's frame intervals and per-frame page work (ms). */
function dragStats(intervals, work) {
  return {
    frames: intervals.length, workFrames: work.length,
    intervalP50: percentile(intervals, 50), intervalP95: percentile(intervals, 95), intervalMax: Math.max(...intervals),
    workP50: percentile(work, 50), workP95: percentile(work, 95), workMax: Math.max(...work),
  };
}

/** A pointer drag in world coordinates, in `steps` moves. */
async function drag(page, [x0, y0], [x1, y1], steps = 8) {
  const a = await w2c(page, x0, y0), b = await w2c(page, x1, y1);
  await page.mouse.move(a.x, a.y);
  await page.mouse.down();
  await page.mouse.move(b.x, b.y, { steps });
  await page.mouse.up();
}

async function clickAt(page, x, y) {
  const p = await w2c(page, x, y);
  await page.mouse.click(p.x, p.y);
}

const obj = (page, name) => page.evaluate((n) => structuredClone(window.vtools.studio.doc.world.objects[n] ?? null), name);
const selected = (page) => page.evaluate(() => window.vtools.studio.sel?.name ?? null);
const valid = (page) => page.getAttribute('#studio-validation', 'data-state');
/** Waits until the page has validated its latest edit. */
const settle = (page) => page.waitForFunction(() => !window.vtools.studio.docChanged, null, { polling: 'raf' });

async function exportTo(page, file) {
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#studio-export')]);
  await dl.saveAs(file);
  return { name: dl.suggestedFilename(), text: await readFile(file, 'utf8') };
}

/** `vtools run LEVEL TOOL X Y` -> {outcome, digest}. */
async function nativeRun(level, tool, x, y) {
  const { stdout } = await execFileP(nativeVtools(), ['run', level, tool, String(x), String(y)], { cwd: REPO });
  return JSON.parse(stdout);
}

/** Runs `jobs` (async functions) two at a time. */
async function pooled(jobs, n = 2) {
  const out = new Array(jobs.length);
  let next = 0;
  await Promise.all(Array.from({ length: n }, async () => {
    while (next < jobs.length) {
      const i = next++;
      out[i] = await jobs[i]();
    }
  }));
  return out;
}

/** Whether `tool` at (x, y) on `file` solves, by `vtools run`, there and 1 px off in each
 * direction (a click lands within a px of the point it aims at). */
async function solvesAround(file, { tool, x, y }) {
  const around = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [-1, -1], [1, -1], [-1, 1]];
  const outs = await Promise.all(around.map(([dx, dy]) => nativeRun(file, tool, x + dx, y + dy)));
  return outs.every((o) => o.outcome.status === 'solved');
}

/** Places `tool` at (x, y) on a game page (free play, Play tab, experiment) and waits for the run. */
async function placeAndWait(page, { tool, x, y }) {
  await selectTool(page, tool);
  await clickWorld(page, x, y);
  return waitRunEnd(page, 60000);
}

async function runMap(page, step) {
  await page.fill('#studio-map-step', String(step));
  const t0 = Date.now();
  await page.click('#studio-map-run');
  await page.waitForSelector('#studio-map[data-state="done"]', { timeout: 600000 });
  const ms = Date.now() - t0;
  const map = await page.evaluate(() => {
    const s = window.vtools.studio;
    return { summary: s.mapSummary(), ms: s.map.ms, n: s.map.n, xy: Array.from(s.map.xy),
      results: Object.fromEntries(Object.entries(s.map.results).map(([t, r]) => [t, Array.from(r)])) };
  });
  return { ...map, wallMs: ms };
}

test('a level built from blank by pointer and keyboard, exported, equals the CLI', async (t) => {
  await mkdir(OUT, { recursive: true });
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1');
    assert.equal(await valid(page), 'valid');
    assert.equal(await page.isDisabled('#studio-export'), false);
    // A shelf: a new polygon (100 x 20 at the centre), dragged left, widened by its corner.
    await page.click('#studio-add-poly');
    assert.equal(await selected(page), 'Poly');
    await drag(page, [300, 300], [100, 300]);
    assert.deepEqual((await obj(page, 'Poly')).vertices, [[50, 290], [50, 310], [150, 310], [150, 290]]);
    await drag(page, [50, 290], [0, 290]);
    assert.deepEqual((await obj(page, 'Poly')).vertices, [[0, 290], [0, 310], [150, 310], [150, 290]]);
    // The ball, by keyboard: 3 x Shift+Right (30 px) and 2 x Right (1 px each), then 1 x Left.
    await clickAt(page, 100, 400);
    assert.equal(await selected(page), 'Ball');
    for (const k of ['Shift+ArrowRight', 'Shift+ArrowRight', 'Shift+ArrowRight', 'ArrowRight', 'ArrowRight', 'ArrowLeft']) await page.keyboard.press(k);
    assert.deepEqual((await obj(page, 'Ball')).position, [131, 400]);
    // The goal, dragged under the shelf's edge.
    await drag(page, [505, 30], [225, 30]);
    assert.deepEqual((await obj(page, 'Goal')).vertices, [[170, 1], [170, 60], [280, 60], [280, 1]]);
    // Duplicate, delete, undo, redo (keyboard).
    await clickAt(page, 75, 300);
    assert.equal(await selected(page), 'Poly');
    await page.keyboard.press('Control+d');
    assert.ok(await obj(page, 'Poly2'), 'Ctrl+D made Poly2');
    await page.keyboard.press('Delete');
    assert.equal(await obj(page, 'Poly2'), null, 'Delete removed it');
    await page.keyboard.press('Control+z');
    assert.ok(await obj(page, 'Poly2'), 'Ctrl+Z brought it back');
    await page.keyboard.press('Control+Shift+z');
    assert.equal(await obj(page, 'Poly2'), null, 'Ctrl+Shift+Z removed it again');
    // The shelf rotated by its handle, 15 degrees (snapped), then undone.
    await clickAt(page, 75, 300);
    const before = (await obj(page, 'Poly')).vertices;
    const rotHandle = await page.evaluate(() => window.vtools.studio.handles(window.vtools.studio.item()).find((h) => h.kind === 'rotate'));
    await drag(page, [rotHandle.x, rotHandle.y], [rotHandle.x - 40, rotHandle.y - 2]);
    assert.notDeepEqual((await obj(page, 'Poly')).vertices, before, 'the rotate handle turned the shelf');
    await page.keyboard.press('Control+z');
    assert.deepEqual((await obj(page, 'Poly')).vertices, before);
    // A material and the goal condition's duration through the panel; the file name.
    await page.fill('#studio-props [data-key="friction"]', '0.4');
    await page.press('#studio-props [data-key="friction"]', 'Enter');
    assert.equal((await obj(page, 'Poly')).friction, 0.4);
    await page.fill('[data-scope="gcond"] [data-key="duration"]', '1');
    await page.press('[data-scope="gcond"] [data-key="duration"]', 'Enter');
    await page.fill('[data-scope="level"] [data-key="file"]', 'Shelf');
    await page.press('[data-scope="level"] [data-key="file"]', 'Enter');
    await page.evaluate(() => document.activeElement.blur());
    await page.keyboard.press('Escape');
    await settle(page);
    await page.evaluate(() => { document.querySelector('.studio-side').scrollTop = 0; });
    assert.equal(await valid(page), 'valid');
    await page.screenshot({ path: path.join(OUT, 'editor.png') });

    const file = path.join(OUT, 'Shelf.json');
    const { name, text } = await exportTo(page, file);
    assert.equal(name, 'Shelf.json');
    const doc = JSON.parse(text);
    assert.deepEqual(Object.keys(doc), ['world', 'tools', 'toolNames', 'sucText'], 'top-level keys in the shipped order');
    assert.deepEqual(Object.keys(doc.world.objects.Poly), ['type', 'color', 'density', 'friction', 'vertices'], 'a new key where the shipped files put it');
    assert.deepEqual(doc.world.gcond, { type: 'SpecificInGoal', goal: 'Goal', obj: 'Ball', duration: 1 });

    // The CLI reads the exported file: the page's solution map (75 px) equals `vtools grid FILE`,
    // in its fractions and point for point.
    const step = 75;
    const map = await runMap(page, step);
    await page.screenshot({ path: path.join(OUT, 'heatmap-shelf.png') });
    const points = path.join(OUT, 'grid-Shelf.csv');
    const { stdout } = await execFileP(nativeVtools(), ['grid', file, '--step', String(step), '--json', '--points', points], { cwd: REPO });
    const nat = JSON.parse(stdout.trim().split('\n').at(-1)).levels.Shelf;
    assert.deepEqual(Object.keys(nat).sort(), ['obj1', 'obj2', 'obj3']);
    for (const tool of Object.keys(nat)) {
      assert.equal(map.summary[tool].valid, nat[tool].valid, `${tool}: valid`);
      assert.equal(map.summary[tool].solved, nat[tool].solved, `${tool}: solved`);
      assert.equal(map.summary[tool].p, nat[tool].p, `${tool}: p`);
    }
    const rows = (await readFile(points, 'utf8')).trim().split('\n').slice(1);
    const at = new Map(rows.map((l) => {
      const [, tool, x, y, v, sv] = l.split(',');
      return [`${tool} ${x} ${y}`, v === 'true' ? (sv === 'true' ? 2 : 1) : 0];
    }));
    const mismatches = [];
    for (const tool of Object.keys(nat)) {
      for (let i = 0; i < map.n; i++) {
        const want = at.get(`${tool} ${map.xy[2 * i]} ${map.xy[2 * i + 1]}`);
        if (want !== map.results[tool][i]) mismatches.push(`${tool} (${map.xy[2 * i]}, ${map.xy[2 * i + 1]}): page ${map.results[tool][i]}, CLI ${want}`);
      }
    }
    assert.equal(at.size, map.n * 3);
    assert.deepEqual(mismatches, []);

    // The other commands that take a level file.
    const vt = (args) => execFileP(nativeVtools(), args, { cwd: REPO, maxBuffer: 1 << 26 }).then((r) => r.stdout);
    const listed = JSON.parse(await vt(['levels', '--json', file]));
    assert.deepEqual(listed.map((l) => [l.id, l.group, l.tools.map((x) => x.name)]), [['Shelf', 'file', ['obj1', 'obj2', 'obj3']]], 'vtools levels FILE');
    const agentLines = (await vt(['agent', file, '--seed', '0'])).trim().split('\n');
    const events = agentLines.map((l) => JSON.parse(l));
    assert.ok(events.some((e) => e.event === 'action' && doc.toolNames.includes(e.tool)), 'vtools agent FILE places a tool');
    assert.ok(['solved', 'gave_up'].includes(events.at(-1).event), `vtools agent ends the run: ${agentLines.at(-1)}`);
    const runsCsv = path.join(OUT, 'eval-Shelf.csv');
    await vt(['eval', '--levels', file, '--runs', '3', '--seed', '0', '--out', runsCsv]);
    const evalRows = (await readFile(runsCsv, 'utf8')).trim().split('\n');
    assert.equal(evalRows[0], 'Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY');
    assert.deepEqual([...new Set(evalRows.slice(1).map((l) => l.split(',')[0]))], ['Shelf'], 'vtools eval --levels FILE');
    assert.deepEqual([...new Set(evalRows.slice(1).map((l) => l.split(',')[1]))].sort(), ['0', '1', '2'], 'three runs');
    t.diagnostic(`vtools on Shelf.json: levels ok; agent ${events.length} events, ${events.filter((e) => e.event === 'action').length} placements, then ${events.at(-1).event}; eval 3 runs, ${evalRows.length - 1} rows`);
    t.diagnostic(`Shelf at ${step} px: ${JSON.stringify(map.summary)} (= vtools grid on the file, all ${rows.length} points)`);
    report.shelf = { step, summary: map.summary, points: rows.length, native: nat, mapMs: map.ms };
    // A known solution for the other consumers (found with `vtools grid Shelf.json --step 10`:
    // the diamond dropped on the ball pushes it off the shelf).
    const sol = { tool: 'obj2', x: 110, y: 480 };
    assert.ok(await solvesAround(file, sol), 'vtools run: the known solution solves, also 1 px off');

    // Autosave: a reload of ?edit=1 brings the work back.
    await page.reload();
    await waitReady(page);
    assert.match(await page.textContent('#status'), /restored/);
    assert.equal(await page.evaluate(() => window.vtools.studio.file), 'Shelf.json');
    assert.deepEqual((await obj(page, 'Goal')).vertices, [[170, 1], [170, 60], [280, 60], [280, 1]]);

    // Play: free play on the edited file, in a new tab.
    const [play] = await Promise.all([env.context.waitForEvent('page'), page.click('#studio-play')]);
    await waitReady(play);
    assert.equal(await play.textContent('#goal-text'), doc.sucText);
    assert.equal(await play.$$eval('button.tool', (b) => b.length), 3);
    assert.equal(await placeAndWait(play, sol), 'solved', 'Play: the known solution solves the edited level');
    await play.close();
    // Watch the model: the same file in the model's view; its first placement is the native
    // agent's on the exported file (seed 0, default parameters).
    const [watch] = await Promise.all([env.context.waitForEvent('page'), page.click('#studio-watch')]);
    await waitReady(watch);
    assert.ok(await watch.isVisible('#watch'), 'watch mode opened');
    await watch.waitForSelector('#watch-panel[data-state="idle"]', { timeout: 30000 });
    await configure(watch, { model: 'ssup', seed: 0 });
    await watch.click('#watch-start');
    await watch.waitForFunction(() => window.vtools.watch.attempts().length >= 1, null, { timeout: 120000, polling: 100 });
    const first = (await watch.evaluate(() => window.vtools.watch.attempts()))[0];
    const nativeFirst = agentLines.map((l) => JSON.parse(l)).find((e) => e.event === 'action');
    assert.deepEqual([first.tool, first.x, first.y], [nativeFirst.tool, nativeFirst.x, nativeFirst.y], 'Watch: the model placed a tool, as vtools agent does');
    await watch.close();

    // Free play on the exported file (?levelUrl=, from the page's server) and the experiment
    // with the file in its levels list: each loads it and the known solution solves.
    await env.context.route('**/study/Shelf.json', (r) => r.fulfill({ contentType: 'application/json', body: text }));
    await env.context.route('**/shelf-config.json', (r) => r.fulfill({ contentType: 'application/json',
      body: JSON.stringify({ levels: [{ url: 'study/Shelf.json' }], shuffle: false, intro: null }) }));
    const free = await env.context.newPage();
    await free.goto(`${env.base}?levelUrl=study/Shelf.json`);
    await waitReady(free);
    assert.equal(await free.getAttribute('#scene', 'data-level'), 'Shelf');
    assert.equal(await free.textContent('#goal-text'), doc.sucText);
    assert.equal(await placeAndWait(free, sol), 'solved', 'free play: solved');
    await free.close();
    const study = await env.context.newPage();
    await study.goto(`${env.base}?experiment=1&config=shelf-config.json&participant=shelf-p1`);
    await waitReady(study);
    await study.click('#consent-yes');
    await study.click('#instructions-start');
    await study.waitForSelector('#progress[data-order="1"]');
    assert.equal(await study.getAttribute('#scene', 'data-level'), 'Shelf');
    assert.equal(await placeAndWait(study, sol), 'solved', 'experiment: solved');
    const logged = await study.evaluate(() => window.vtools.rows());
    assert.deepEqual(logged.map((r) => [r.Trial, r.Tool, r.SuccessPlace]), [['Shelf', sol.tool, true]]);
    await study.close();
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

test('an invalid edit is shown, highlighted and blocks export; paste and undo restore it', async () => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1&level=Basic');
    await clickAt(page, 100, 215);
    assert.equal(await selected(page), 'Ball');
    await page.fill('#studio-props [data-key="radius"]', '0');
    await page.press('#studio-props [data-key="radius"]', 'Enter');
    await settle(page);
    assert.equal(await valid(page), 'invalid');
    assert.equal(await page.textContent('#studio-error'), 'Basic.json: world.objects.Ball.radius: radius must be positive, got 0');
    assert.equal(await page.isDisabled('#studio-export'), true);
    assert.equal(await page.isDisabled('#studio-play'), true);
    assert.equal(await page.isDisabled('#studio-map-run'), true);
    assert.ok(await page.$('#studio-list li.invalid[data-name="Ball"]'), 'the object is marked in the list');
    assert.ok(await page.$('#studio-props .field.invalid [data-key="radius"]'), 'the field is marked');
    let downloaded = false;
    page.on('download', () => { downloaded = true; });
    await page.evaluate(() => window.vtools.studio.exportFile());
    await page.waitForTimeout(300);
    assert.equal(downloaded, false, 'nothing invalid is exported');
    await page.screenshot({ path: path.join(OUT, 'invalid.png') });
    // A goal condition naming a deleted object: the parser's message, on the goal fields.
    await page.keyboard.press('Control+z');
    await settle(page);
    assert.equal(await valid(page), 'valid');
    await clickAt(page, 352, 50);
    assert.equal(await selected(page), 'Goal');
    await page.keyboard.press('Delete');
    await settle(page);
    assert.match(await page.textContent('#studio-error'), /world\.gcond\.goal: names 'Goal', which is not an object of this level/);
    assert.ok(await page.$('[data-scope="gcond"] .field.invalid'), 'the goal field is marked');
    // A non-convex polygon typed as JSON.
    await page.keyboard.press('Control+z');
    await clickAt(page, 150, 100);
    assert.equal(await selected(page), 'Table');
    await page.fill('#studio-props [data-key="vertices"]', '[[0, 0], [0, 200], [150, 50], [300, 200], [300, 0]]');
    await page.press('#studio-props [data-key="vertices"]', 'Tab');
    await settle(page);
    assert.match(await page.textContent('#studio-error'), /world\.objects\.Table\.vertices/);
    // Paste a file: the dialog loads it (and the error is gone).
    const basic = execFileSync('cat', [path.join(REPO, 'levels/original/Basic.json')], { encoding: 'utf8' });
    await page.click('#studio-paste');
    await page.fill('#studio-paste-text', basic);
    await page.click('#studio-paste-ok');
    await settle(page);
    assert.equal(await valid(page), 'valid');
    assert.equal(await page.evaluate(() => window.vtools.studio.text()), basic);
    // Drag and drop of a file.
    const dt = await page.evaluateHandle((text) => {
      const d = new DataTransfer();
      d.items.add(new File([text], 'Dropped.json', { type: 'application/json' }));
      return d;
    }, basic.replace('"radius": 15', '"radius": 20'));
    await page.dispatchEvent('#studio', 'drop', { dataTransfer: dt });
    await page.waitForFunction(() => window.vtools.studio.file === 'Dropped.json');
    assert.equal((await obj(page, 'Ball')).radius, 20);
    // A tool edited on the scene: obj3 (a bar 80 x 10, its placement point at the centre),
    // widened by its corner without snapping (G), then undone.
    await page.click('[data-edit-tool="obj3"]');
    assert.equal(await selected(page), 'obj3');
    await page.focus('#studio-canvas');
    await page.keyboard.press('g');
    await drag(page, [340, 305], [360, 305]);
    assert.deepEqual(await page.evaluate(() => window.vtools.studio.doc.tools.obj3), [[[-40, -5], [-40, 5], [60, 5], [60, -5]]]);
    await settle(page);
    assert.equal(await valid(page), 'valid');
    await page.keyboard.press('Control+z');
    assert.deepEqual(await page.evaluate(() => window.vtools.studio.doc.tools.obj3), [[[-40, -5], [-40, 5], [40, 5], [40, -5]]]);
    await page.keyboard.press('g');
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

test('Export, Play, Watch and the map validate an edit the click itself commits', async () => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1&level=Basic');
    await clickAt(page, 100, 215);
    assert.equal(await selected(page), 'Ball');
    let downloads = 0, tabs = 0;
    page.on('download', () => { downloads++; });
    env.context.on('page', () => { tabs++; });
    // Typed but not committed: the click on Export blurs the field, whose change event edits
    // the document just before the click; no frame has validated that edit yet.
    await page.fill('#studio-props [data-key="radius"]', '0');
    await page.click('#studio-export');
    await page.waitForTimeout(300);
    assert.equal((await obj(page, 'Ball')).radius, 0, 'the blur committed the value');
    assert.equal(downloads, 0, 'nothing invalid is exported');
    assert.equal(await valid(page), 'invalid');
    assert.equal(await page.textContent('#studio-error'), 'Basic.json: world.objects.Ball.radius: radius must be positive, got 0');
    assert.match(await page.textContent('#studio-flash'), /invalid/);
    // The edit and the click in one task, so that no frame can come between them (the click
    // above may or may not get one): each button must validate first.
    for (const id of ['studio-export', 'studio-play', 'studio-watch', 'studio-map-run']) {
      await page.keyboard.press('Control+z');
      await settle(page);
      assert.equal(await valid(page), 'valid', `${id}: undone`);
      const r = await page.evaluate((id) => {
        const s = window.vtools.studio;
        const input = document.querySelector('#studio-props [data-key="radius"]');
        input.value = '0';
        input.dispatchEvent(new Event('change'));
        const before = s.validation.ok;
        document.getElementById(id).click();
        return { before, after: s.validation.ok, radius: s.doc.world.objects.Ball.radius, job: !!s.job, map: !!s.map };
      }, id);
      assert.deepEqual(r, { before: true, after: false, radius: 0, job: false, map: false }, id);
      assert.equal(await page.textContent('#studio-error'), 'Basic.json: world.objects.Ball.radius: radius must be positive, got 0', id);
    }
    await page.waitForTimeout(300);
    assert.equal(downloads, 0, 'no download');
    assert.equal(tabs, 0, 'no Play or Watch tab');
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

/** The RGB of the studio canvas' backing-store pixel under world point (x, y). */
async function studioPixel(page, x, y) {
  return page.evaluate(([x, y]) => {
    const c = document.getElementById('studio-canvas');
    const s = window.vtools.studio.scene;
    const px = Math.min(c.width - 1, Math.floor((x * c.width) / s.width)), py = Math.min(c.height - 1, Math.floor(((s.height - y) * c.height) / s.height));
    return Array.from(c.getContext('2d').getImageData(px, py, 1, 1).data.slice(0, 3));
  }, [x, y]);
}
/** Near the warnings' amber (#d97000; the selection's box is #f0a81c, the error's red #d3261d). */
const amber = ([r, g, b]) => Math.abs(r - 0xd9) < 25 && Math.abs(g - 0x70) < 25 && b < 40;
/** Waits until the page has drawn its latest change. */
const drawn = (page) => page.waitForFunction(() => !window.vtools.studio.docChanged && !window.vtools.studio.dirty, null, { polling: 'raf' });
const warnings = (page) => page.$$eval('#studio-warnings li', (ls) => ls.map((l) => ({ ...l.dataset, text: l.firstChild.textContent })));

test('warnings name their object and field and are highlighted in amber', async () => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1');
    await settle(page);
    assert.deepEqual(await warnings(page), []);
    // An object outside the scene: the ball moved to x = -100 through the panel.
    await clickAt(page, 100, 400);
    assert.equal(await selected(page), 'Ball');
    const edge = await studioPixel(page, 1, 400);
    assert.ok(!amber(edge), `the left edge before: ${edge}`);
    await page.fill('#studio-props [data-key="x"]', '-100');
    await page.press('#studio-props [data-key="x"]', 'Enter');
    await settle(page);
    assert.equal(await valid(page), 'valid', 'a warning does not block');
    assert.deepEqual(await warnings(page), [{ kind: 'object', name: 'Ball', field: 'position', text: 'Ball is outside the scene.' }]);
    assert.deepEqual(await page.$$eval('#studio-list li.warning', (ls) => ls.map((l) => l.dataset.name)), ['Ball'], 'marked in the list');
    assert.equal(await page.$('#studio-list li.invalid'), null, 'not as an error');
    assert.ok(await page.$('#studio-props .field.warning [data-key="position"]'), 'the position field is marked');
    assert.ok(await page.$('#studio-props .field.warning [data-key="x"]'), 'the x field is marked');
    assert.equal(await page.$('#studio-props .field.warning [data-key="radius"]'), null, 'the radius is not to blame');
    await drawn(page);
    const band = await studioPixel(page, 1, 400);
    assert.ok(amber(band), `an amber band on the scene's left edge, level with the ball: ${band}`);
    assert.ok(!amber(await studioPixel(page, 1, 200)), 'only there');
    await page.screenshot({ path: path.join(OUT, 'warning-outside.png') });
    await page.evaluate(() => document.activeElement.blur());
    await page.keyboard.press('Escape');
    assert.equal(await selected(page), null);
    await page.click('#studio-warnings li button');
    assert.equal(await selected(page), 'Ball', 'the warning selects its object');
    await page.keyboard.press('Control+z');
    await settle(page);
    assert.deepEqual(await warnings(page), []);
    assert.equal(await page.$('#studio-list li.warning'), null);

    // A level solved without any tool: the ball over the goal (found by the worker's run).
    await page.fill('#studio-props [data-key="x"]', '505');
    await page.press('#studio-props [data-key="x"]', 'Enter');
    await page.evaluate(() => document.activeElement.blur());
    await page.keyboard.press('Escape');
    await drawn(page);
    const rim = await studioPixel(page, 520, 400);
    assert.ok(!amber(rim), `the ball's rim before: ${rim}`);
    await page.waitForSelector('#studio-warnings li', { timeout: 30000 });
    assert.deepEqual(await warnings(page), [{ kind: 'object', name: 'Ball', field: '',
      text: 'The level is solved without placing any tool (Ball reaches Goal by itself).' }]);
    assert.deepEqual(await page.$$eval('#studio-list li.warning', (ls) => ls.map((l) => l.dataset.name)), ['Ball']);
    await drawn(page);
    const rim2 = await studioPixel(page, 520, 400);
    assert.ok(amber(rim2), `an amber outline on the ball: ${rim2}`);
    await page.screenshot({ path: path.join(OUT, 'warning-notool.png') });
    assert.equal(await valid(page), 'valid');
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

test('every kind of object is added, resized, rotated, duplicated and deleted through the UI', async () => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1');
    const names0 = await page.evaluate(() => Object.keys(window.vtools.studio.doc.world.objects));
    const snap = (v) => Math.round(v / 10) * 10;
    for (const [btn, kind, type] of [['ball', 'object', 'Ball'], ['poly', 'object', 'Poly'], ['compound', 'object', 'Compound'],
      ['container', 'object', 'Container'], ['goal', 'object', 'Goal'], ['block', 'block', undefined]]) {
      await page.click(`#studio-add-${btn}`);
      const name = await selected(page);
      const item = (n = name) => page.evaluate(([k, n]) => structuredClone(window.vtools.studio.item({ kind: k, name: n }) ?? null), [kind, n]);
      const handles = (n = name) => page.evaluate(([k, n]) => {
        const s = window.vtools.studio;
        return s.handles(s.item({ kind: k, name: n }));
      }, [kind, n]);
      const box = async (n) => { const h = (await handles(n))[0]; return [h.x, h.y, h.ax, h.ay]; };
      const o0 = await item();
      assert.ok(o0, `${btn}: added as ${name}`);
      assert.equal(o0.type, type, name);
      await settle(page);
      assert.equal(await valid(page), 'valid', `${name}: valid as added`);
      // Resize by the top-right corner, 22 px up and right: it snaps to the grid.
      const [x0, y0, x1, y1] = await box();
      await drag(page, [x1, y1], [x1 + 22, y1 + 22]);
      const o1 = await item();
      if (type === 'Ball') {
        assert.deepEqual([o1.position, o1.radius], [o0.position, snap(o0.radius + 22)], `${name}: the radius`);
      } else {
        assert.deepEqual(await box(), [x0, y0, snap(x1 + 22), snap(y1 + 22)], `${name}: resized from the opposite corner`);
      }
      // Rotate by the round handle (balls have none: a circle's rotation is not in the schema).
      const rot = (await handles()).find((h) => h.kind === 'rotate');
      if (type === 'Ball') assert.equal(rot, undefined, 'no rotate handle on a ball');
      else {
        await drag(page, [rot.x, rot.y], [rot.x - 40, rot.y - 2]);
        assert.notDeepEqual(await item(), o1, `${name}: rotated`);
      }
      await settle(page);
      assert.equal(await valid(page), 'valid', `${name}: valid after resize and rotation`);
      // Duplicate (Ctrl+D): a copy 10 px right and down, selected.
      const o2 = await item();
      const b2 = await box();
      await page.keyboard.press('Control+d');
      const copy = await selected(page);
      assert.notEqual(copy, name, `${name}: the copy has a name of its own`);
      assert.deepEqual(await item(), o2, `${name}: the original is unchanged`);
      const c = await item(copy);
      assert.equal(c.type, type);
      const bc = await box(copy), want = [b2[0] + 10, b2[1] - 10, b2[2] + 10, b2[3] - 10];
      assert.ok(bc.every((v, i) => Math.abs(v - want[i]) < 0.011), `${copy}: offset by (10, -10): ${bc} vs ${want}`);
      // Delete: the copy, then the original (picked in the list).
      await page.keyboard.press('Delete');
      assert.equal(await item(copy), null, `${copy}: deleted`);
      assert.equal(await selected(page), null);
      await page.click(`#studio-list li[data-kind="${kind}"][data-name="${name}"] button`);
      assert.equal(await selected(page), name);
      await page.keyboard.press('Delete');
      assert.equal(await item(), null, `${name}: deleted`);
      assert.deepEqual(await page.evaluate(() => [Object.keys(window.vtools.studio.doc.world.objects), Object.keys(window.vtools.studio.doc.world.blocks)]),
        [names0, []], `after ${name}: the level as it started`);
    }
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

test('snapping moves in whole grid steps; without it, to the exact pixel', async () => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1');
    assert.equal(await page.isChecked('#studio-snap'), true, 'snap is on by default');
    // The first drag also selects the ball: the panel it reveals must not move the canvas
    // under the pointer (it did, by about 4 px, when selecting scrolled at once).
    assert.equal(await selected(page), null);
    await drag(page, [100, 400], [113, 407]);
    assert.equal(await selected(page), 'Ball');
    assert.deepEqual((await obj(page, 'Ball')).position, [110, 410], 'snap on: whole 10 px steps');
    await page.keyboard.press('Control+z');
    assert.deepEqual((await obj(page, 'Ball')).position, [100, 400]);
    await page.click('#studio-snap');
    assert.equal(await page.evaluate(() => window.vtools.studio.snap), false);
    await drag(page, [100, 400], [113, 407]);
    assert.deepEqual((await obj(page, 'Ball')).position, [113, 407], 'snap off: the exact pixel');
    assert.deepEqual(env.errors.map(String), []);
  } finally {
    await env.close();
  }
});

test('every shipped level round-trips through the editor with the same simulation digests', async (t) => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  const dir = path.join(OUT, 'roundtrip');
  await mkdir(dir, { recursive: true });
  const known = JSON.parse(await readFile(path.join(REPO, 'tests/fixtures/known_outcomes.json'), 'utf8'));
  try {
    const { page } = env;
    const ids = JSON.parse(execFileSync(nativeVtools(), ['levels', '--json'], { cwd: REPO, encoding: 'utf8' })).map((l) => l.id);
    assert.ok(ids.length >= 32, `${ids.length} levels`);
    let identical = 0;
    const jobs = [];
    for (const id of ids) {
      await open(env, `?edit=1&level=${id}`);
      assert.equal(await valid(page), 'valid', id);
      const file = path.join(dir, `${id}.json`);
      const { name, text } = await exportTo(page, file);
      assert.equal(name, `${id}.json`);
      const original = await page.evaluate((i) => window.vtools.studio.wasm.levelJson(i), id);
      assert.deepEqual(JSON.parse(text), JSON.parse(original), `${id}: the same JSON value`);
      if (text === original.trimEnd()) identical++;
      for (const k of known.filter((k) => k.level === id)) {
        jobs.push(async () => {
          const [a, b] = await Promise.all([nativeRun(id, k.tool, k.x, k.y), nativeRun(file, k.tool, k.x, k.y)]);
          return { id, k, a, b };
        });
      }
    }
    const runs = await pooled(jobs, 1);
    for (const { id, k, a, b } of runs) {
      assert.equal(b.digest, a.digest, `${id} ${k.tool} (${k.x}, ${k.y}): digest`);
      assert.equal(b.outcome.status === 'solved', k.solved, `${id} ${k.tool} (${k.x}, ${k.y}): known outcome`);
    }
    t.diagnostic(`${ids.length} levels round-trip; ${identical} byte-identical to the shipped file; ${runs.length} known placements with equal digests`);
    report.roundtrip = { levels: ids.length, byteIdentical: identical, placements: runs.length };
  } finally {
    await env.close();
  }
});

test('the solution map of Basic at 10 px equals vtools grid on the exported file, in under 60 s', async (t) => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?edit=1&level=Basic');
    // The CLI reads the file the studio exports (its id, Basic, is the file name's).
    await mkdir(OUT, { recursive: true });
    const file = path.join(OUT, 'Basic.json');
    const { name } = await exportTo(page, file);
    assert.equal(name, 'Basic.json');
    const nativeP = execFileP(nativeVtools(), ['grid', file, '--json', '--points', path.join(OUT, 'grid-Basic.csv')], { cwd: REPO, maxBuffer: 1 << 26 });
    // The CLI first (the machine has 2 cores: timing the page while it runs would halve them).
    const { stdout } = await nativeP;
    const nat = JSON.parse(stdout.trim().split('\n').at(-1)).levels.Basic;
    const workers = await page.inputValue('#studio-map-workers');
    const map = await runMap(page, 10);
    await page.click('#studio-map-layers [data-layer="obj1"]');
    await page.waitForTimeout(100);
    await page.screenshot({ path: path.join(OUT, 'heatmap-basic-obj1.png') });
    await page.click('#studio-map-layers [data-layer="all"]');
    await page.waitForTimeout(100);
    await page.screenshot({ path: path.join(OUT, 'heatmap-basic.png') });
    for (const tool of Object.keys(nat)) {
      assert.equal(map.summary[tool].valid, nat[tool].valid, `${tool}: valid`);
      assert.equal(map.summary[tool].solved, nat[tool].solved, `${tool}: solved`);
      assert.equal(map.summary[tool].p, nat[tool].p, `${tool}: p`);
    }
    // Point for point, against the CLI's --points file.
    const csv = (await readFile(path.join(OUT, 'grid-Basic.csv'), 'utf8')).trim().split('\n').slice(1);
    const at = new Map(csv.map((l) => {
      const [, tool, x, y, v, s] = l.split(',');
      return [`${tool} ${x} ${y}`, v === 'true' ? (s === 'true' ? 2 : 1) : 0];
    }));
    let diff = 0;
    for (const tool of Object.keys(nat)) {
      for (let i = 0; i < map.n; i++) if (at.get(`${tool} ${map.xy[2 * i]} ${map.xy[2 * i + 1]}`) !== map.results[tool][i]) diff++;
    }
    assert.equal(at.size, map.n * 3);
    assert.equal(diff, 0, 'every point as vtools grid --points');
    t.diagnostic(`Basic at 10 px: ${(map.ms / 1000).toFixed(1)} s with ${workers} workers; ${JSON.stringify(map.summary)}`);
    report.mapBasic = { step: 10, workers: Number(workers), seconds: map.ms / 1000, summary: map.summary, native: nat };
    assert.ok(map.ms < 60000, `the map took ${(map.ms / 1000).toFixed(1)} s`);
    // Cancel stops a map half way.
    await page.fill('#studio-map-step', '10');
    await page.click('#studio-map-run');
    await page.waitForFunction(() => window.vtools.studio.map?.done > 0);
    await page.click('#studio-map-cancel');
    assert.equal(await page.getAttribute('#studio-map', 'data-state'), 'cancelled');
    assert.equal(await page.isDisabled('#studio-map-run'), false);
  } finally {
    await env.close();
  }
});

test('frame times while dragging on the largest level', async (t) => {
  const env = await launch({ viewport: { width: 1280, height: 900 } });
  try {
    const { page } = env;
    const sizes = await (async () => {
      await open(env, '?edit=1');
      return page.evaluate(() => window.vtools.studio.wasm.levels().map((l) => [l.id, window.vtools.studio.wasm.levelJson(l.id).length]));
    })();
    const [largest] = sizes.sort((a, b) => b[1] - a[1])[0];
    await open(env, `?edit=1&level=${largest}`);
    // The object with the most vertices (the most work to draw and validate).
    const target = await page.evaluate(() => {
      const s = window.vtools.studio;
      let best = null;
      for (const [name, o] of Object.entries(s.doc.world.objects)) {
        if (name.startsWith('_')) continue;
        const n = JSON.stringify(o).length;
        if (!best || n > best.n) best = { name, n };
      }
      s.select({ kind: 'object', name: best.name });
      // Grab it on one of its own shapes, as far as possible from its handles (a press near a
      // corner, the rotate knob or a vertex scales, turns or reshapes it instead of moving it).
      const o = s.scene.objects.find((x) => x.name === best.name);
      const handles = s.handles(s.item());
      let grab = null;
      for (const sh of o.shapes) {
        const q = sh.type === 'circle' ? { x: sh.center[0], y: sh.center[1] }
          : { x: sh.points.reduce((a, v) => a + v[0], 0) / sh.points.length, y: sh.points.reduce((a, v) => a + v[1], 0) / sh.points.length };
        if (s.hit(q)?.name !== best.name) continue;
        const clear = Math.min(...handles.map((h) => Math.max(Math.abs(h.x - q.x), Math.abs(h.y - q.y))));
        if (!grab || clear > grab.clear) grab = { ...q, clear };
      }
      return { name: best.name, grab };
    });
    assert.ok(target.grab, `${target.name} has a shape the studio's hit test finds`);
    const start = target.grab;
    await page.evaluate(() => { window.vtools.studio.stats.work.length = 0; window.vtools.studio.stats.intervals.length = 0; });
    const a = await w2c(page, start.x, start.y);
    await page.mouse.move(a.x, a.y);
    const before = await page.evaluate(() => JSON.stringify(window.vtools.studio.item()));
    await page.mouse.down();
    assert.equal(await page.getAttribute('#studio-canvas', 'data-drag'), 'move', 'the press grabs the object to move it');
    const intervalsP = frameIntervals(page, 2000);
    const t0 = Date.now();
    for (let i = 0; Date.now() - t0 < 2000; i++) {
      const dx = 60 * Math.sin(i / 10), dy = 40 * Math.cos(i / 13);
      await page.mouse.move(a.x + dx, a.y + dy);
    }
    // Back to the start, so the second drag grabs the object at the same point.
    await page.mouse.move(a.x, a.y);
    await page.mouse.up();
    assert.equal(await page.evaluate(() => JSON.stringify(window.vtools.studio.item())), before, 'the drag back to the start puts the object back');
    const intervals = await intervalsP;
    const work = await page.evaluate(() => window.vtools.studio.stats.work.slice());
    const r = { level: largest, object: target.name, ...dragStats(intervals, work) };
    t.diagnostic(`drag on ${largest} (${target.name}): frame interval p50 ${r.intervalP50.toFixed(1)} ms, p95 ${r.intervalP95.toFixed(1)} ms; ` +
      `page work per frame p50 ${r.workP50.toFixed(2)} ms, p95 ${r.workP95.toFixed(2)} ms (${r.workFrames} frames)`);
    report.drag = r;
    assert.ok(r.workFrames > 20, `the drag redrew ${r.workFrames} frames`);
    // A regression bound, not the 20 ms target: on a 2-core machine the p95 of ~35 frames
    // swings from 13 to 34 ms between identical runs (the README gives the measurements).
    assert.ok(r.workP95 < 50, `page work p95 ${r.workP95.toFixed(2)} ms`);
    assert.ok(r.intervalP50 < 20, `median frame interval ${r.intervalP50.toFixed(1)} ms`);

    // The target's measurement: the same drag driven from inside the page, one pointer move per
    // animation frame for 4 s (~240 frames). Playwright's moves above cross a process boundary
    // each and ~35 reach the page in 2 s; on 2 cores the harness, the browser process and the
    // renderer then compete, and that contention, not the page, sets the p95 of so few frames.
    const inPage = await page.evaluate(async ([{ x: cx, y: cy }, ms]) => {
      const s = window.vtools.studio;
      const c = document.getElementById('studio-canvas');
      const ev = (type, x, y) => c.dispatchEvent(new PointerEvent(type, {
        clientX: x, clientY: y, isPrimary: true, pointerId: 1, pointerType: 'mouse', bubbles: true, button: 0, buttons: type === 'pointerup' ? 0 : 1,
      }));
      const before = JSON.stringify(s.item());
      ev('pointerdown', cx, cy);
      const kind = s.op?.kind;
      let invalidFrames = 0;
      s.stats.work.length = 0;
      const intervals = [];
      await new Promise((done) => {
        let last = null, i = 0;
        const t0 = performance.now();
        const step = (now) => {
          if (last != null) intervals.push(now - last);
          last = now;
          if (now - t0 > ms) return done();
          i++;
          ev('pointermove', cx + 60 * Math.sin(i / 10), cy + 40 * Math.cos(i / 13));
          if (!s.validation.ok) invalidFrames++;
          requestAnimationFrame(step);
        };
        requestAnimationFrame(step);
      });
      const work = s.stats.work.slice();
      const during = JSON.stringify(s.item());
      ev('pointermove', cx, cy);
      ev('pointerup', cx, cy);
      return { intervals, work, kind, invalidFrames, movedObject: during !== before, back: JSON.stringify(s.item()) === before, valid: s.validation.ok, error: s.validation.text };
    }, [a, 4000]);
    const q = dragStats(inPage.intervals, inPage.work);
    t.diagnostic(`in-page drag on ${largest} (${target.name}), ${q.frames} frames: frame interval p50 ${q.intervalP50.toFixed(1)} ms, ` +
      `p95 ${q.intervalP95.toFixed(1)} ms, max ${q.intervalMax.toFixed(1)} ms; page work per frame p50 ${q.workP50.toFixed(2)} ms, ` +
      `p95 ${q.workP95.toFixed(2)} ms, max ${q.workMax.toFixed(2)} ms (${q.workFrames} frames)`);
    report.dragInPage = q;
    assert.equal(inPage.kind, 'move', 'the in-page press grabs the object to move it');
    assert.ok(inPage.movedObject, 'the in-page drag moved the object');
    assert.ok(inPage.back, 'the move back to the start puts the object back');
    assert.equal(inPage.invalidFrames, 0, 'moving an object keeps the level valid on every frame');
    assert.ok(inPage.valid, `the level is valid after the drag: ${inPage.error}`);
    assert.ok(q.workFrames > 150, `the in-page drag redrew ${q.workFrames} frames`);
    assert.ok(q.workP95 < 20, `page work p95 ${q.workP95.toFixed(2)} ms over ${q.workFrames} frames`);
    assert.ok(q.intervalP95 < 20, `frame interval p95 ${q.intervalP95.toFixed(1)} ms over ${q.frames} frames`);
    await artifact('studio/report.json', JSON.stringify(report, null, 1));
  } finally {
    await env.close();
  }
});
