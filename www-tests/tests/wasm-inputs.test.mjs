// The wasm API under node (the page's own build, web/pkg): every exported entry point, given
// bad JS values (undefined, null, strings, objects, huge arrays, NaN, infinities) and generated
// garbage, throws a JS Error with the crate's message or returns a result; it never traps (a
// Rust panic would be a RuntimeError: unreachable and poison the instance), and the same
// instance keeps working afterwards. `VTOOLS_FUZZ_CASES` sets the number of generated calls.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { REPO } from './helpers.mjs';

const wasm = await import(path.join(REPO, 'web/pkg/vtools.js'));
wasm.initSync({ module: readFileSync(path.join(REPO, 'web/pkg/vtools_bg.wasm')) });

const BAD = [undefined, null, '', 'obj9', 'x'.repeat(100000), 42, -1, NaN, Infinity, -Infinity, 5e-324, 1e308,
  {}, { tool: 'obj1' }, [], new Array(100000).fill(1), true, () => 1, Symbol('s'), 2n ** 70n];

/** Calls `f`; a thrown value must be an Error (not a trap) with a message. */
function call(what, f) {
  try {
    return { ok: true, value: f() };
  } catch (e) {
    assert.ok(!(e instanceof WebAssembly.RuntimeError), `${what}: trapped (${e})`);
    assert.ok(e instanceof Error || typeof e === 'string', `${what}: threw ${typeof e} ${String(e)}`);
    assert.ok(String(e.message ?? e).length > 0, `${what}: an empty message`);
    return { ok: false, error: e };
  }
}

/** The instance still works: a known solution of Basic solves. */
function stillWorks() {
  const r = wasm.runPlacement('Basic', 'obj2', 82, 416, 11);
  assert.equal(r.outcome.status, 'solved');
}

test('bad JS values at every entry point give Errors with the crate\'s message, never a trap', () => {
  let errors = 0, results = 0;
  const count = (r) => (r.ok ? results++ : errors++);
  for (const a of BAD) {
    for (const b of [a, 'obj1']) {
      count(call(`runPlacement(${String(a)}, ${String(b)})`, () => wasm.runPlacement(a, b, a, a, a)));
      count(call(`new Game(${String(a)})`, () => new wasm.Game(a).free()));
      count(call(`Game.fromJson(${String(a)})`, () => wasm.Game.fromJson(b, a).free()));
      count(call(`AgentHandle(${String(a)})`, () => new wasm.AgentHandle('Basic', a, b, 1n).free()));
    }
    const g = new wasm.Game('Basic');
    try {
      count(call(`check(${String(a)})`, () => g.check(a, a, a)));
      count(call(`place(${String(a)})`, () => g.place(a, a, 300)));
      count(call('tick after a bad place', () => g.tick()));
      g.reset();
    } finally {
      g.free();
    }
    stillWorks();
  }
  // The crate's messages come through.
  const unknown = call('unknown level', () => new wasm.Game('NoSuchLevel'));
  assert.match(String(unknown.error?.message), /NoSuchLevel/);
  const badLevel = call('bad level file', () => wasm.Game.fromJson('mine.json', '{"world": 1}'));
  assert.match(String(badLevel.error?.message), /mine\.json/);
  const badTool = call('bad tool', () => { const g = new wasm.Game('Basic'); try { return g.check('obj9', 300, 300); } finally { g.free(); } });
  assert.ok(badTool.ok ? badTool.value.valid === false && /obj9/.test(badTool.value.reason) : /obj9/.test(badTool.error.message), JSON.stringify(badTool));
  const badCfg = call('bad agent config', () => new wasm.AgentHandle('Basic', 'ssup', '{"n_sims": "four"}', 1n));
  assert.match(String(badCfg.error?.message), /n_sims/);
  stillWorks();
  assert.ok(errors > 20 && results > 5, `${errors} errors, ${results} results`);
});

test('generated coordinates and tool names through a Game: a refusal or a finite run, never a trap', () => {
  const n = Number(process.env.VTOOLS_FUZZ_CASES ?? 300);
  let seed = 12345;
  const rnd = () => ((seed = (seed * 1103515245 + 12345) % 2 ** 31) / 2 ** 31);
  const special = [NaN, Infinity, -Infinity, 5e-324, -0, 1e308, -1e308, 1e15];
  const num = () => (rnd() < 0.7 ? rnd() * 600 : special[Math.floor(rnd() * special.length)]);
  const tools = ['obj1', 'obj2', 'obj3', 'obj1', 'obj2', 'obj3', '', 'OBJ1', 'obj4', '\u{1F600}'];
  const ids = wasm.levels().map((l) => l.id);
  let placed = 0, refused = 0;
  for (let i = 0; i < n; i++) {
    const g = new wasm.Game(ids[Math.floor(rnd() * ids.length)]);
    try {
      const tool = tools[Math.floor(rnd() * tools.length)];
      const [x, y] = [num(), num()];
      const r = call(`place(${tool}, ${x}, ${y})`, () => g.place(tool, x, y));
      if (r.ok && r.value.valid) {
        const out = g.finish();
        assert.ok(Number.isFinite(out.time_s) && out.time_s <= 20.1, JSON.stringify(out));
        assert.ok(Array.from(g.frame()).every(Number.isFinite), 'finite poses');
        placed++;
      } else {
        refused++;
      }
    } finally {
      g.free();
    }
  }
  stillWorks();
  assert.ok(placed > 0 && refused > 0, `${placed} placed, ${refused} refused`);
});
