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
    assert.ok(e instanceof Error, `${what}: threw ${typeof e} ${String(e)}`);
    assert.ok(String(e.message).length > 0, `${what}: an empty message`);
    return { ok: false, error: e };
  }
}

/** The instance still works: a known solution of Basic solves. */
function stillWorks() {
  const r = wasm.runPlacement('Basic', 'obj2', 82, 416, 11);
  assert.equal(r.outcome.status, 'solved');
}

const BASIC = wasm.levelJson('Basic');
const kind = (v) => (v === null ? 'null' : typeof v);
const short = (v) => (typeof v === 'string' && v.length > 20 ? `'x' * ${v.length}` : Array.isArray(v) && v.length > 20 ? `Array(${v.length})` : typeof v === 'symbol' ? 'Symbol' : `${typeof v === 'bigint' ? `${v}n` : JSON.stringify(v) ?? String(v)}`);
const CSV = 'ID,Trial,AttemptNum,Tool,PosX,PosY,Time,SuccessTrial,TrialOrder,SuccessPlace,Robust\nS,Basic,0,obj2,82.0,416.0,1,True,1,True,True\n';
/** A refused placement: the reason names the coordinate's problem or the tool. */
const REFUSAL = /not a finite number|outside the scene|overlaps|unknown tool/;

/**
 * What each argument of each export is and what a bad value there must give:
 *  - a string argument (taken as a JsValue by src/wasm.rs): any non-string is an Error whose
 *    message is exactly "NAME must be a string, got TYPE"; a wrong string is `str(r)`: an Error
 *    matching the RegExp, or a result the function accepts;
 *  - a number argument (f64/u32/usize): the glue converts it with ToNumber, so a symbol or a
 *    BigInt is the engine's TypeError, and anything else a result `num(r)` checks (a refused
 *    placement, an empty bench...) or the crate's Error matching `numErr`;
 *  - a BigInt argument (u64 seed): the engine's ToBigInt, an Error naming BigInt when it refuses;
 *  - the point list (Vec<f64>): the glue copies an array-like (undefined and null are the
 *    engine's TypeError); non-points there give only refusals (0).
 */
