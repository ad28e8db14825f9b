// Watch-mode speed on the 20 original levels in Chromium: the time from the Start click to the
// model's first real placement in the page (the worker creates the agent, scores its prior
// samples and proposals, and the page places the action), and the main thread's frame times
// while the model thinks (requestAnimationFrame timestamps from Start to that placement; the
// page's own work per event and per overlay redraw is reported beside them).
// Defaults as a researcher gets them: ssup, seed 0, trajectories recorded. The numbers go to
// artifacts/watch-perf.json.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, artifact, percentile } from './helpers.mjs';
import { openWatch } from './watch-helpers.mjs';

test('first placement and frame times while the model thinks, on the 20 original levels', async (t) => {
  const env = await launch({ viewport: { width: 1300, height: 820 } });
  const report = { levels: {} };
  const all = [];
  const work = [];
  try {
    const { page } = env;
    await openWatch(env, 'watch=1&level=Basic');
    const ids = await page.$$eval('#level-chooser optgroup[label^="Original"] option', (os) => os.map((o) => o.value));
    assert.equal(ids.length, 20);
    report.workerLoadMs = await page.evaluate(() => window.vtools.watch.loadMs());
    for (const id of ids) {
      if ((await page.inputValue('#level-chooser')) !== id) await page.selectOption('#level-chooser', id);
      await page.waitForSelector(`#model-scene[data-level="${id}"]`);
      await page.waitForSelector('#watch-panel[data-state="idle"]');
      // Frame timestamps from the click until the page has placed the model's first action.
      await page.evaluate(() => {
        const f = (window.__frames = { ts: [], done: false });
        const tick = (now) => {
          f.ts.push(now);
          if (window.vtools.watch.stats()?.firstPlacementMs != null) f.done = true;
          else requestAnimationFrame(tick);
        };
        document.getElementById('watch-start').addEventListener('click', () => requestAnimationFrame(tick), { once: true });
      });
      await page.click('#watch-start');
      await page.waitForFunction(() => window.__frames.done, null, { timeout: 60000, polling: 100 });
      const r = await page.evaluate(() => ({ ts: window.__frames.ts, stats: window.vtools.watch.stats() }));
      const intervals = r.ts.slice(1).map((v, i) => v - r.ts[i]);
      all.push(...intervals);
      work.push(...r.stats.mainMs, ...r.stats.overlayMs);
      report.levels[id] = {
        firstPlacementMs: r.stats.firstPlacementMs, events: r.stats.events, sims: r.stats.sims,
        thinkMs: r.stats.thinkMs, frames: intervals.length, frameP50: percentile(intervals, 50),
        frameP95: percentile(intervals, 95), frameMax: Math.max(...intervals),
      };
      await page.click('#watch-reset');
    }
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
  const first = Object.values(report.levels).map((r) => r.firstPlacementMs);
  report.firstPlacementMedianMs = percentile(first, 50);
  report.frameP95Ms = percentile(all, 95);
  report.frameP50Ms = percentile(all, 50);
  report.frames = all.length;
  // The page's own work while the model thinks: handling each event and redrawing the overlay.
  report.mainWorkP95Ms = percentile(work, 95);
  report.mainWorkMaxMs = Math.max(...work);
  const fmt = (v, w = 7) => v.toFixed(0).padStart(w);
  t.diagnostic(`worker load ${report.workerLoadMs.toFixed(0)} ms`);
  t.diagnostic('level          first ms  events   sims  think ms  frames  p50 ms  p95 ms  max ms');
  for (const [id, r] of Object.entries(report.levels)) {
    t.diagnostic(`${id.padEnd(14)} ${fmt(r.firstPlacementMs, 8)} ${fmt(r.events)} ${fmt(r.sims, 6)} ${fmt(r.thinkMs, 9)} ${fmt(r.frames)} ${r.frameP50.toFixed(1).padStart(7)} ${r.frameP95.toFixed(1).padStart(7)} ${fmt(r.frameMax)}`);
  }
  t.diagnostic(`median first placement ${report.firstPlacementMedianMs.toFixed(0)} ms; frame interval p50 ${report.frameP50Ms.toFixed(1)} ms, p95 ${report.frameP95Ms.toFixed(1)} ms over ${all.length} frames; the page's work per event or overlay redraw p95 ${report.mainWorkP95Ms.toFixed(2)} ms, max ${report.mainWorkMaxMs.toFixed(1)} ms`);
  await artifact('watch-perf.json', JSON.stringify(report, null, 1));
  assert.ok(report.firstPlacementMedianMs < 2000, `median time to the first placement ${report.firstPlacementMedianMs.toFixed(0)} ms`);
  // Two 60 Hz frames, as the soak allows: a worker on one of two cores makes the compositor drop
  // single frames (p95 16.8 to 33.4 ms between runs on the same build), while a main thread
  // blocked by the model would show 100 ms and more.
  assert.ok(report.frameP95Ms < 40, `frame interval p95 ${report.frameP95Ms.toFixed(1)} ms while the model thinks`);
});
