// Watch the model: the SSUP agent in a Web Worker solves Basic in the page, with its attempts
// played by the page's Game at the display speed; the page keeps answering while the worker
// thinks (Pause takes effect within 100 ms of the click, measured from the input event's own
// timestamp to the next painted frame); Step shows one event at a time; imagined trajectories
// are recorded and drawn without changing any decision; bad input gets a clear message; and
// side by side a person and the model play the same level with separate attempt counters.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, selectTool, clickWorld, waitRunEnd, waitReady, artifact, percentile } from './helpers.mjs';
import { openWatch, configure, waitDone, nativeAgent } from './watch-helpers.mjs';

const SPEED = 4;
const stripPaths = (e) => {
  const { paths, ...rest } = e;
  return rest;
};

test('the model solves Basic within 10 attempts, played by the page at display speed', async (t) => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  try {
    const { page } = env;
    await openWatch(env, `watch=1&level=Basic&speed=${SPEED}`);
    await configure(page, { model: 'ssup', seed: 0, paths: true });
    await page.click('#watch-start');
    assert.equal(await page.getAttribute('#watch-panel', 'data-state'), 'running');
    // The first attempt runs at SPEED x real time, like a person's placement would.
    await page.waitForFunction(() => window.vtools.watch.player.phase === 'running', null, { timeout: 30000, polling: 'raf' });
    const c0 = await page.evaluate(() => [performance.now(), window.vtools.watch.player.clock]);
    await page.waitForTimeout(1000);
    const c1 = await page.evaluate(() => [performance.now(), window.vtools.watch.player.clock]);
    const rate = (c1[1] - c0[1]) / ((c1[0] - c0[0]) / 1000);
    assert.ok(Math.abs(rate - SPEED) < 0.25 * SPEED, `level time runs at ${rate.toFixed(2)} x real time (expected ${SPEED})`);

    await waitDone(page);
    const stats = await page.evaluate(() => window.vtools.watch.stats());
    const attempts = await page.evaluate(() => window.vtools.watch.attempts());
    t.diagnostic(`solved after ${attempts.length} attempts, ${stats.sims} simulations, ${(stats.thinkMs / 1000).toFixed(2)} s thinking, first placement after ${stats.firstPlacementMs.toFixed(0)} ms`);
    assert.equal(stats.outcome, 'solved');
    assert.ok(attempts.length >= 1 && attempts.length <= 10, `${attempts.length} attempts`);
    assert.deepEqual(attempts.map((a) => a.outcome), [...Array(attempts.length - 1).fill('failed'), 'solved'], 'the game\'s own outcomes');
    assert.equal(await page.getAttribute('#model-stage', 'data-phase'), 'solved');
    assert.equal(await page.textContent('#model-banner'), 'Success!');
    assert.equal(await page.textContent('#model-attempt-count'), String(attempts.length));
    assert.equal(await page.textContent('#watch-status'), 'Solved');
    assert.equal(await page.$$eval('#watch-attempts tbody tr', (rs) => rs.length), attempts.length);
    assert.ok(stats.sims > 0 && stats.thinkMs > 0);
    assert.equal(await page.textContent('#watch-sims'), String(stats.sims));

    // Trajectories were recorded for every imagined event and do not change the model: the
    // events without them are the native run's (record_paths off there).
    const doc = JSON.parse(await page.evaluate(() => window.vtools.watch.document()));
    assert.equal(doc.config.record_paths, true);
    const imagined = doc.events.filter((e) => ['prior_sample', 'proposal', 'simulated'].includes(e.event));
    assert.ok(imagined.length > 0 && imagined.every((e) => e.paths?.length >= doc.config.n_sims), 'paths on imagined events');
    assert.ok(imagined.every((e) => e.paths.every((p) => p.length > 0 && p.every((q) => q.length === 2 && q.every(Number.isFinite)))));
    const native = (await nativeAgent('Basic', 'ssup', 0)).map((l) => JSON.parse(l));
    assert.deepEqual(doc.events.map(stripPaths), native);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('Pause answers within 100 ms while the worker thinks; Step shows one event; Reset clears', async (t) => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  // Many simulations per step with the game's own physics as the mental simulator, so that one
  // step takes well over 100 ms: a model on the main thread could not answer the click in time.
  const config = { n_sims: 10, max_proposals: 4, epsilon: 0.3, imagination: {} };
  try {
    const { page } = env;
    const native = await nativeAgent('Catapult', 'ssup', 5, config);
    await openWatch(env, 'watch=1&level=Catapult&speed=50');
    await configure(page, { model: 'ssup', seed: 5, config, paths: false });
    await page.evaluate(() => {
      const panel = document.getElementById('watch-panel');
      const m = (window.__pause = { input: null, paused: null, painted: null });
      document.getElementById('watch-pause').addEventListener('pointerdown', (e) => { m.input = e.timeStamp; }, { capture: true });
      new MutationObserver(() => {
        if (panel.dataset.state !== 'paused' || m.paused != null) return;
        m.paused = performance.now();
        requestAnimationFrame((ts) => { m.painted = ts; });
      }).observe(panel, { attributes: true, attributeFilter: ['data-state'] });
    });
    await page.click('#watch-start');
    // Pause while the worker is busy computing a step (not between steps, not during playback).
    await page.waitForFunction(() => {
      const s = window.vtools.watch.stats();
      return s && s.events >= 3 && s.inflight && !s.playing;
    }, null, { timeout: 30000, polling: 5 });
    await page.click('#watch-pause');
    await page.waitForFunction(() => window.__pause.painted != null, null, { timeout: 5000 });
    const m = await page.evaluate(() => window.__pause);
    const toState = m.paused - m.input, toPaint = m.painted - m.input;
    const stepMs = JSON.parse(await page.evaluate(() => window.vtools.watch.document())).think_ms;
    t.diagnostic(`pause: state ${toState.toFixed(1)} ms and next frame ${toPaint.toFixed(1)} ms after the input event; ` +
      `worker steps so far took ${percentile(stepMs, 50).toFixed(0)} ms (median), ${Math.max(...stepMs).toFixed(0)} ms (max)`);
    assert.ok(toPaint < 100, `pause visible ${toPaint.toFixed(1)} ms after the click`);
    assert.equal(await page.getAttribute('#watch-pause', 'disabled'), '');
    const shown = (await page.evaluate(() => window.vtools.watch.stats())).events;
    // The step being computed finishes in the worker and waits; nothing more is shown or asked.
    await page.waitForFunction(() => !window.vtools.watch.stats().inflight, null, { timeout: 10000 });
    await page.waitForTimeout(400);
    const after = await page.evaluate(() => window.vtools.watch.stats());
    assert.equal(after.events, shown, 'no event is shown while paused');
    assert.ok(after.queued <= 1, `at most the one step in flight is computed ahead (${after.queued})`);
    assert.match(await page.textContent('#watch-status'), /^Paused/);
    await artifact('watch/pause.json', JSON.stringify({ toStateMs: toState, toPaintMs: toPaint, stepMs }, null, 1));

    // Step: exactly one more event per click, the native run's next ones.
    for (let i = 1; i <= 3; i++) {
      await page.click('#watch-step');
      await page.waitForFunction((n) => window.vtools.watch.stats().events >= n, shown + i, { timeout: 10000 });
      await page.waitForTimeout(150);
      assert.equal((await page.evaluate(() => window.vtools.watch.stats())).events, shown + i);
    }
    assert.deepEqual(await page.evaluate(() => window.vtools.watch.lines()), native.slice(0, shown + 3));
    assert.equal(await page.textContent('#watch-events'), String(shown + 3));

    await page.click('#watch-reset');
    assert.equal(await page.getAttribute('#watch-panel', 'data-state'), 'idle');
    assert.equal(await page.evaluate(() => window.vtools.watch.stats()), null);
    assert.equal(await page.textContent('#model-attempt-count'), '0');
    assert.equal(await page.$$eval('#watch-attempts tbody tr', (rs) => rs.length), 0);
    assert.equal((await page.evaluate(() => window.vtools.watch.overlay())).marks, 0);
    assert.equal(await page.isDisabled('#watch-seed'), false, 'the form is editable again');

    // Step from a fresh start shows the first event only, with its trajectories drawn.
    await configure(page, { model: 'ssup', seed: 5, config, paths: true });
    await page.click('#watch-step');
    await page.waitForFunction(() => window.vtools.watch.stats()?.events === 1, null, { timeout: 10000 });
    assert.equal(await page.getAttribute('#watch-panel', 'data-state'), 'paused');
    const [first] = (await page.evaluate(() => window.vtools.watch.lines())).map((l) => JSON.parse(l));
    assert.deepEqual(stripPaths(first), JSON.parse(native[0]));
    await page.waitForTimeout(100); // the overlay draws on the next frame
    const ov = await page.evaluate(() => window.vtools.watch.overlay());
    assert.equal(ov.paths, first.paths.length);
    assert.deepEqual(ov.current, { tool: first.tool, x: first.x, y: first.y });
    assert.equal(ov.ellipses, 3);
    // A path's last point and a policy mean are actually painted on the overlay.
    const painted = await page.evaluate(([p, mean]) => {
      const c = document.getElementById('model-overlay');
      const s = window.vtools.watch.player.staticScene;
      const alpha = ([x, y]) => {
        const px = Math.round((x * c.width) / s.width), py = Math.round(((s.height - y) * c.height) / s.height);
        const d = c.getContext('2d').getImageData(px - 1, py - 1, 3, 3).data;
        let a = 0;
        for (let i = 3; i < d.length; i += 4) a = Math.max(a, d[i]);
        return a;
      };
      return { path: alpha(p), mean: alpha(mean), corner: alpha([1, 1]) };
    }, [first.paths[0].at(-1), (await page.evaluate(() => window.vtools.watch.policy())).tools[0].mean]);
    assert.ok(painted.path > 0, 'the trajectory is drawn');
    assert.ok(painted.mean > 0, 'the policy ellipse is drawn');
    assert.equal(painted.corner, 0, 'the overlay is transparent elsewhere');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('bad input is refused with a clear message', async () => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  try {
    const { page } = env;
    await openWatch(env, 'watch=1&level=Basic');
    const attempt = async (fill, pattern) => {
      await configure(page, fill);
      await page.click('#watch-start');
      await page.waitForFunction(() => !document.getElementById('watch-error').hidden, null, { timeout: 10000 });
      assert.match(await page.textContent('#watch-error'), pattern);
      await page.waitForSelector('#watch-panel[data-state="idle"]');
    };
    await attempt({ seed: '12x' }, /seed must be a whole number from 0 to 18446744073709551615/);
    await attempt({ seed: '-1' }, /seed must be a whole number/);
    await attempt({ config: '{"n_sims": 4,' }, /not valid JSON/);
    await attempt({ config: '[1, 2]' }, /must be one JSON object/);
    await attempt({ config: { n_sim: 4 } }, /unknown field `n_sim`/);
    await attempt({ config: { epsilon: 2 } }, /epsilon must be within \[0, 1\]/);
    // After the refusals a good configuration runs (a u64 seed beyond 2^53 too).
    await configure(page, { model: 'guessing', seed: '18446744073709551615' });
    await page.click('#watch-step');
    await page.waitForFunction(() => window.vtools.watch.stats()?.events === 1, null, { timeout: 10000 });
    assert.equal(await page.isHidden('#watch-error'), true, 'the old message is gone');
    const doc = JSON.parse(await page.evaluate(() => window.vtools.watch.document()));
    assert.equal(doc.seed, '18446744073709551615', 'a seed beyond 2^53 is logged as a string');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('side by side: a person and the model play the same level with their own counters', async () => {
  const env = await launch({ viewport: { width: 1500, height: 820 } });
  try {
    const { page } = env;
    await openWatch(env, `watch=split&level=Intro&speed=${SPEED}`);
    assert.equal(await page.isChecked('#watch-split'), true);
    const human = await page.evaluate(() => document.getElementById('scene').getBoundingClientRect().toJSON());
    const model = await page.evaluate(() => document.getElementById('model-scene').getBoundingClientRect().toJSON());
    assert.ok(human.width > 250 && model.width > 250, `both scenes are shown (${human.width}, ${model.width})`);
    assert.ok(human.right <= model.left, 'the person on the left, the model on the right');
    assert.equal(await page.getAttribute('#model-scene', 'data-level'), 'Intro');

    await configure(page, { model: 'ssup', seed: 1 });
    await page.click('#watch-start');
    await selectTool(page, 'obj2');
    await clickWorld(page, 60, 540);
    assert.equal(await page.textContent('#attempt-count'), '1');
    assert.equal(await waitRunEnd(page), 'solved', 'the person solves it on the left');
    await waitDone(page);
    const attempts = await page.evaluate(() => window.vtools.watch.attempts());
    assert.equal(await page.textContent('#model-attempt-count'), String(attempts.length));
    assert.equal(await page.textContent('#attempt-count'), '1', "the model's attempts do not count for the person");
    assert.equal((await page.evaluate(() => window.vtools.rows())).length, 1, 'only the person\'s placement is in the placement log');
    assert.ok(await page.isVisible('#human-head #attempts-box'), "the person's counter is above the person's scene");

    // Another level from the chooser: both sides switch; the model's run is reset.
    await page.selectOption('#level-chooser', 'Basic');
    await page.waitForSelector('#model-scene[data-level="Basic"]');
    await page.waitForSelector('#scene[data-level="Basic"]');
    assert.equal(await page.getAttribute('#watch-panel', 'data-state'), 'idle');
    assert.equal(await page.textContent('#model-attempt-count'), '0');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a model worker that cannot load stops the page with a message', async () => {
  const env = await launch();
  try {
    const { page } = env;
    await page.route('**/agent-worker.js', (r) => r.fulfill({ status: 404, body: 'not found' }));
    await page.goto(`${env.base}?watch=1&level=Basic`);
    assert.equal(await waitReady(page, { ready: false }), 'error');
    assert.match(await page.textContent('#error-message'), /the model worker failed/);
  } finally {
    await env.close();
  }
});

test('free play links to the watch mode on the same level, and back', async () => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  try {
    const { page } = env;
    await open(env, '?level=Gap');
    assert.equal(await page.isVisible('#watch'), false, 'free play shows no model');
    await page.selectOption('#level-chooser', 'Catapult');
    assert.equal(await page.textContent('#mode-link'), 'Watch the model');
    await page.click('#mode-link');
    await page.waitForSelector('#watch-panel[data-state="idle"]', { timeout: 30000 });
    assert.equal(await page.getAttribute('#model-scene', 'data-level'), 'Catapult');
    assert.equal(await page.isVisible('#scene'), false, 'the person\'s scene only in split view');
    await page.check('#watch-split');
    assert.equal(await page.isVisible('#scene'), true);
    assert.match(page.url(), /watch=split/);
    assert.equal(await page.textContent('#mode-link'), 'Play');
    await page.click('#mode-link');
    await waitReady(page);
    assert.equal(await page.isVisible('#watch'), false);
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'Catapult');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});