const S = (name, valid, str) => ({ name, valid, type: 'string', str });
const N = (name, valid, num, numErr) => ({ name, valid, type: 'number', num, numErr });
const SEED = { name: 'seed', valid: 7n, type: 'bigint' };
const anyGame = (g) => { assert.ok(g instanceof wasm.Game); g.free(); };
const anyAgent = (a) => { assert.ok(a instanceof wasm.AgentHandle); a.free(); };
const game = new wasm.Game('Basic');
const EXPORTS = [
  { name: 'runPlacement', call: (a) => wasm.runPlacement(...a),
    args: [S('level', 'Basic', /unknown level/), S('tool', 'obj2', (r) => assert.match(r.outcome.reason, /unknown tool/)),
      N('x', 82, (r) => assert.ok(['invalid', 'solved', 'not_solved'].includes(r.outcome.status))),
      N('y', 416, (r) => assert.ok(['invalid', 'solved', 'not_solved'].includes(r.outcome.status))),
      N('every', 11, (r) => assert.equal(r.outcome.status, 'solved'))],
    works: (r) => assert.equal(r.outcome.status, 'solved') },
  { name: 'new Game', call: (a) => new wasm.Game(...a), args: [S('level', 'Basic', /unknown level/)],
    works: (g) => { assert.equal(g.scene().id, 'Basic'); g.free(); } },
  { name: 'Game.fromJson', call: (a) => wasm.Game.fromJson(...a),
    args: [S('file', 'mine.json', anyGame), S('level file text', BASIC, /mine\.json/)],
    works: (g) => { assert.equal(g.scene().id, 'mine'); g.free(); } },
  // The same game for every check and place (reset after each), then it plays the solution.
  { name: 'Game.check', call: (a) => game.check(...a),
    args: [S('tool', 'obj2', (r) => assert.match(r.reason, /unknown tool/)),
      N('x', 82, (r) => assert.ok(r.valid || REFUSAL.test(r.reason), r.reason)),
      N('y', 416, (r) => assert.ok(r.valid || REFUSAL.test(r.reason), r.reason))],
    works: (r) => assert.equal(r.valid, true) },
  { name: 'Game.place', call: (a) => { try { return game.place(...a); } finally { game.reset(); } },
    args: [S('tool', 'obj2', (r) => assert.match(r.reason, /unknown tool/)),
      N('x', 82, (r) => assert.ok(r.valid || REFUSAL.test(r.reason), r.reason)),
      N('y', 416, (r) => assert.ok(r.valid || REFUSAL.test(r.reason), r.reason))],
    works: () => {
      assert.equal(game.phase(), 'idle');
      assert.equal(game.place('obj2', 82, 416).valid, true);
      assert.equal(game.finish().status, 'solved');
      game.reset();
    } },
  { name: 'new AgentHandle', call: (a) => new wasm.AgentHandle(...a),
    args: [S('level', 'Basic', /unknown level/), S('model', 'ssup', /unknown model/), S('config', '{}', /agent config/), SEED],
    works: (a) => { assert.equal(a.config().n_sims, wasm.agentDefaults().n_sims); JSON.parse(a.step()); a.free(); } },
  { name: 'AgentHandle.fromJson', call: (a) => wasm.AgentHandle.fromJson(...a),
    args: [S('file', 'mine.json', anyAgent), S('level file text', BASIC, /mine\.json/), S('model', 'ssup', /unknown model/),
      S('config', '{}', /agent config/), SEED],
    works: (a) => { assert.equal(a.policy().tools.length, 3); JSON.parse(a.step()); a.free(); } },
  { name: 'benchPlacements', call: (a) => wasm.benchPlacements(...a),
    args: [S('csv', CSV, /placements\.csv/),
      N('per_level', 1, (r) => assert.ok(r.placements <= 1))],
    works: (r) => assert.equal(r.placements, 1) },
  { name: 'levelJson', call: (a) => wasm.levelJson(...a), args: [S('level', 'Basic', /there is no level/)],
    works: (t) => assert.equal(JSON.parse(t).toolNames.length, 3) },
  { name: 'validateLevel', call: (a) => wasm.validateLevel(...a),
    // A wrong file text is an answer naming the file, not an Error (the studio shows it).
    args: [S('file', 'mine.json', (r) => assert.equal(r.ok, true)),
      S('level file text', BASIC, (r) => { assert.equal(r.ok, false); assert.match(r.text, /mine\.json/); })],
    works: (r) => assert.deepEqual([r.ok, r.tools], [true, ['obj1', 'obj2', 'obj3']]) },
  { name: 'gridPoints', call: (a) => wasm.gridPoints(...a),
    args: [S('file', 'mine.json', (r) => assert.equal(r.length, 242)), S('level file text', BASIC, /mine\.json/),
      N('step', 50, (r) => assert.ok(r.length <= 2 * 599 * 599), /grid step must be a positive number|more than 1000000/)],
    works: (r) => assert.equal(r.length, 2 * 11 * 11) },
  { name: 'gridChunk', call: (a) => wasm.gridChunk(...a),
    args: [S('file', 'mine.json', (r) => assert.deepEqual([...r], [2])), S('level file text', BASIC, /mine\.json/),
      S('tool', 'obj2', /the level has no tool/), { name: 'xy', valid: [82, 416], type: 'points' }],
    works: (r) => assert.deepEqual([...r], [2]) },
];

/** Whether the wasm ABI's ToBigInt takes `v` (BigInts, booleans, and what converts to an
 * integer string: '' and [] are 0n); numbers, undefined, null and symbols are refused. */
function bigintOk(v) {
  if (typeof v === 'bigint' || typeof v === 'boolean') return true;
  if (typeof v !== 'string' && (typeof v !== 'object' || v === null)) return false;
  try {
    BigInt(`${v}`);
    return true;
  } catch {
    return false;
  }
}

