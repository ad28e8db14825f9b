// Shared by the watch-mode tests: opening the page with the model panel, filling its form,
// waiting for a run to end, downloading its logs, and the native `vtools agent` for the
// expected events.

import { readFile, writeFile, mkdtemp, rm } from 'node:fs/promises';
import { execFileSync } from 'node:child_process';
import os from 'node:os';
import path from 'node:path';
import { open, nativeVtools, REPO } from './helpers.mjs';

/** Opens the watch mode (`query` without the leading '?') and waits for the page and the
 * worker to be ready. */
export async function openWatch(env, query) {
  await open(env, `?${query}`);
  await env.page.waitForSelector('#watch-panel[data-state="idle"]', { timeout: 30000 });
}

/** Fills the form: model, seed, config (an object, or text as typed), record paths. */
export async function configure(page, { model = 'ssup', seed = 0, config = null, paths = false } = {}) {
  await page.selectOption('#watch-model', model);
  await page.fill('#watch-seed', String(seed));
  if (config != null) await page.fill('#watch-config', typeof config === 'string' ? config : JSON.stringify(config));
  else await page.click('#watch-defaults');
  await page.setChecked('#watch-paths', paths);
}

/** Waits until the run is over (or stopped by an error, which fails the caller). */
export async function waitDone(page, timeout = 120000) {
  await page.waitForFunction(() => ['done', 'error'].includes(window.vtools.watch.state()), null, { timeout, polling: 100 });
  const state = await page.evaluate(() => window.vtools.watch.state());
  if (state !== 'done') throw new Error(`the run stopped: ${await page.textContent('#watch-error')}`);
}

/** Clicks a download button and returns the file's text and name. */
export async function downloadText(page, selector) {
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click(selector)]);
  const file = await dl.path();
  return { name: dl.suggestedFilename(), text: await readFile(file, 'utf8') };
}

/** `vtools agent LEVEL --model M --seed S [--config FILE]`: the printed lines. */
export async function nativeAgent(level, model, seed, config = null) {
  const args = ['agent', level, '--model', model, '--seed', String(seed)];
  let dir = null;
  try {
    if (config) {
      dir = await mkdtemp(path.join(os.tmpdir(), 'vtools-agent-'));
      const file = path.join(dir, 'config.json');
      await writeFile(file, JSON.stringify(config));
      args.push('--config', file);
    }
    const out = execFileSync(nativeVtools(), args, { cwd: REPO, encoding: 'utf8', maxBuffer: 64 << 20 });
    return out.trim().split('\n');
  } finally {
    if (dir) await rm(dir, { recursive: true, force: true });
  }
}

/** The event lines of a downloaded run document, as written (one per line). */
export function eventLines(docText) {
  const start = docText.indexOf('"events":[\n');
  const end = docText.indexOf('\n]', start);
  if (start < 0 || end < 0) throw new Error('no events array in the document');
  return docText.slice(start + '"events":[\n'.length, end).split(',\n');
}
