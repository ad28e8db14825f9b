// Watch the model, the page around it: a broken level file is reported once (no second error
// after it) and named in the level chooser; the overlay's layers turn on and off from the
// panel (and `layers=`), with readable labels that do not overlap; the footer counts the
// person's placements as theirs; and the page fits phones, tablets and laptops (no sideways
// scrolling, the panel under the scene when narrow, the overlay's legend reachable).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { launch, open, waitReady, artifact, WEB } from './helpers.mjs';
import { openWatch, configure } from './watch-helpers.mjs';

const LAYERS = ['policy', 'samples', 'paths', 'attempts', 'rewards'];
/** The panel's checkbox of one overlay layer. */
const layerBox = (layer) => `#watch-layers input[data-layer="${layer}"]`;

test('a broken level file: its error is shown once, nothing fails after it, the chooser names it', async () => {
  const env = await launch({ viewport: { width: 1280, height: 860 } });
  try {
    const { page } = env;
    const consoleErrors = [];
    page.on('console', (m) => {
      if (m.type() === 'error') consoleErrors.push(m.text());
    });
    const basic = JSON.parse(await readFile(path.join(WEB, '..', 'levels/original/Basic.json'), 'utf8'));
    const cases = [
      ['Broken', { ...basic, world: { ...basic.world, objects: { ...basic.world.objects, Ball: { ...basic.world.objects.Ball, radius: -3 } } } },
        /Broken\.json: world\.objects\.Ball\.radius: radius must be positive/],
      ['NotALevel', { hello: 1 }, /NotALevel\.json: \(top level\): missing field 'world'/],
    ];
    for (const [name, body, message] of cases) {
      consoleErrors.length = 0;
      env.errors.length = 0;
      await page.route(`**/mine/${name}.json`, (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(body) }));
      await page.goto(`${env.base}?watch=1&levelUrl=mine/${name}.json`);
      assert.equal(await waitReady(page, { ready: false }), 'error');
      assert.match(await page.textContent('#error-message'), message);
      assert.match(await page.textContent('#status'), message);
      // Whatever would fail after the first error has had its chance to.
      await page.waitForTimeout(800);
      assert.deepEqual(env.errors.map(String), [], `${name}: no uncaught error`);
      assert.equal(consoleErrors.length, 1, `${name}: one console error, not ${JSON.stringify(consoleErrors, null, 1)}`);
      assert.match(consoleErrors[0], message);
      const chosen = await page.evaluate(() => document.getElementById('level-chooser').selectedOptions[0]?.textContent ?? null);
      assert.equal(chosen, `${name} (broken file)`, 'the chooser shows the file that failed');
      assert.equal(await page.isVisible('#watch'), false, 'no empty scene and panel under the error');
      assert.equal(await page.isVisible('#error-message'), true);
    }
    // A good file is named in the chooser too, and choosing a level from the list takes its place.
    await page.route('**/mine/MyLevel.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(basic) }));
    await openWatch(env, 'watch=1&levelUrl=mine/MyLevel.json');
    assert.equal(await page.evaluate(() => document.getElementById('level-chooser').selectedOptions[0].textContent), 'MyLevel (file)');
    await page.selectOption('#level-chooser', 'Gap');
    await page.waitForSelector('#model-scene[data-level="Gap"]');
    assert.equal(await page.$$eval('#level-chooser option', (os) => os.filter((o) => /\(file\)/.test(o.textContent)).length), 0);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

/** The overlay's pixels: how many are painted (any alpha), how many opaque white (the labels'
 *  and rings' halo), and a hash of them all (a layer drawn over another's fill changes colours,
 *  not the painted count). */
async function overlayPixels(page) {
  // Two frames: the overlay redraws on the next animation frame after a change.
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  return page.evaluate(() => {
    const c = document.getElementById('model-overlay');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let painted = 0, white = 0, hash = 2166136261;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i + 3] > 0) painted += 1;
      if (d[i + 3] > 200 && d[i] > 245 && d[i + 1] > 245 && d[i + 2] > 245) white += 1;
      hash = Math.imul(hash ^ (d[i] | (d[i + 1] << 8) | (d[i + 2] << 16) | (d[i + 3] << 24)), 16777619) >>> 0;
    }
    return { painted, white, hash };
  });
}

const overlap = (a, b) => a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;