/** Checks one call with `bad` as argument `arg`; returns 'error' or 'result'. */
function checkBad(e, arg, bad) {
  const args = e.args.map((a) => (a === arg ? bad : a.valid));
  const what = `${e.name}: ${arg.name} = ${short(bad)}`;
  const r = call(what, () => e.call(args));
  const engineError = (re) => {
    assert.ok(!r.ok && r.error instanceof TypeError, `${what}: expected the engine's TypeError`);
    assert.match(r.error.message, re, what);
  };
  if (arg.type === 'string') {
    if (typeof bad !== 'string') {
      assert.ok(!r.ok, `${what}: accepted`);
      assert.equal(r.error.message, `${arg.name} must be a string, got ${kind(bad)}`, what);
    } else if (arg.str instanceof RegExp) {
      assert.ok(!r.ok, `${what}: accepted`);
      assert.match(r.error.message, arg.str, what);
    } else {
      assert.ok(r.ok, `${what}: ${r.error}`);
      arg.str(r.value);
    }
  } else if (arg.type === 'number') {
    if (typeof bad === 'symbol' || typeof bad === 'bigint') engineError(/convert/i);
    else if (r.ok) arg.num(r.value);
    else assert.match(r.error.message, arg.numErr ?? /^$/, what);
  } else if (arg.type === 'bigint') {
    if (bigintOk(bad)) {
      assert.ok(r.ok, `${what}: ${r.error}`);
      r.value.free();
    } else {
      assert.ok(!r.ok && (r.error instanceof TypeError || r.error instanceof SyntaxError), `${what}: expected the engine's error`);
      assert.match(r.error.message, /BigInt/, what);
    }
  } else if (arg.type === 'points') {
    if (bad == null) engineError(/undefined|null/);
    else if (r.ok) assert.ok([...r.value].every((v) => v === 0), `${what}: ${[...r.value]}`);
    else assert.match(r.error.message, /pairs/, what);
  }
  return r.ok ? 'result' : 'error';
}

test('bad JS values in every argument of every export: the crate\'s Error naming the argument, never a trap', () => {
  const tally = { error: 0, result: 0 };
  let cases = 0;
  for (const e of EXPORTS) {
    for (const arg of e.args) {
      for (const bad of BAD) {
        tally[checkBad(e, arg, bad)]++;
        cases++;
      }
    }
    // The same module (and game) after the refusals: a valid call works.
    const r = call(`${e.name}: a valid call`, () => e.call(e.args.map((a) => a.valid)));
    assert.ok(r.ok, `${e.name}: ${r.error}`);
    e.works(r.value);
    stillWorks();
  }
  const args = EXPORTS.reduce((n, e) => n + e.args.length, 0);
  assert.equal(cases, args * BAD.length);
  console.log(`wasm inputs: ${EXPORTS.length} exports, ${args} arguments x ${BAD.length} bad values = ${cases} calls ` +
    `(${tally.error} Errors, ${tally.result} results)`);
  assert.ok(tally.error > tally.result, JSON.stringify(tally));
});

test('gridPoints refuses steps that are not a positive size or give more than 1,000,000 points', () => {
  for (const step of [0, -1, NaN, Infinity, -Infinity]) {
    const r = call(`gridPoints(${step})`, () => wasm.gridPoints('mine.json', BASIC, step));
    assert.match(String(r.error?.message), /grid step must be a positive number of pixels/, `step ${step}`);
  }
  for (const step of [1e-20, 5e-324, 0.001, 0.5]) {
    const r = call(`gridPoints(${step})`, () => wasm.gridPoints('mine.json', BASIC, step));
    assert.match(String(r.error?.message), /more than 1000000; use a step of at least 0\.60 px/, `step ${step}`);
  }
  const xy = wasm.gridPoints('mine.json', BASIC, 50);
  assert.equal(xy.length, 2 * 11 * 11);
  assert.deepEqual([xy[0], xy[1], xy.at(-2), xy.at(-1)], [50, 50, 550, 550]);
});

test('the exports without arguments work after the refusals', () => {
  assert.ok(wasm.levels().some((l) => l.id === 'Basic'));
  assert.equal(wasm.agentModels()[0].name, 'ssup');
  assert.equal(typeof wasm.agentDefaults().n_sims, 'number');
  const g = new wasm.Game('Basic');
  try {
    assert.equal(g.place('obj2', 82, 416).valid, true);
    assert.equal(g.tick().phase, 'running');
    assert.equal(g.stepFrames().length, g.stepsPerTick * g.frame().length);
    assert.equal(g.tickSeconds, 0.1);
    assert.throws(() => g.place('obj2', 300, 300), /already placed/);
    assert.equal(g.finish().status, 'solved');
  } finally {
    g.free();
  }
  stillWorks();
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
