// The README's two screenshots (web/img/game.png, web/img/watch.png), made from the page itself:
// `bash web/build.sh && node www-tests/readme-shots.mjs`.
import path from 'node:path';
import { launch, open, selectTool, hover, WEB } from './tests/helpers.mjs';

const env = await launch({ viewport: { width: 1000, height: 700 } });
try {
  const { page } = env;
  await open(env, '?level=Basic');
  await selectTool(page, 'obj2');
  await hover(page, 82, 416); // the ghost of a placement that solves the level
  await page.waitForTimeout(200);
  await page.screenshot({ path: path.join(WEB, 'img', 'game.png') });

  await page.setViewportSize({ width: 1280, height: 800 });
  await open(env, '?watch=1&level=Catapult&seed=2');
  await page.click('#watch-start');
  // The model's thinking up to its second real attempt, then paused for the picture.
  await page.waitForFunction(() => Number(document.getElementById('watch-attempts').dataset.count) >= 2
    || document.getElementById('watch-panel').dataset.state === 'done', null, { timeout: 120000 });
  await page.waitForTimeout(1500); // some proposals for the next attempt
  if (await page.isEnabled('#watch-pause')) await page.click('#watch-pause');
  await page.waitForTimeout(500);
  await page.screenshot({ path: path.join(WEB, 'img', 'watch.png') });
} finally {
  await env.close();
}
