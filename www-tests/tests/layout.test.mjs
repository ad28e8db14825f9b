// The pages fit a phone, a tablet and a laptop: at 390x844, 768x1024 and 1280x800 nothing sticks
// out of the window or is cut off by its own box (header, scene, tools, footer links, the
// experiment's pages, a long error), and the screenshots are kept in artifacts/layout/.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { launch, open, artifact } from './helpers.mjs';

const SIZES = [[390, 844], [768, 1024], [1280, 800]];

/** Elements that stick out of the window horizontally, are clipped by their own box, or (for
 * the ones that must be reachable: header and footer items) lie outside the window. */
function problems() {
  const out = [];
  const vw = document.documentElement.clientWidth, vh = innerHeight;
  if (document.documentElement.scrollWidth > vw + 1) out.push(`page scrolls sideways: ${document.documentElement.scrollWidth} > ${vw}`);
  const name = (el) => el.id ? `#${el.id}` : `${el.tagName.toLowerCase()}.${el.className}`;
  for (const el of document.querySelectorAll('body *')) {
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    const cs = getComputedStyle(el);
    if (cs.visibility === 'hidden') continue;
    if (r.right > vw + 1 || r.left < -1) out.push(`${name(el)} outside the window: ${Math.round(r.left)}..${Math.round(r.right)} of ${vw}`);
    const clips = cs.overflowX !== 'visible' || cs.textOverflow === 'ellipsis';
    // #status ellipsises by design (the page shows the whole error); scrolling boxes scroll.
    if (clips && el.id !== 'status' && !['auto', 'scroll'].includes(cs.overflowX) && el.scrollWidth > el.clientWidth + 1) {
      out.push(`${name(el)} cuts its content: ${el.scrollWidth} > ${el.clientWidth}`);
    }
    if (el.closest('#topbar, #footer') && (r.bottom > vh + 1 || r.top < -1)) out.push(`${name(el)} off screen vertically`);
  }
  return out;
}

async function check(env, label, w, h) {
  await env.page.waitForTimeout(100);
  await artifact(`layout/${label}-${w}x${h}.png`, await env.page.screenshot());
  const p = await env.page.evaluate(problems);
  assert.deepEqual(p, [], `${label} at ${w}x${h}`);
}

for (const [w, h] of SIZES) {
  test(`free play and the experiment fit ${w}x${h}`, async () => {
    const env = await launch({ viewport: { width: w, height: h } });
    try {
      const { page } = env;
      await open(env, '?level=Basic');
      for (const sel of ['#title', '#attempts-box', '#level-chooser', '#mode-link', '#data-links', '#reset-btn']) {
        assert.ok(await page.isVisible(sel), `${sel} visible at ${w}x${h}`);
      }
      await check(env, 'freeplay', w, h);
      // The longest goal texts and widest tool palettes.
      for (const id of ['Falling_A', 'Unbox', 'FridgeMagnet', 'Launch_v2']) {
        await page.selectOption('#level-chooser', id);
        await page.waitForSelector(`#scene[data-level="${id}"]`);
        await check(env, `freeplay-${id}`, w, h);
      }
      await open(env, '?experiment=1&participant=layout-1');
      await check(env, 'consent', w, h);
      await page.click('#page button.primary');
      await check(env, 'instructions', w, h);
      await page.click('#page button.primary');
      await page.waitForSelector('#scene[data-level="Intro"]');
      for (const sel of ['#progress', '#attempts-box', '#next-btn', '#reset-btn']) {
        assert.ok(await page.isVisible(sel), `${sel} visible in the experiment at ${w}x${h}`);
      }
      await check(env, 'experiment-level', w, h);
      // A long configuration error is shown whole on the page, inside the window.
      await page.route('**/long-config.json', (r) => r.fulfill({
        contentType: 'application/json',
        body: JSON.stringify(Object.fromEntries(Array.from({ length: 30 }, (_, i) => [`unknown_setting_number_${i}_${'x'.repeat(40)}`, i]))),
      }));
      await open(env, '?experiment=1&config=long-config.json', { ready: false });
      const msg = await page.$('#error-message');
      assert.ok(msg, 'the error page is shown');
      assert.match(await msg.textContent(), /unknown setting/);
      await msg.scrollIntoViewIfNeeded();
      const r = await msg.boundingBox();
      assert.ok(r.y + r.height <= h && r.x + r.width <= w, `the whole message can be read: ${JSON.stringify(r)}`);
      assert.ok(await page.isHidden('#attempts-box'), 'no stray "Attempts: 0" on the error page');
      await check(env, 'config-error', w, h);
    } finally {
      await env.close();
    }
  });
}
