// The jsPsych plugin (web/jspsych-vtools.js) and its example study (web/jspsych-example.html):
// the example timeline played by clicks, its jsPsych data (summary fields and rows) against
// `vtools replay` of the same placements and against what the page showed; JATOS; a reload
// mid-trial; and the heap over a timeline of 30 trials.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import { launch, nativeReplay, nativeRun, artifact } from './helpers.mjs';
import { VirtualToolsPlugin, ParameterType, placementsCSV, placementRows, parseCSV } from '../../web/jspsych-vtools.js';
import { ROW_COLUMNS } from '../../web/log.js';

const EXAMPLE = 'jspsych-example.html';

/** Client (CSS px) coordinates of a world point on the trial's canvas. */
async function worldToClient(page, x, y) {
  return page.evaluate(([x, y]) => {
    const c = document.querySelector('.vtools-trial canvas.vtools-scene');
    const r = c.getBoundingClientRect();
    const w = Number(c.dataset.sceneWidth), h = Number(c.dataset.sceneHeight);
    return { x: r.left + (x * r.width) / w, y: r.top + ((h - y) * r.height) / h };
  }, [x, y]);
}

async function clickWorld(page, x, y) {
  const p = await worldToClient(page, x, y);
  await page.mouse.move(p.x, p.y);
  await page.mouse.down();
  await page.mouse.up();
}

const phase = (page) => page.getAttribute('.vtools-trial .vtools-stage', 'data-phase');

// Locators, not page.waitForSelector: an ElementHandle would keep a finished trial's detached
// elements (and through their listeners the trial's player) alive for the heap check.
async function waitLevel(page, level) {
  await page.locator(`.vtools-trial canvas.vtools-scene[data-level="${level}"]`).waitFor({ state: 'attached', timeout: 30000 });
}

/** Selects `tool` in the trial's palette (a click on the selected tool would deselect it). */
async function selectTool(page, tool) {
  const sel = `.vtools-trial button.tool[data-tool="${tool}"]`;
  if ((await page.getAttribute(sel, 'aria-pressed')) !== 'true') await page.click(sel);
  await page.locator(`${sel}[aria-pressed="true"]`).waitFor();
}

/** Places `tool` at (x, y) and waits for the run's end: the outcome the page showed. */
async function placeAndWatch(page, tool, x, y) {
  await selectTool(page, tool);
  await clickWorld(page, x, y);
  await page.waitForFunction(() => {
    const ph = document.querySelector('.vtools-trial .vtools-stage')?.dataset.phase;
    return ph === 'solved' || ph === 'failed';
  }, null, { timeout: 60000, polling: 'raf' });
  return phase(page);
}

const dataValues = (page) => page.evaluate(() => window.jsPsych.data.get().values());
const trialCount = (page) => page.evaluate(() => window.jsPsych.data.get().count());

async function waitTrials(page, n) {
  await page.waitForFunction((k) => window.jsPsych?.data.get().count() >= k, n, { timeout: 30000 });
}

/** Waits until `n` Virtual Tools trials have finished. */
async function waitLevels(page, n) {
  await page.waitForFunction((k) => window.jsPsych?.data.get().filter({ trial_type: 'virtual-tools' }).count() >= k, n,
    { timeout: 30000 });
}

async function passInstructions(page) {
  for (let i = 0; i < 3; i++) {
    await page.waitForSelector('#jspsych-instructions-next');
    await page.click('#jspsych-instructions-next');
  }
}

function cspWatch(page) {
  const violations = [];
  page.on('console', (m) => {
    if (m.type() === 'error' && /Content Security Policy/.test(m.text())) violations.push(m.text().slice(0, 200));
  });
  return violations;
}