test('the overlay layers toggle from the panel and the URL; labels are large, haloed and apart', async () => {
  const env = await launch({ viewport: { width: 1300, height: 860 } });
  try {
    const { page } = env;
    await openWatch(env, 'watch=1&level=Basic&speed=50');
    assert.deepEqual(await page.$$eval('#watch-layers input[data-layer]', (bs) => bs.map((b) => [b.dataset.layer, b.checked])),
      LAYERS.map((l) => [l, true]), 'all layers on by default');
    // The legend names every toggle.
    const legend = await page.textContent('.watch-legend');
    for (const name of ['Policy ellipses', 'Samples & proposals', 'Imagined paths', 'Attempt rings', 'Reward labels']) {
      assert.ok(legend.includes(name), `the legend names "${name}"`);
    }
    // A known state: Basic, seed 13, one step at a time until the first real attempt has been
    // played and the model imagines again.
    await configure(page, { model: 'ssup', seed: 13, paths: true });
    const step = async () => {
      const n = (await page.evaluate(() => window.vtools.watch.stats()?.events)) ?? 0;
      await page.click('#watch-step');
      await page.waitForFunction((k) => {
        const s = window.vtools.watch.stats();
        return s.events > k && !s.playing;
      }, n, { timeout: 30000 });
    };
    for (let i = 0; i < 60 && (await page.evaluate(() => window.vtools.watch.attempts().length)) === 0; i++) await step();
    await step();
    await step();
    const s = await page.evaluate(() => window.vtools.watch.overlay());
    assert.ok(s.rings >= 1 && s.paths > 0 && s.ellipses === 3 && s.marks > 3, `something in every layer: ${JSON.stringify(s)}`);
    assert.ok(s.labels.length >= 2, 'an attempt number and reward labels');
    assert.ok(s.labelPx >= 12, `label font ${s.labelPx} px`);
    // The canvas' own font: at least 12 CSS px (device pixel ratio 1 here).
    const font = await page.evaluate(() => document.getElementById('model-overlay').getContext('2d').font);
    assert.ok(Number(/(\d+(?:\.\d+)?)px/.exec(font)[1]) >= 12, `canvas font "${font}"`);
    for (let i = 0; i < s.labels.length; i++) {
      for (let j = i + 1; j < s.labels.length; j++) {
        assert.ok(!overlap(s.labels[i], s.labels[j]), `labels "${s.labels[i].text}" and "${s.labels[j].text}" do not overlap`);
      }
    }
    // Fewer reward labels than imagined events: the best few, not every mark.
    const imagined = (await page.evaluate(() => window.vtools.watch.lines())).map((l) => JSON.parse(l)).filter((e) => e.event !== 'action');
    assert.ok(s.labels.length - s.rings <= 4 && imagined.length > 4, `${s.labels.length} labels for ${imagined.length} imagined events`);

    const all = await overlayPixels(page);
    assert.ok(all.painted > 0 && all.white > 0, 'painted, with white halos');
    for (const layer of LAYERS) {
      await page.uncheck(layerBox(layer));
      const off = await overlayPixels(page);
      assert.notEqual(off.hash, all.hash, `${layer} off: the picture changes`);
      assert.ok(off.painted <= all.painted, `${layer} off: ${off.painted} painted pixels, ${all.painted} with it`);
      assert.deepEqual((await page.evaluate(() => window.vtools.watch.overlay())).layers, LAYERS.filter((l) => l !== layer));
      assert.equal(new URL(page.url()).searchParams.get('layers'), LAYERS.filter((l) => l !== layer).join(','));
      await page.check(layerBox(layer));
      assert.deepEqual(await overlayPixels(page), all, `${layer} back on: the same picture`);
    }
    assert.equal(new URL(page.url()).searchParams.get('layers'), null, 'all on: no parameter');
    // Each layer alone paints something.
    for (const layer of LAYERS) await page.uncheck(layerBox(layer));
    assert.equal((await overlayPixels(page)).painted, 0, 'all layers off: nothing painted');
    for (const layer of LAYERS) {
      await page.check(layerBox(layer));
      assert.ok((await overlayPixels(page)).painted > 0, `${layer} alone paints pixels`);
      await page.uncheck(layerBox(layer));
    }
    for (const layer of LAYERS) await page.check(layerBox(layer));
    assert.deepEqual(await overlayPixels(page), all, 'all back on: the same picture');
    // Without labels and rings no halo is left: the white pixels are the labels' and rings'.
    await page.uncheck(layerBox('rewards'));
    await page.uncheck(layerBox('attempts'));
    assert.equal((await overlayPixels(page)).white, 0);
    assert.equal((await page.evaluate(() => window.vtools.watch.overlay())).labels.length, 0);
    // Layers keep working while the model runs; the run itself does not depend on them.
    await page.click('#watch-start');
    await page.waitForFunction(() => window.vtools.watch.state() === 'done', null, { timeout: 120000, polling: 100 });
    await page.check(layerBox('attempts'));
    await overlayPixels(page);
    const done = await page.evaluate(() => window.vtools.watch.overlay());
    const attempts = await page.evaluate(() => window.vtools.watch.attempts());
    // Basic seed 13: two attempts at the same spot, numbered once as a pair, not on top of each other.
    assert.equal(done.rings, attempts.length);
    assert.ok(attempts.length === 2 && attempts[0].x === attempts[1].x && attempts[0].y === attempts[1].y, JSON.stringify(attempts));
    assert.deepEqual(done.labels.map((l) => l.text), ['1, 2']);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('layers= in the link sets the toggles; paths=0 still turns recording off', async () => {
  const env = await launch({ viewport: { width: 1300, height: 860 } });
  try {
    const { page } = env;
    await openWatch(env, 'watch=1&level=Basic&layers=policy,attempts&paths=0');
    assert.deepEqual(await page.$$eval('#watch-layers input[data-layer]', (bs) => bs.filter((b) => b.checked).map((b) => b.dataset.layer)),
      ['policy', 'attempts']);
    assert.deepEqual((await page.evaluate(() => window.vtools.watch.overlay())).layers, ['policy', 'attempts']);
    assert.equal(await page.isChecked('#watch-paths'), false, 'paths=0: trajectories are not recorded');
    await page.click('#watch-step');
    await page.waitForFunction(() => window.vtools.watch.stats()?.events === 1, null, { timeout: 30000 });
    await overlayPixels(page);
    const s = await page.evaluate(() => window.vtools.watch.overlay());
    assert.equal(s.paths, 0);
    assert.equal(s.labels.length, 0, 'no reward labels with that layer off');
    assert.equal(JSON.parse(await page.evaluate(() => window.vtools.watch.document())).config.record_paths, false);
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('the footer counts the person\'s placements as theirs in watch mode', async () => {
  const env = await launch({ viewport: { width: 1300, height: 860 } });
  try {
    const { page } = env;
    await openWatch(env, 'watch=1&level=Basic');
    assert.match(await page.textContent('#data-box'), /^\s*Your placements:\s*0/);
    await open(env, '?level=Basic');
    assert.match(await page.textContent('#data-box'), /^\s*Placements:\s*0/, 'free play keeps its label');
  } finally {
    await env.close();
  }
});

test('the watch page fits phones, tablets and laptops; the legend is reachable', async (t) => {
  const env = await launch({ viewport: { width: 1280, height: 800 } });
  try {
    const { page } = env;
    for (const [width, height] of [[390, 844], [768, 1024], [1280, 800], [1280, 860]]) {
      await page.setViewportSize({ width, height });
      await openWatch(env, 'watch=1&level=Basic');
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const m = await page.evaluate(() => {
        const W = window.innerWidth;
        const app = document.getElementById('app');
        const out = [];
        for (const el of document.querySelectorAll('body *')) {
          if (el.closest('[hidden], option, optgroup, noscript')) continue;
          const r = el.getBoundingClientRect();
          if (r.width === 0 || r.height === 0) continue;
          if (r.right > W + 0.5 || r.left < -0.5) out.push(`${el.tagName.toLowerCase()}#${el.id}.${el.className} ${r.left.toFixed(0)}..${r.right.toFixed(0)}`);
        }
        const rect = (id) => document.getElementById(id).getBoundingClientRect().toJSON();
        return {
          W, scrollWidth: document.documentElement.scrollWidth, app: [app.scrollWidth, app.clientWidth], out: out.slice(0, 10),
          scene: rect('model-scene'), panel: rect('watch-panel'),
        };
      });
      const tag = `${width}x${height}`;
      t.diagnostic(`${tag}: scene ${m.scene.width.toFixed(0)} px wide at ${m.scene.left.toFixed(0)}, panel at ${m.panel.left.toFixed(0)}, ${m.panel.top.toFixed(0)}`);
      assert.ok(m.scrollWidth <= m.W, `${tag}: the page is ${m.scrollWidth} px wide`);
      assert.ok(m.app[0] <= m.app[1], `${tag}: the main area scrolls sideways (${m.app[0]} > ${m.app[1]})`);
      assert.deepEqual(m.out, [], `${tag}: elements past the viewport`);
      if (width < 800) {
        assert.ok(m.panel.top >= m.scene.bottom, `${tag}: the panel is under the scene`);
        if (width < 500) assert.ok(m.scene.width >= 0.9 * (width - 24), `${tag}: the scene is as wide as the window (${m.scene.width})`);
      } else {
        assert.ok(m.panel.left >= m.scene.right, `${tag}: the panel is beside the scene`);
      }
      await page.locator('.watch-legend').scrollIntoViewIfNeeded();
      const legend = await page.evaluate(() => {
        const el = document.querySelector('.watch-legend');
        const r = el.getBoundingClientRect();
        const footer = document.getElementById('footer').getBoundingClientRect();
        const at = (y) => el.contains(document.elementFromPoint(r.left + r.width / 2, y));
        return { top: r.top, bottom: r.bottom, footerTop: footer.top, H: window.innerHeight, seen: at(r.top + 4) && at(r.bottom - 4) };
      });
      assert.ok(legend.top >= 0 && legend.bottom <= Math.min(legend.H, legend.footerTop), `${tag}: legend at ${legend.top}..${legend.bottom} is in view`);
      assert.ok(legend.seen, `${tag}: nothing covers the legend`);
      // Its last toggle can be clicked where it is.
      await page.locator(layerBox('rewards')).click({ trial: true, timeout: 2000 });
      await artifact(`layout/watch-${tag}.png`, await page.screenshot());
    }
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});
