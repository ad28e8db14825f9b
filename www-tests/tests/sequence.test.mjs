// The experiment's level sequence (web/prng.js): the paper's protocol, seeded by the
// participant id. Pure JS, so it runs in node without a browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { protocolSequence, listSequence, hashString, mulberry32, UNMATCHED, PAIRS } from '../../web/prng.js';

test('the same participant id always gets the same sequence', () => {
  for (const id of ['Subj_1', '5f1a2b3c4d5e6f7a8b9c0d1e', 'participant with spaces']) {
    assert.deepEqual(protocolSequence(id), protocolSequence(id));
  }
});

test('the protocol: 8 unmatched levels, one variant of each pair, FridgeMagnet once', () => {
  const slots = new Set();
  const variants = new Set();
  for (let i = 0; i < 200; i++) {
    const seq = protocolSequence(`p${i}`);
    assert.equal(seq.length, 15);
    assert.equal(new Set(seq).size, 15, 'no level twice');
    for (const u of UNMATCHED) assert.ok(seq.includes(u), `${u} missing`);
    for (const p of PAIRS) {
      const chosen = seq.filter((s) => s === `${p}_A` || s === `${p}_B`);
      assert.equal(chosen.length, 1, `exactly one of ${p}_A/B`);
      variants.add(chosen[0]);
    }
    assert.equal(seq.filter((s) => s === 'FridgeMagnet').length, 1);
    slots.add(seq.indexOf('FridgeMagnet'));
  }
  // Over 200 ids every variant and many FridgeMagnet positions must occur: the draws are used.
  assert.equal(variants.size, 12);
  assert.ok(slots.size >= 12, `FridgeMagnet only at ${[...slots]}`);
  assert.notDeepEqual(protocolSequence('a'), protocolSequence('b'));
});

test('the PRNG is the published mulberry32 and the values are pinned', () => {
  // The reference implementation as published (bryc/code, PRNGs.md), verbatim in style.
  function reference(a) {
    return function () {
      var t = (a += 0x6d2b79f5);
      t = Math.imul(t ^ (t >>> 15), t | 1);
      t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
      return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
    };
  }
  for (const seed of [0, 1, 12345, 0xffffffff, hashString('Subj_1')]) {
    const ours = mulberry32(seed), ref = reference(seed);
    for (let i = 0; i < 1000; i++) assert.equal(ours(), ref(), `seed ${seed}, draw ${i}`);
  }
  // Pinned: changing the hash or the generator would silently change every participant's order.
  const r = mulberry32(12345);
  assert.deepEqual([r(), r(), r()].map((v) => v.toFixed(8)), ['0.97972827', '0.30675226', '0.48420542']);
  assert.deepEqual(protocolSequence('Subj_1').slice(0, 4), ['Unbox', 'Gap', 'Towers_B', 'Unsupport']);
  assert.deepEqual(listSequence('x', ['a', 'b', 'c'], false), ['a', 'b', 'c']);
  assert.deepEqual([...listSequence('x', ['a', 'b', 'c', 'd'], true)].sort(), ['a', 'b', 'c', 'd']);
});
