// The page loads, reports ready on #status, lists every level, and reports a broken
// configuration on the same seam. Also measures first load to ready and the wasm size.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { stat, readFile } from 'node:fs/promises';
import { gzipSync } from 'node:zlib';
import path from 'node:path';
import { launch, open, waitReady, artifact, WEB } from './helpers.mjs';

test('the page loads, reports ready and lists all levels', async (t) => {
  const env = await launch();
  try {
    await open(env);
    const ready = await env.page.evaluate(() => performance.getEntriesByName('vtools-ready')[0]?.startTime);
    assert.ok(ready > 0, 'the ready mark is set');
    const wasm = path.join(WEB, 'pkg', 'vtools_bg.wasm');
    const bytes = (await stat(wasm)).size;
    const gz = gzipSync(await readFile(wasm)).length;
    t.diagnostic(`first load to ready: ${ready.toFixed(0)} ms; wasm ${(bytes / 1024).toFixed(0)} KiB (${(gz / 1024).toFixed(0)} KiB gzipped)`);
    await artifact('load.json', JSON.stringify({ loadToReadyMs: ready, wasmBytes: bytes, wasmGzipBytes: gz }, null, 1));

    const options = await env.page.$$eval('#level-chooser option', (os) => os.map((o) => o.value));
    const groups = await env.page.$$eval('#level-chooser optgroup', (gs) => gs.map((g) => [g.label, g.children.length]));
    assert.equal(options.length, 32, 'Intro, FridgeMagnet, 20 original and 10 validation levels');
    for (const id of ['Intro', 'FridgeMagnet', 'Basic', 'Towers_B', 'Trap', 'Launch_v2']) assert.ok(options.includes(id), id);
    assert.deepEqual(groups.map((g) => g[1]), [1, 1, 20, 10]);
    assert.equal(await env.page.getAttribute('#scene', 'data-level'), 'Basic', 'the default level');
    assert.deepEqual(env.errors, []);
  } finally {
    await env.close();
  }
});

test('a level from the URL opens, and an unknown one says so', async () => {
  const env = await launch();
  try {
    await open(env, '?level=Gap');
    assert.equal(await env.page.getAttribute('#scene', 'data-level'), 'Gap');
    assert.equal(await env.page.inputValue('#level-chooser'), 'Gap');
    await env.page.selectOption('#level-chooser', 'Shove');
    assert.equal(await env.page.getAttribute('#scene', 'data-level'), 'Shove');
    assert.match(env.page.url(), /level=Shove/, 'the URL follows the chooser, so a reload keeps the level');
    await open(env, '?level=NoSuchLevel');
    assert.equal(await env.page.getAttribute('#scene', 'data-level'), 'Basic');
    assert.match(await env.page.textContent('#tip'), /no level 'NoSuchLevel'/);
  } finally {
    await env.close();
  }
});

test('a broken experiment configuration is reported on the status seam', async () => {
  const env = await launch();
  try {
    await env.page.route('**/bad-config.json', (r) =>
      r.fulfill({ contentType: 'application/json', body: JSON.stringify({ levels: ['Basic', 'Nope'] }) }));
    await env.page.goto(`${env.base}?experiment=1&config=bad-config.json`);
    assert.equal(await waitReady(env.page, { ready: false }), 'error');
    assert.match(await env.page.textContent('#error-message'), /levels\[1\]': 'Nope' is not a level/);

    await env.page.route('**/typo-config.json', (r) =>
      r.fulfill({ contentType: 'application/json', body: JSON.stringify({ timeLimit: 30 }) }));
    await env.page.goto(`${env.base}?experiment=1&config=typo-config.json`);
    assert.equal(await waitReady(env.page, { ready: false }), 'error');
    assert.match(await env.page.textContent('#error-message'), /unknown setting 'timeLimit'/);

    await env.page.goto(`${env.base}?experiment=1&config=missing.json`);
    assert.equal(await waitReady(env.page, { ready: false }), 'error');
    assert.match(await env.page.textContent('#error-message'), /missing\.json: 404/);
  } finally {
    await env.close();
  }
});

test('a level file from a URL plays, and a broken one names its error', async () => {
  const env = await launch();
  try {
    const { page } = env;
    const basic = JSON.parse(await readFile(path.join(WEB, '..', 'levels/original/Basic.json'), 'utf8'));
    basic.world.objects.Ball.position = [150, 300];
    await page.route('**/mine/MyLevel.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(basic) }));
    await open(env, '?levelUrl=mine/MyLevel.json');
    assert.equal(await page.getAttribute('#scene', 'data-level'), 'MyLevel');
    const ball = await page.evaluate(() => window.vtools.player.scene.objects.find((o) => o.name === 'Ball').pose);
    assert.deepEqual(ball.slice(0, 2), [150, 300]);

    basic.world.objects.Ball.radius = -3;
    await page.route('**/mine/Broken.json', (r) => r.fulfill({ contentType: 'application/json', body: JSON.stringify(basic) }));
    await page.goto(`${env.base}?levelUrl=mine/Broken.json`);
    assert.equal(await waitReady(page, { ready: false }), 'error');
    assert.match(await page.textContent('#error-message'), /Broken\.json: world\.objects\.Ball\.radius: radius must be positive/);
  } finally {
    await env.close();
  }
});