test('the plugin declares every parameter with a type and a default, in jsPsych 8\'s ParameterType', async () => {
  const { parameters, data, name, version } = VirtualToolsPlugin.info;
  assert.equal(name, 'virtual-tools');
  assert.match(version, /^\d+\.\d+\.\d+$/);
  for (const p of ['level', 'level_json', 'level_url', 'time_limit_s', 'max_placements', 'end_on_solve', 'show_success',
    'scale', 'speed', 'participant_id']) {
    assert.ok(parameters[p], `parameter ${p}`);
  }
  for (const [k, p] of Object.entries(parameters)) {
    assert.ok(Object.values(ParameterType).includes(p.type), `${k}: a ParameterType`);
    assert.ok('default' in p, `${k}: has a default`);
  }
  for (const f of ['level', 'solved', 'placements', 'rt', 'time_to_solve', 'rows']) assert.ok(data[f], `data field ${f}`);
  // The local copy of the enum is jsPsych's own.
  const env = await launch();
  try {
    await env.page.goto(env.base + 'vendor/node_modules/jspsych/css/jspsych.css');
    await env.page.addScriptTag({ url: env.base + 'vendor/node_modules/jspsych/dist/index.browser.min.js' });
    const real = await env.page.evaluate(() => Object.fromEntries(Object.entries(window.jsPsychModule.ParameterType)
      .filter(([k]) => Number.isNaN(Number(k)))));
    assert.deepEqual(real, { ...ParameterType });
    const version8 = await readFile(new URL('../../web/vendor/node_modules/jspsych/package.json', import.meta.url), 'utf8');
    assert.match(JSON.parse(version8).version, /^8\./, 'jsPsych 8 is installed');
  } finally {
    await env.close();
  }
});

