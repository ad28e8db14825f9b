// A level renders: the canvas is sharp at the device pixel ratio, and the colours at known
// object positions are the level's (black fixed, blue movable, red goal object, green goal,
// grey forbidden region, white background); the palette shows the tools at the scene's scale.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, pixelAt } from './helpers.mjs';

const is = {
  black: ([r, g, b]) => r < 60 && g < 60 && b < 60,
  white: ([r, g, b]) => r > 235 && g > 235 && b > 235,
  red: ([r, g, b]) => r > 180 && g < 90 && b < 90,
  blue: ([r, g, b]) => b > 170 && r < 90 && g < 130,
  green: ([r, g, b]) => g > 170 && g > r + 40 && g > b + 40,
  grey: ([r, g, b]) => Math.abs(r - g) < 12 && Math.abs(g - b) < 12 && r > 150 && r < 215,
};

async function expectColour(page, x, y, kind) {
  const px = await pixelAt(page, x, y);
  assert.ok(is[kind](px), `world (${x}, ${y}) should be ${kind}, got rgb(${px})`);
}

test('Basic renders sharp at devicePixelRatio 2 with the level colours', async () => {
  const env = await launch({ deviceScaleFactor: 2, viewport: { width: 1000, height: 760 } });
  try {
    await open(env, '?level=Basic');
    const { page } = env;
    const box = await page.evaluate(() => {
      const c = document.getElementById('scene');
      const r = c.getBoundingClientRect();
      return { cssW: r.width, cssH: r.height, w: c.width, h: c.height, dpr: devicePixelRatio };
    });
    assert.equal(box.dpr, 2);
    assert.equal(box.w, Math.round(box.cssW * 2), 'backing store at device resolution');
    assert.equal(box.cssW, box.cssH, 'the original square 600 x 600 proportions');
    assert.ok(box.cssW >= 400 && box.cssW <= 760, `scene fills the window (${box.cssW} px)`);

    // Basic: a table 0..300 x 0..200, the ball (r 15) at (100, 215), the goal container
    // 330..375 x 5..100 with a green interior, walls 10 px thick.
    await expectColour(page, 150, 100, 'black'); // table
    await expectColour(page, 100, 215, 'red'); // ball
    await expectColour(page, 352, 50, 'green'); // goal interior
    await expectColour(page, 330, 60, 'black'); // container wall: a thick line
    await expectColour(page, 450, 450, 'white'); // background
    await expectColour(page, 500, 300, 'white');
  } finally {
    await env.close();
  }
});

test('blue movable objects, grey forbidden regions and the palette', async () => {
  const env = await launch({ deviceScaleFactor: 1.5, viewport: { width: 1200, height: 900 } });
  try {
    const { page } = env;
    await open(env, '?level=Chaining');
    const scene = await page.evaluate(() => window.vtools.player.scene);
    const block = scene.blocks[0].points;
    const cx = block.reduce((s, p) => s + p[0], 0) / block.length, cy = block.reduce((s, p) => s + p[1], 0) / block.length;
    await expectColour(page, cx, cy, 'grey');

    await open(env, '?level=Falling_A');
    const s2 = await page.evaluate(() => window.vtools.player.scene);
    const cont = s2.objects.find((o) => o.name === 'Container');
    assert.ok(cont.dynamic && cont.color === 'blue');
    // A point inside its bottom wall (points (250,200) to (350,200), 8 px wide), in world
    // coordinates: the wall quads are relative to the body pose.
    const wall = cont.shapes[1].points;
    const wx = wall.reduce((s, p) => s + p[0], 0) / 4 + cont.pose[0], wy = wall.reduce((s, p) => s + p[1], 0) / 4 + cont.pose[1];
    await expectColour(page, wx, wy, 'blue');

    // Three tools, drawn blue, at the scene's pixels per world unit.
    const tiles = await page.evaluate(() => {
      const scene = document.getElementById('scene');
      const k = scene.getBoundingClientRect().width / window.vtools.player.scene.width;
      return [...document.querySelectorAll('button.tool canvas')].map((c) => {
        const ctx = c.getContext('2d');
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        let blue = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 200 && d[i + 2] > 170 && d[i] < 90) blue++;
        return { blue, cssPerWorld: c.getBoundingClientRect().width / window.vtools.player.tileWorld, k };
      });
    });
    assert.equal(tiles.length, 3);
    for (const t of tiles) {
      assert.ok(t.blue > 50, 'the tool is drawn');
      assert.ok(Math.abs(t.cssPerWorld - t.k) / t.k < 0.02, `tools to scale: ${t.cssPerWorld} vs ${t.k}`);
    }
  } finally {
    await env.close();
  }
});
