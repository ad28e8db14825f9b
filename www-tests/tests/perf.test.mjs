// Frame times while physics runs, on every level, measured in Chromium with the Performance
// API: the interval between animation frames and the page's own work per frame (ticks +
// drawing). Reports the 95th percentiles per level in artifacts/perf.json.
//
// Headless Chromium on a shared 2-core machine has scheduler hiccups that no page can avoid,
// so the hard limit is on the page's own work (p95 under 8 ms, i.e. half a 60 Hz frame) and
// on the median frame interval; the interval p95 and maximum are reported.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, measureLevelFrames, artifact, percentile } from './helpers.mjs';

const RUN_MS = 1500;

test('frame times while physics runs on every level', async (t) => {
  const env = await launch({ viewport: { width: 1100, height: 820 } });
  const report = {};
  try {
    const { page } = env;
    await open(env, '?level=Intro');
    const ids = await page.$$eval('#level-chooser option', (os) => os.map((o) => o.value));
    for (const id of ids) {
      const { intervals, work, ran } = await measureLevelFrames(page, id, { ms: RUN_MS });
      assert.ok(ran > 0.5, `${id}: physics ran (${ran} s of level time)`);
      report[id] = {
        frames: intervals.length,
        intervalP50: percentile(intervals, 50), intervalP95: percentile(intervals, 95), intervalMax: Math.max(...intervals),
        workP95: percentile(work, 95), workMax: Math.max(...work), over50ms: intervals.filter((v) => v > 50).length,
      };
    }
  } finally {
    await env.close();
  }
  const fmt = (v) => v.toFixed(1).padStart(6);
  t.diagnostic('level          frames  p50 ms  p95 ms  max ms  work p95  work max  >50ms');
  for (const [id, r] of Object.entries(report)) {
    t.diagnostic(`${id.padEnd(14)} ${String(r.frames).padStart(6)} ${fmt(r.intervalP50)}  ${fmt(r.intervalP95)}  ${fmt(r.intervalMax)}  ${fmt(r.workP95)}    ${fmt(r.workMax)}  ${r.over50ms}`);
  }
  await artifact('perf.json', JSON.stringify(report, null, 1));
  for (const [id, r] of Object.entries(report)) {
    assert.ok(r.workP95 < 8, `${id}: page work p95 ${r.workP95.toFixed(2)} ms`);
    assert.ok(r.intervalP50 < 20, `${id}: median frame interval ${r.intervalP50.toFixed(1)} ms (60 Hz is 16.7)`);
  }
});
