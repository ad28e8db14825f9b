// The model in the browser makes exactly the decisions it makes natively: for the same level,
// model, seed and config, the events of the page's JSON log are, byte for byte, the lines
// `vtools agent` prints (record_paths off, as on the CLI). The CSV log is the authors' schema
// and the native `vtools compare` reads it. Every real attempt is played by the page's own
// Game and must agree with the agent's own noiseless run.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import path from 'node:path';
import os from 'node:os';
import { mkdtemp, readFile, writeFile, rm } from 'node:fs/promises';
import { launch, nativeVtools, artifact, REPO } from './helpers.mjs';
import { openWatch, configure, waitDone, downloadText, nativeAgent, eventLines } from './watch-helpers.mjs';

// Three levels, three models, a custom config: a run solved after a few attempts, a run that
// gives up after 11 (the CSV's other case), and a config file with non-default values.
const CASES = [
  { level: 'Basic', model: 'ssup', seed: 0, config: null },
  { level: 'Launch_A', model: 'no-sim', seed: 2, config: null },
  { level: 'Catapult', model: 'ssup', seed: 5, config: { n_sims: 3, max_proposals: 4, epsilon: 0.3 } },
  { level: 'Unbox', model: 'no-update', seed: 2, config: null },
];

test('page logs equal `vtools agent` on several levels and models', async (t) => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  try {
    const { page } = env;
    for (const c of CASES) {
      const native = await nativeAgent(c.level, c.model, c.seed, c.config);
      await openWatch(env, `watch=1&level=${c.level}&speed=50`);
      await configure(page, { model: c.model, seed: c.seed, config: c.config ?? undefined, paths: false });
      await page.click('#watch-start');
      await waitDone(page);

      const doc = await downloadText(page, '#watch-json');
      assert.match(doc.name, new RegExp(`^vtools_model_${c.level}_${c.model}_seed${c.seed}\\.json$`));
      assert.deepEqual(eventLines(doc.text), native, `${c.level}/${c.model}: event lines differ from the native CLI (is web/pkg built from this source? bash web/build.sh)`);
      const parsed = JSON.parse(doc.text);
      assert.deepEqual([parsed.level, parsed.model, parsed.seed], [c.level, c.model, c.seed]);
      assert.deepEqual(parsed.events, native.map((l) => JSON.parse(l)));
      for (const [k, v] of Object.entries(c.config ?? {})) assert.equal(parsed.config[k], v, `config.${k} in the log`);
      assert.equal(parsed.config.record_paths, false);

      // The page's own Game agrees with the agent on every placement.
      const attempts = await page.evaluate(() => window.vtools.watch.attempts());
      const actions = parsed.events.filter((e) => e.event === 'action');
      assert.equal(attempts.length, actions.length);
      for (const [i, a] of attempts.entries()) {
        assert.equal(a.outcome, actions[i].solved ? 'solved' : 'failed', `${c.level} attempt ${i + 1}: the game's outcome`);
      }
      assert.equal(await page.textContent('#model-attempt-count'), String(actions.length));
      assert.equal(await page.getAttribute('#model-stage', 'data-phase'), actions.at(-1).solved ? 'solved' : 'idle');

      const csv = await downloadText(page, '#watch-csv');
      const [head, ...rows] = csv.text.trim().split('\n');
      assert.equal(head, 'Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY');
      const end = parsed.events.at(-1);
      const total = end.event === 'solved' ? end.attempts : parsed.config.max_attempts;
      assert.equal(rows.length, actions.length);
      assert.equal(rows.length, end.event === 'solved' ? end.attempts : 11, 'k rows if solved at k, else 11');
      if (c.level === 'Launch_A') assert.equal(end.event, 'gave_up', 'the case that gives up after 11');
      rows.forEach((r, i) => {
        const f = r.split(',');
        assert.deepEqual([f[0], f[1], f[2], f[3], f[4]], [c.level, '0', String(i), String(total), actions[i].tool]);
        assert.equal(Number(f[5]), actions[i].x);
        assert.equal(Number(f[6]), actions[i].y);
      });
      const csvFile = await artifact(`watch/${c.level}_${c.model}.csv`, csv.text);
      const out = execFileSync(nativeVtools(), ['compare', '--model', csvFile, '--humans',
        path.join(REPO, 'tests/data/humans_original.csv'), '--json', '--bootstrap', '0'], { cwd: REPO, encoding: 'utf8', stdio: ['ignore', 'pipe', 'ignore'] });
      const summary = JSON.parse(out.trim().split('\n').at(-1)).levels[c.level];
      assert.equal(summary.runs, 1, 'vtools compare reads the run');
      assert.equal(summary.model_accuracy, end.event === 'solved' && total < 11 ? 1 : 0);
      t.diagnostic(`${c.level} ${c.model} seed ${c.seed}: ${native.length} events, ${end.event} after ${end.attempts} attempts; identical`);
    }
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a level file from a URL: the worker runs the model on that file, as the CLI does', async () => {
  const dir = await mkdtemp(path.join(os.tmpdir(), 'vtools-level-'));
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  try {
    const { page } = env;
    const level = JSON.parse(await readFile(path.join(REPO, 'levels/original/Basic.json'), 'utf8'));
    level.world.objects.Ball.position = [150, 300];
    const file = path.join(dir, 'MyLevel.json');
    await writeFile(file, JSON.stringify(level));
    const config = { max_attempts: 3 };
    const native = await nativeAgent(file, 'ssup', 4, config);
    await page.route('**/mine/MyLevel.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(level) }));
    await openWatch(env, 'watch=1&levelUrl=mine/MyLevel.json&speed=50');
    assert.equal(await page.getAttribute('#model-scene', 'data-level'), 'MyLevel');
    await configure(page, { model: 'ssup', seed: 4, config, paths: false });
    await page.click('#watch-start');
    await waitDone(page);
    const doc = await page.evaluate(() => window.vtools.watch.document());
    assert.deepEqual(eventLines(doc), native);
    assert.equal(JSON.parse(doc).level, 'MyLevel');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
    await rm(dir, { recursive: true, force: true });
  }
});
