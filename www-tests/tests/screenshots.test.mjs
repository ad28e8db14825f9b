// A screenshot of every level (www-tests/artifacts/levels/ID.png), each checked to show its
// scene: fixed black geometry, the green goal, and the red objects the level has.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, artifact } from './helpers.mjs';

test('every level renders (screenshots in artifacts/levels/)', async (t) => {
  const env = await launch({ viewport: { width: 1100, height: 820 } });
  try {
    const { page } = env;
    await open(env, '?level=Intro');
    const ids = await page.$$eval('#level-chooser option', (os) => os.map((o) => o.value));
    assert.equal(ids.length, 32);
    for (const id of ids) {
      await page.selectOption('#level-chooser', id);
      await page.waitForSelector(`#scene[data-level="${id}"]`);
      await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
      const seen = await page.evaluate(() => {
        const c = document.getElementById('scene');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        const n = { black: 0, red: 0, green: 0, blue: 0 };
        for (let i = 0; i < d.length; i += 4 * 7) {
          const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
          if (r < 60 && g < 60 && b < 60) n.black++;
          else if (r > 180 && g < 90 && b < 90) n.red++;
          else if (g > 170 && g > r + 40 && g > b + 40) n.green++;
          else if (b > 170 && r < 90 && g < 130) n.blue++;
        }
        const s = window.vtools.player.scene;
        const has = (c) => s.objects.some((o) => o.color === c && o.shapes.length);
        return { n, red: has('red'), blue: has('blue'), green: s.objects.some((o) => o.region_color === 'green' || o.color === 'green') };
      });
      assert.ok(seen.n.black > 100, `${id}: fixed objects drawn`);
      assert.equal(seen.n.red > 20, seen.red, `${id}: red objects drawn iff the level has them`);
      assert.equal(seen.n.blue > 20, seen.blue, `${id}: blue objects drawn iff the level has them`);
      assert.equal(seen.n.green > 20, seen.green, `${id}: the goal drawn`);
      await artifact(`levels/${id}.png`, await page.locator('#game').screenshot());
    }
    t.diagnostic(`${ids.length} screenshots in www-tests/artifacts/levels/`);
  } finally {
    await env.close();
  }
});
