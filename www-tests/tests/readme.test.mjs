// The README reads as a guide first: its first screen has what this is, the two commands and
// the two screenshots; every picture and file it links exists and every #anchor is a heading.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { REPO, nativeVtools } from './helpers.mjs';

const readme = await readFile(path.join(REPO, 'README.md'), 'utf8');

/** GitHub's heading anchors: lower case, punctuation dropped, spaces to hyphens. */
const anchor = (h) => h.trim().toLowerCase().replace(/[^\w\- ]/g, '').replace(/ /g, '-');

test('the first screen is what this is, the two commands and the screenshots', () => {
  const first = readme.split('\n').slice(0, 45).join('\n');
  assert.match(first, /bash web\/serve\.sh/);
  assert.match(first, /bash tests\/run\.sh/);
  assert.match(first, /web\/img\/game\.png/);
  assert.match(first, /web\/img\/watch\.png/);
  assert.match(first, /minutes/, 'honest times');
  assert.ok(readme.indexOf('## Reference') > 0 && readme.indexOf('## Reference') < readme.indexOf('### Playing in the browser'),
    'the long sections come under Reference');
});

test('every linked file and picture exists and every anchor is a heading', () => {
  const anchors = new Set([...readme.matchAll(/^#+ (.+)$/gm)].map((m) => anchor(m[1])));
  const links = [...readme.matchAll(/\]\(([^)\s]+)\)/g)].map((m) => m[1]).filter((l) => !/^https?:/.test(l));
  assert.ok(links.length > 10);
  for (const l of links) {
    if (l.startsWith('#')) assert.ok(anchors.has(l.slice(1)), `no heading for ${l}`);
    else assert.ok(existsSync(path.join(REPO, l.split('#')[0])), `missing file ${l}`);
  }
});

test('the level table lists every level with its three tools, as vtools levels does', async () => {
  const rows = readme.split('\n').filter((l) => /^\| [A-Z][\w]* \| (original|validation|practice|intro) \|/.test(l));
  assert.equal(rows.length, 32);
  const listed = JSON.parse(execFileSync(nativeVtools(), ['levels', '--json'], { encoding: 'utf8' }));
  const table = rows.map((r) => r.split('|').slice(1, -1).map((c) => c.trim()));
  assert.deepEqual(table, listed.map((l) => [l.id, l.group, ...l.tools.map((t) => t.shape)]), 'the table is what vtools levels says');
  assert.match(readme, /`obj1`, `obj2`, `obj3` are the level's tool\s+slots/);
});
