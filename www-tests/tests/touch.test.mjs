// Touch screens: tapping a tool and then the scene places it (Pointer Events with
// pointerType "touch"), on a narrow portrait screen where the palette sits below the scene.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, worldToClient, waitRunEnd, rows } from './helpers.mjs';

test('tap to choose a tool and tap to place it on a phone-sized screen', async () => {
  const env = await launch({ viewport: { width: 390, height: 780 }, deviceScaleFactor: 3, hasTouch: true });
  try {
    const { page } = env;
    await open(env, '?level=Intro&speed=20');
    const layout = await page.evaluate(() => {
      const s = document.getElementById('scene').getBoundingClientRect();
      const t = document.querySelector('button.tool').getBoundingClientRect();
      return { sceneW: s.width, sceneBottom: s.bottom, toolTop: t.top, vw: innerWidth };
    });
    assert.ok(layout.sceneW <= layout.vw && layout.sceneW > 300, `scene fits the width (${layout.sceneW})`);
    assert.ok(layout.toolTop >= layout.sceneBottom, 'palette below the scene in portrait');
    await page.tap('button.tool[data-tool="obj3"]');
    assert.equal(await page.getAttribute('button.tool[data-tool="obj3"]', 'aria-pressed'), 'true');
    const p = await worldToClient(page, 60, 540);
    await page.touchscreen.tap(p.x, p.y);
    assert.equal(await waitRunEnd(page), 'solved');
    const [r] = await rows(page);
    assert.equal(r.Tool, 'obj3');
    // One CSS pixel is about 1.6 world units here; the tap lands within one pixel.
    assert.ok(Math.abs(r.PosX - 60) < 2 && Math.abs(r.PosY - 540) < 2, `placed at (${r.PosX}, ${r.PosY})`);
  } finally {
    await env.close();
  }
});