test('the example timeline by clicks: its jsPsych data agree with the page and with vtools replay', async (t) => {
  const env = await launch();
  const { page, base } = env;
  const csp = cspWatch(page);
  const shown = []; // [level, outcome the page showed]
  try {
    await page.goto(`${base}${EXAMPLE}?participant=P-js-1&STUDY_ID=S-js&SESSION_ID=X-js&speed=10&time_limit_s=3&scale=1`);
    await passInstructions(page);

    // Intro: the obvious placement solves it; the trial ends by itself.
    await waitLevel(page, 'Intro');
    assert.equal(await page.isHidden('.vtools-next'), true, 'no Next before the time limit');
    shown.push(['Intro', await placeAndWatch(page, 'obj2', 60, 540)]);
    assert.equal(await page.isVisible('.vtools-trial .banner.success'), true, 'Success! is shown');
    await page.waitForSelector('#jspsych-html-button-response-btngroup button');
    await page.click('#jspsych-html-button-response-btngroup button');

    // Level 1 (Basic): a miss, then a recorded solution.
    await waitLevel(page, 'Basic');
    shown.push(['Basic', await placeAndWatch(page, 'obj1', 300, 560)]);
    await page.waitForFunction(() => document.querySelector('.vtools-stage')?.dataset.phase === 'idle');
    shown.push(['Basic', await placeAndWatch(page, 'obj2', 82, 416)]);

    // Level 2 (Catapult): a miss, then left with Next once the limit has passed.
    await waitLevel(page, 'Catapult');
    shown.push(['Catapult', await placeAndWatch(page, 'obj1', 300, 500)]);
    assert.equal(await page.isHidden('.vtools-next'), true, 'no Next before the time limit (the miss took < 3 s)');
    await page.waitForSelector('.vtools-next[data-unlocked="true"]', { timeout: 10000 });
    await page.click('.vtools-next');

    // Level 3 (Launch_A): after the limit, a placement and Next while it is still running.
    await waitLevel(page, 'Launch_A');
    await page.waitForSelector('.vtools-next[data-unlocked="true"]', { timeout: 10000 });
    await selectTool(page, 'obj2');
    await clickWorld(page, 42, 555);
    assert.equal(await phase(page), 'running');
    shown.push(['Launch_A', 'left']);
    await page.click('.vtools-next');

    // The survey question, then the finish page.
    await page.waitForSelector('#jspsych-survey-multi-choice-response-0-3');
    await page.click('#jspsych-survey-multi-choice-response-0-3');
    await page.click('#jspsych-survey-multi-choice-next');
    await page.waitForSelector('#vtools-finish[data-saved="yes"]');

    const values = await dataValues(page);
    assert.deepEqual(values.map((v) => v.trial_type), ['instructions', 'virtual-tools', 'html-button-response',
      'virtual-tools', 'virtual-tools', 'virtual-tools', 'survey-multi-choice']);
    assert.deepEqual(values.at(-1).response, { difficulty: 'Hard' });
    const vt = values.filter((v) => v.trial_type === 'virtual-tools');
    assert.deepEqual(vt.map((v) => v.level), ['Intro', 'Basic', 'Catapult', 'Launch_A']);
    assert.deepEqual(vt.map((v) => v.solved), [true, true, false, false]);
    assert.deepEqual(vt.map((v) => v.placements), [1, 2, 1, 1]);
    assert.deepEqual(vt.map((v) => v.ended_by), ['solved', 'solved', 'next', 'next']);
    assert.deepEqual(vt.slice(2).map((v) => v.time_limit_reached), [true, true]);
    // (Basic may take longer than the 3 s limit: a miss, the reset, the solution.)
    for (const v of vt) assert.equal(v.time_limit_reached, v.rt >= 3000, `${v.level}: limit reached at 3 s (rt ${v.rt})`);
    assert.deepEqual(vt.map((v) => v.trial_order), [0, 1, 2, 3]);
    for (const v of vt) {
      assert.equal(v.placements, v.rows.length);
      assert.ok(Number.isInteger(v.rt) && v.rt > 0, `rt ${v.rt}`);
      assert.equal(v.participant_id, 'P-js-1');
      if (v.solved) {
        const win = v.rows.find((r) => r.RunEnd === 'solved');
        assert.ok(Number.isInteger(v.time_to_solve) && v.time_to_solve >= win.Time && v.time_to_solve <= v.rt,
          `${v.level}: time_to_solve ${v.time_to_solve} (placed at ${win.Time}, rt ${v.rt})`);
      } else {
        assert.equal(v.time_to_solve, null);
        // Next was pressed as soon as it appeared: at the time limit, not before.
        assert.ok(v.rt >= 3000 && v.rt < 6000, `${v.level}: left after the limit (rt ${v.rt})`);
      }
      v.rows.forEach((r, i) => {
        assert.deepEqual(Object.keys(r), ROW_COLUMNS, 'the published columns, in order');
        assert.equal(r.ID, 'P-js-1');
        assert.equal(r.StudyID, 'S-js');
        assert.equal(r.SessionID, 'X-js');
        assert.equal(r.Mode, 'jspsych');
        assert.equal(r.Trial, v.level);
        assert.equal(r.TrialOrder, v.trial_order);
        assert.equal(r.AttemptNum, i);
        assert.equal(r.SuccessTrial, v.solved, 'SuccessTrial: the level was solved, on every row of it');
        assert.ok(Number.isInteger(r.Time) && r.Time >= 0 && r.Time <= v.rt);
        assert.ok(!Number.isNaN(Date.parse(r.Timestamp)));
      });
    }
    const rows = vt.flatMap((v) => v.rows);
    // What the page showed, placement by placement, is what the rows say.
    assert.deepEqual(rows.map((r) => [r.Trial, r.RunEnd]), shown);
    assert.deepEqual(rows.map((r) => r.SuccessPlace), [true, false, true, false,
      (await nativeRun('Launch_A', 'obj2', rows[4].PosX, rows[4].PosY)) === 'solved']);

    // jsPsych's own CSV carries the rows as JSON, unchanged; the module's exporter flattens it,
    // the data collection and the values to the same CSV of the published schema.
    const jsCsv = await page.evaluate(() => window.jsPsych.data.get().csv());
    const parsed = parseCSV(jsCsv).filter((r) => r.trial_type === 'virtual-tools');
    assert.deepEqual(parsed.map((r) => JSON.parse(r.rows)), vt.map((v) => v.rows));
    const fromCsv = placementsCSV(jsCsv);
    assert.equal(fromCsv, placementsCSV(values));
    assert.equal(fromCsv, placementsCSV(await page.evaluate(() => window.jsPsych.data.get().json())));
    assert.deepEqual(placementRows(jsCsv), rows);
    const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#dl-placements')]);
    const downloaded = await readFile(await dl.path(), 'utf8');
    assert.equal(downloaded, fromCsv, 'the finish page offers the same CSV');
    const [dlJs] = await Promise.all([page.waitForEvent('download'), page.click('#dl-jspsych')]);
    assert.equal(placementsCSV(await readFile(await dlJs.path(), 'utf8')), fromCsv, "jsPsych's saved CSV gives the same rows");
    assert.equal(fromCsv.split('\n')[0], ROW_COLUMNS.join(','));
    await artifact('jspsych/example_jspsych.csv', jsCsv);
    const file = await artifact('jspsych/example_placements.csv', fromCsv);
    const rep = nativeReplay(file);
    t.diagnostic(`vtools replay of the plugin's rows: ${rep.agree}/${rep.total} agree`);
    assert.equal(rep.total, 5);
    assert.equal(rep.agree, rep.total, '100% agreement with the outcomes the page showed');

    // Saved in this browser after every trial.
    const saved = await page.evaluate(() => JSON.parse(localStorage.getItem('vtools-jspsych-example:P-js-1')));
    assert.equal(saved.loads.length, 1);
    assert.deepEqual(saved.loads[0].trials, values);
    assert.ok(saved.loads[0].finished_at);
    assert.deepEqual(await page.evaluate(() => Object.keys(localStorage).filter((k) => k.startsWith('vtools:jspsych:in-progress:'))), [],
      'no journal is left once the trials are over');
    assert.deepEqual(csp, [], 'the Content-Security-Policy allows every local file');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('inside JATOS the example appends one line per trial, retries a failed append, then ends the study', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    await page.addInitScript(() => {
      // A stand-in for jatos.js (3.x API): the 4th append fails once (the next trial's append
      // sends it again); while __jatosDown is set every append fails.
      window.__jatosCalls = [];
      window.__jatosDown = false;
      let n = 0;
      window.jatos = {
        urlQueryParameters: { PROLIFIC_PID: 'jatos-js-3', STUDY_ID: 'jst', SESSION_ID: 'jse' },
        appendResultData(text) {
          n += 1;
          if (n === 4 || window.__jatosDown) return Promise.reject(new Error('the JATOS server is not reachable'));
          window.__jatosCalls.push(['append', text]);
          return new Promise((r) => setTimeout(r, 50));
        },
        endStudy(ok) {
          window.__jatosCalls.push(['end', ok]);
        },
      };
    });
    await page.goto(`${base}${EXAMPLE}?speed=20&time_limit_s=0`);
    await passInstructions(page);
    for (const [i, level] of ['Intro', 'Basic', 'Catapult', 'Launch_A'].entries()) {
      await waitLevel(page, level);
      await page.click('.vtools-next');
      if (i === 0) {
        await page.waitForSelector('#jspsych-html-button-response-btngroup button');
        await page.click('#jspsych-html-button-response-btngroup button');
      }
    }
    await page.click('#jspsych-survey-multi-choice-response-0-1');
    await page.evaluate(() => (window.__jatosDown = true));
    await page.click('#jspsych-survey-multi-choice-next');
    await page.waitForSelector('#vtools-finish[data-saved="failed"]');
    assert.match(await page.textContent('#save-status'), /could not be sent \(the JATOS server is not reachable\)/);
    let calls = await page.evaluate(() => window.__jatosCalls);
    assert.ok(!calls.some((c) => c[0] === 'end'), 'the study does not end before the data are in');
    await page.evaluate(() => (window.__jatosDown = false));
    await page.click('#retry-save');
    await page.waitForSelector('#vtools-finish[data-saved="yes"]');
    calls = await page.evaluate(() => window.__jatosCalls);
    assert.deepEqual(calls.at(-1), ['end', true]);
    const lines = calls.filter((c) => c[0] === 'append').map((c) => JSON.parse(c[1]));
    const values = await dataValues(page);
    assert.deepEqual(lines, values, 'every trial once, in order, none lost by the failed append');
    const vt = lines.filter((l) => l.trial_type === 'virtual-tools');
    assert.deepEqual(vt.map((l) => [l.participant_id, l.study_id, l.session_id]), Array(4).fill(['jatos-js-3', 'jst', 'jse']));
    assert.deepEqual(vt.map((l) => l.ended_by), ['next', 'next', 'next', 'next']);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a reload mid-trial restarts the timeline; finished trials and the cut-off placements are kept', async (t) => {
  const env = await launch();
  const { page, base } = env;
  const url = `${base}${EXAMPLE}?participant=P-reload-2&speed=5&time_limit_s=60&scale=1`;
  const journals = () => page.evaluate(() => Object.keys(localStorage).filter((k) => k.startsWith('vtools:jspsych:in-progress:')));
  try {
    await page.goto(url);
    await passInstructions(page);
    await waitLevel(page, 'Intro');
    assert.equal(await placeAndWatch(page, 'obj2', 60, 540), 'solved');
    await page.click('#jspsych-html-button-response-btngroup button');
    await waitLevel(page, 'Basic');
    assert.equal(await placeAndWatch(page, 'obj1', 300, 560), 'failed');
    await page.waitForFunction(() => document.querySelector('.vtools-stage')?.dataset.phase === 'idle');
    await selectTool(page, 'obj2');
    await clickWorld(page, 82, 416);
    assert.equal(await phase(page), 'running', 'the reload cuts the run off');
    const beforeTrials = await dataValues(page);
    assert.equal((await journals()).length, 1, 'the trial in progress is journalled');
    const firstLoad = await page.evaluate(() => window.jsPsych.data.get().values()[0].load_id);
    await page.reload();

    // What restarts: the timeline, from its first trial, with empty jsPsych data.
    await page.waitForSelector('#jspsych-instructions-next');
    assert.equal(await trialCount(page), 0, 'jsPsych starts with no data');
    assert.deepEqual(await journals(), [], 'the journal was recovered and removed');
    // What is kept: the earlier load's finished trials, and the trial the reload cut off.
    const saved = await page.evaluate(() => JSON.parse(localStorage.getItem('vtools-jspsych-example:P-reload-2')));
    assert.equal(saved.loads.length, 2, 'one entry per page load');
    const [old, now] = saved.loads;
    assert.equal(old.load_id, firstLoad);
    assert.deepEqual(old.trials, beforeTrials);
    assert.deepEqual(old.trials.map((v) => v.trial_type), ['instructions', 'virtual-tools', 'html-button-response']);
    assert.equal(old.interrupted.length, 1);
    const cut = old.interrupted[0];
    assert.equal(cut.trial_type, 'virtual-tools-interrupted');
    assert.equal(cut.level, 'Basic');
    assert.equal(cut.trial_order, 1);
    assert.deepEqual(cut.rows.map((r) => [r.AttemptNum, r.Tool, r.RunEnd]), [[0, 'obj1', 'failed'], [1, 'obj2', 'interrupted']]);
    assert.equal(cut.rows[1].SuccessPlace, (await nativeRun('Basic', 'obj2', cut.rows[1].PosX, cut.rows[1].PosY)) === 'solved',
      'the cut-off run is completed by simulation');
    assert.equal(cut.rows[1].SuccessTrial, false, 'the participant did not see it solved');
    assert.deepEqual(now.trials, []);
    const file = await artifact('jspsych/reload_placements.csv', placementsCSV([...old.trials, ...old.interrupted]));
    const rep = nativeReplay(file);
    t.diagnostic(`replay of the rows kept over the reload: ${rep.agree}/${rep.total} agree`);
    assert.equal(rep.total, 3);
    assert.equal(rep.agree, rep.total);

    // Played again, the level starts from scratch: attempts, clock and trial order.
    await passInstructions(page);
    await waitLevel(page, 'Intro');
    assert.equal(await placeAndWatch(page, 'obj2', 60, 540), 'solved');
    await page.click('#jspsych-html-button-response-btngroup button');
    await waitLevel(page, 'Basic');
    assert.equal(await page.textContent('.vtools-attempt-count'), '0');
    assert.equal(await placeAndWatch(page, 'obj2', 82, 416), 'solved');
    await waitTrials(page, 4);
    const basic = (await dataValues(page))[3];
    assert.equal(basic.level, 'Basic');
    assert.equal(basic.trial_order, 1);
    assert.deepEqual(basic.rows.map((r) => [r.AttemptNum, r.RunEnd]), [[0, 'solved']]);
    assert.ok(basic.rows[0].Time < basic.rt && basic.rt < 30000, 'a fresh clock');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

const PARAM_PAGE = `<!doctype html><html><head><meta charset="utf-8">
<link rel="stylesheet" href="vendor/node_modules/jspsych/css/jspsych.css">
<script src="vendor/node_modules/jspsych/dist/index.browser.min.js"></script>
<script type="module">
import { VirtualToolsPlugin } from './jspsych-vtools.js';
const basic = await (await fetch('param-level.json')).json();
const jsPsych = initJsPsych();
window.jsPsych = jsPsych;
const common = { type: VirtualToolsPlugin, speed: 10, scale: 1, time_limit_s: null };
window.__run = jsPsych.run([
  { ...common, level_url: 'param-level.json', end_on_solve: false, show_success: false, trial_order: 7,
    participant_id: 'param-1', study_id: 'st-1', session_id: 'se-1', next_label: 'Continue' },
  { ...common, level_json: basic, level_id: 'MyBasic', max_placements: 2, auto_reset_ms: 200, participant_id: 'param-1' },
  { ...common, level: 'NoSuchLevel' },
]).then(() => 'finished', (e) => 'rejected: ' + e.message);
</script></head><body></body></html>`;

test('parameters: level_url, level_json, end_on_solve, show_success, max_placements, a bad level; the experiment\'s rows', async () => {
  const env = await launch();
  const { page, base } = env;
  try {
    const basicJson = await readFile(new URL('../../levels/original/Basic.json', import.meta.url), 'utf8');
    await page.route('**/param-level.json', (r) => r.fulfill({ contentType: 'application/json', body: basicJson }));
    await page.route('**/param-timeline.html', (r) => r.fulfill({ contentType: 'text/html', body: PARAM_PAGE }));
    await page.goto(`${base}param-timeline.html`);

    // 1. level_url, end_on_solve false, show_success false: solved, the level locks, Next appears (no time limit).
    await page.locator('.vtools-trial canvas.vtools-scene[data-level]').waitFor({ state: 'attached' });
    const level = await page.getAttribute('.vtools-trial canvas.vtools-scene', 'data-level');
    assert.equal(await page.isHidden('.vtools-next'), true, 'no Next (no time limit), also before the stylesheet is in');
    assert.equal(await placeAndWatch(page, 'obj2', 82, 416), 'solved');
    assert.equal(await page.isVisible('.vtools-trial .banner'), false, 'no Success! banner');
    await page.locator('.vtools-next[data-unlocked="true"]').waitFor();
    assert.equal(await page.textContent('.vtools-next'), 'Continue');
    assert.equal(await page.isDisabled('.vtools-trial button.tool[data-tool="obj1"]'), true, 'a solved level takes no more placements');
    await page.waitForTimeout(300);
    assert.equal(await trialCount(page), 0, 'the trial waits for Next');
    await page.click('.vtools-next');
    await waitTrials(page, 1);

    // 2. level_json with max_placements 2: two misses end the trial.
    await page.locator('.vtools-trial canvas.vtools-scene[data-level]').waitFor({ state: 'attached' });
    assert.equal(await placeAndWatch(page, 'obj1', 300, 560), 'failed');
    await page.waitForFunction(() => document.querySelector('.vtools-stage')?.dataset.phase === 'idle');
    assert.equal(await placeAndWatch(page, 'obj3', 450, 560), 'failed');
    await waitTrials(page, 2);

    // 3. An unknown level stops the timeline with a message naming it.
    assert.match(await page.evaluate(() => window.__run), /rejected: .*'NoSuchLevel' is not a built-in level/);
    assert.match(await page.textContent('.vtools-error'), /NoSuchLevel/);

    const [a, b] = await dataValues(page);
    assert.equal(level, 'param-level', "a level file's id is its name");
    assert.equal(a.level, level);
    assert.equal(b.level, 'MyBasic', 'level_json: level_id');
    assert.ok(b.rows.every((r) => r.Trial === 'MyBasic'));
    assert.deepEqual([a.solved, a.ended_by, a.placements, a.time_limit_reached, a.trial_order], [true, 'next', 1, false, 7]);
    assert.deepEqual([a.rows[0].ID, a.rows[0].StudyID, a.rows[0].SessionID, a.rows[0].TrialOrder, a.rows[0].Trial],
      ['param-1', 'st-1', 'se-1', 7, level]);
    assert.ok(a.time_to_solve > 0 && a.time_to_solve < a.rt);
    assert.deepEqual([b.solved, b.ended_by, b.placements, b.trial_order], [false, 'max_placements', 2, 1]);
    assert.deepEqual(b.rows.map((r) => [r.Tool, r.RunEnd, r.SuccessPlace]), [['obj1', 'failed', false], ['obj3', 'failed', false]]);

    // The experiment mode's row for the same placement: the same columns, types and outcome.
    await page.route('**/cmp-config.json', (r) => r.fulfill({
      contentType: 'application/json', body: JSON.stringify({ levels: ['Basic'], intro: null, shuffle: false, timeLimitS: 60 }),
    }));
    await page.goto(`${base}?experiment=1&config=cmp-config.json&participant=param-1&scale=1&speed=10`);
    await page.locator('#status[data-state="ready"]').waitFor({ state: 'attached' });
    await page.click('#consent-yes');
    await page.click('#instructions-start');
    await page.click('button.tool[data-tool="obj2"]');
    const p = await page.evaluate(() => {
      const r = document.getElementById('scene').getBoundingClientRect();
      return { x: r.left + 82, y: r.top + (600 - 416) };
    });
    await page.mouse.move(p.x, p.y);
    await page.mouse.down();
    await page.mouse.up();
    await page.waitForFunction(() => window.vtools.rows()[0]?.RunEnd === 'solved', null, { timeout: 30000 });
    const [e] = await page.evaluate(() => window.vtools.rows());
    const mine = a.rows[0];
    assert.deepEqual(Object.keys(mine), Object.keys(e), 'the same columns in the same order');
    for (const k of ROW_COLUMNS) assert.equal(typeof mine[k], typeof e[k], `${k}: the same type`);
    for (const k of ['ID', 'AttemptNum', 'Tool', 'SuccessTrial', 'SuccessPlace', 'RunEnd']) assert.equal(mine[k], e[k], k);
    assert.ok(Math.abs(mine.PosX - e.PosX) <= 1 && Math.abs(mine.PosY - e.PosY) <= 1, 'the same spot');
    assert.deepEqual([e.Mode, mine.Mode], ['experiment', 'jspsych']);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

// 30 trials, cycling through three levels; every fifth one ends at its placement cap (a miss
// with max_placements = 1), the others on a solve. Pauses after trial 5 and after trial 30
// let the test measure with nothing of a level on screen.
const HEAP_PAGE = `<!doctype html><html><head><meta charset="utf-8">
<link rel="stylesheet" href="vendor/node_modules/jspsych/css/jspsych.css">
<script src="vendor/node_modules/jspsych/dist/index.browser.min.js"></script>
<script src="vendor/node_modules/@jspsych/plugin-html-button-response/dist/index.browser.min.js"></script>
<script type="module">
import { VirtualToolsPlugin } from './jspsych-vtools.js';
const LEVELS = ['Intro', 'Basic', 'Catapult'];
const jsPsych = initJsPsych();
window.jsPsych = jsPsych;
window.VT = VirtualToolsPlugin;
const pause = (n) => ({ type: jsPsychHtmlButtonResponse, stimulus: '<p id="pause">after ' + n + '</p>', choices: ['Go on'] });
const timeline = [];
for (let i = 0; i < 30; i++) {
  timeline.push({ type: VirtualToolsPlugin, level: LEVELS[i % 3], speed: 50, scale: 1, feedback_duration: 0,
    max_placements: i % 5 === 4 ? 1 : null, participant_id: 'heap' });
  if (i === 4 || i === 29) timeline.push(pause(i + 1));
}
jsPsych.run(timeline);
</script></head><body></body></html>`;

const SOLVE = { Intro: ['obj2', 60, 540], Basic: ['obj2', 82, 416], Catapult: ['obj2', 409, 541] };
const MISS = { Intro: ['obj3', 400, 450], Basic: ['obj1', 300, 560], Catapult: ['obj1', 300, 500] };

test('a timeline of 30 trials frees what each trial made: heap, wasm memory, players, listeners, DOM', async (t) => {
  const env = await launch();
  const { page, base, context } = env;
  try {
    await page.route('**/heap-timeline.html', (r) => r.fulfill({ contentType: 'text/html', body: HEAP_PAGE }));
    await page.goto(`${base}heap-timeline.html`);
    const cdp = await context.newCDPSession(page);
    await cdp.send('HeapProfiler.enable');
    const group = 'vtools-heap';
    const count = async (expr) => {
      // Live objects whose prototype is `expr` (CDP queryObjects runs a full GC first).
      const { result: proto } = await cdp.send('Runtime.evaluate', { expression: expr, awaitPromise: true, objectGroup: group });
      const { objects } = await cdp.send('Runtime.queryObjects', { prototypeObjectId: proto.objectId, objectGroup: group });
      const { result } = await cdp.send('Runtime.callFunctionOn', {
        objectId: objects.objectId, functionDeclaration: 'function () { return this.length; }', returnByValue: true,
      });
      return result.value;
    };
    const measure = async () => {
      for (let i = 0; i < 3; i++) await cdp.send('HeapProfiler.collectGarbage');
      const { usedSize } = await cdp.send('Runtime.getHeapUsage');
      const { result: win } = await cdp.send('Runtime.evaluate', { expression: 'window', objectGroup: group });
      const { listeners } = await cdp.send('DOMDebugger.getEventListeners', { objectId: win.objectId });
      const inPage = await page.evaluate(() => ({
        dom: document.getElementsByTagName('*').length, debug: window.VT.debug, trials: window.jsPsych.data.get().count(),
      }));
      const out = {
        heap: usedSize, listeners: listeners.length, ...inPage,
        players: await count("import('./play.js').then((m) => m.LevelPlayer.prototype)"),
        games: await count("import('./pkg/vtools.js').then((m) => m.Game.prototype)"),
      };
      // The handles of this measurement must not keep anything alive for the next one.
      await cdp.send('Runtime.releaseObjectGroup', { objectGroup: group });
      return out;
    };
    const at = {};
    for (let i = 0; i < 30; i++) {
      const level = ['Intro', 'Basic', 'Catapult'][i % 3];
      await waitLevel(page, level);
      const [tool, x, y] = (i % 5 === 4 ? MISS : SOLVE)[level];
      await selectTool(page, tool);
      await clickWorld(page, x, y);
      await waitLevels(page, i + 1);
      if (i === 4 || i === 29) {
        await page.locator('#pause').waitFor();
        at[i + 1] = await measure();
        await page.click('#jspsych-html-button-response-btngroup button');
      }
    }
    const values = (await dataValues(page)).filter((v) => v.trial_type === 'virtual-tools');
    assert.equal(values.length, 30);
    values.forEach((v, i) => {
      assert.equal(v.ended_by, i % 5 === 4 ? 'max_placements' : 'solved', `trial ${i + 1}`);
      assert.equal(v.placements, 1);
    });
    const [a, b] = [at[5], at[30]];
    const growth = b.heap - a.heap;
    const report = { after5: a, after30: b, heapGrowthBytes: growth, heapGrowthPerTrialBytes: Math.round(growth / 25) };
    await artifact('jspsych/heap.json', JSON.stringify(report, null, 1));
    t.diagnostic(`JS heap after 5 trials ${(a.heap / 1e6).toFixed(2)} MB, after 30 ${(b.heap / 1e6).toFixed(2)} MB ` +
      `(${growth >= 0 ? '+' : ''}${(growth / 1024).toFixed(0)} KB); wasm memory ${a.debug.wasmMemoryBytes} -> ${b.debug.wasmMemoryBytes} bytes`);
    // Nothing of a finished trial stays alive: no player, no wasm Game, no listener, no element.
    assert.equal(b.players, 0, 'LevelPlayer objects alive after 30 trials');
    assert.equal(a.players, 0);
    assert.equal(b.games, 0, 'wasm Game handles alive after 30 trials');
    assert.equal(b.debug.livePlayers, 0);
    assert.equal(b.listeners, a.listeners, 'listeners on window');
    assert.equal(b.dom, a.dom, 'elements in the document');
    // wasm memory never shrinks; the allocator may take one more 64 KiB page, while 25 leaked
    // Game handles would add about 1.2 MB (measured: about 50 KB each).
    assert.ok(b.debug.wasmMemoryBytes - a.debug.wasmMemoryBytes <= 65536,
      `wasm memory ${a.debug.wasmMemoryBytes} -> ${b.debug.wasmMemoryBytes} bytes (bound: one 64 KiB page)`);
    // The JS heap: 25 more trials keep only their data (a few KB each).
    assert.ok(growth < 512 * 1024, `heap grew by ${growth} bytes from trial 5 to trial 30 (bound 512 KB)`);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});
