// A Virtual Tools level as one trial of a jsPsych 8 study (https://www.jspsych.org): the
// `VirtualToolsPlugin` class, and `placementsCSV`, which flattens the trials' rows (from
// `jsPsych.data.get()`, its `.csv()` or `.json()` text, or an array of trial data) into a
// CSV of the published placement schema that `vtools replay --placements` reads.
//
// It plays the level with the game's own modules (play.js, log.js) and wasm (pkg/vtools.js),
// so its rows are the experiment mode's rows (same columns, same values; Mode = "jspsych").
// No import of 'jspsych' is needed: the module works beside jsPsych's browser build (script
// tags, `initJsPsych`) and beside its ES module build alike. The game and the wasm module are
// loaded on the first trial, so importing this module costs nothing (and works under node,
// for `placementsCSV`).
//
// Reload: jsPsych keeps no state across page loads, and neither does this plugin's trial: a
// reload restarts the timeline, and the level that was on screen is played again from the
// start. The rows of the trial in progress are journalled in localStorage after every
// placement and outcome; `VirtualToolsPlugin.recoverInterrupted()` returns the trials a reload
// (or crash) cut off, with a cut-off run completed by simulation (RunEnd = interrupted).

import { ROW_COLUMNS, toCSV, markTrialSolved } from './log.js';

/** jsPsych's ParameterType enum (identical in jsPsych 7 and 8; a test checks it against the
 * installed jsPsych), so that this module needs no import of 'jspsych'. */
export const ParameterType = Object.freeze({
  BOOL: 0, STRING: 1, INT: 2, FLOAT: 3, FUNCTION: 4, KEY: 5, KEYS: 6, SELECT: 7, HTML_STRING: 8, IMAGE: 9,
  AUDIO: 10, VIDEO: 11, OBJECT: 12, COMPLEX: 13, TIMELINE: 14,
});

export const TRIAL_TYPE = 'virtual-tools';
/** The `trial_type` of a record returned by `recoverInterrupted` (not a jsPsych trial). */
export const INTERRUPTED_TYPE = 'virtual-tools-interrupted';
const VERSION = '1.0.0';
const JOURNAL_PREFIX = 'vtools:jspsych:in-progress:';

const info = {
  name: TRIAL_TYPE,
  version: VERSION,
  parameters: {
    /** A built-in level id (`Intro`, `FridgeMagnet`, `Basic`, ..., see the README's level table). One of
     * `level`, `level_json` and `level_url` must be given. */
    level: { type: ParameterType.STRING, default: null },
    /** A level file in the authors' schema: the parsed object or its JSON text. */
    level_json: { type: ParameterType.OBJECT, default: null },
    /** The URL of a level file in the authors' schema (fetched when the trial starts). The level's id (the
     * rows' Trial) is the file's name without .json. */
    level_url: { type: ParameterType.STRING, default: null },
    /** The id (the rows' Trial) of a level given as `level_json`. */
    level_id: { type: ParameterType.STRING, default: 'level_json' },
    /** Seconds after which the Next button appears (a soft limit: the participant may go on trying until
     * pressing it). null: no Next without a solution. */
    time_limit_s: { type: ParameterType.FLOAT, default: 120 },
    /** The trial ends once this many placements have been made and the last run is over. null: no cap. */
    max_placements: { type: ParameterType.INT, default: null },
    /** true: the trial ends when the level is solved (after `feedback_duration`); false: the level locks
     * and Next appears. */
    end_on_solve: { type: ParameterType.BOOL, default: true },
    /** Show the "Success!" banner when the level is solved. */
    show_success: { type: ParameterType.BOOL, default: true },
    /** ms the outcome stays on screen before the trial ends by itself (on a solve, or after the run of
     * the last allowed placement). */
    feedback_duration: { type: ParameterType.INT, default: 1500 },
    /** CSS px per world unit (1: the original 600 px scene); null fits the scene to the window. */
    scale: { type: ParameterType.FLOAT, default: null },
    /** Level time runs this many times faster than real time. For tests only: participants play at 1. */
    speed: { type: ParameterType.FLOAT, default: 1 },
    /** ms a failed run stays on screen before the level resets by itself. */
    auto_reset_ms: { type: ParameterType.INT, default: 1500 },
    /** The rows' ID. null: the URL's PROLIFIC_PID or participant, else empty. */
    participant_id: { type: ParameterType.STRING, default: null },
    /** The rows' StudyID and SessionID. null: the URL's STUDY_ID and SESSION_ID, else empty. */
    study_id: { type: ParameterType.STRING, default: null },
    session_id: { type: ParameterType.STRING, default: null },
    /** The rows' TrialOrder. null: the number of Virtual Tools trials this jsPsych instance ran before
     * (0, 1, 2, ...: with a practice level first, as in the experiment mode). */
    trial_order: { type: ParameterType.INT, default: null },
    /** HTML shown above the level (e.g. "Level 2 of 4"). */
    prompt: { type: ParameterType.HTML_STRING, default: null },
    /** The label of the Next button. */
    next_label: { type: ParameterType.STRING, default: 'Next' },
  },
  data: {
    /** The level's id. */
    level: { type: ParameterType.STRING },
    /** Whether the participant saw the level solved. */
    solved: { type: ParameterType.BOOL },
    /** The number of placements (= rows). */
    placements: { type: ParameterType.INT },
    /** ms from the level appearing to the end of the trial. */
    rt: { type: ParameterType.INT },
    /** ms from the level appearing to "Success!" (null if not solved). */
    time_to_solve: { type: ParameterType.INT },
    /** What ended the trial: "solved", "next" (the Next button) or "max_placements". */
    ended_by: { type: ParameterType.STRING },
    /** Whether the time limit had passed when the trial ended. */
    time_limit_reached: { type: ParameterType.BOOL },
    /** The rows' TrialOrder, ID, StudyID and SessionID. */
    trial_order: { type: ParameterType.INT },
    participant_id: { type: ParameterType.STRING },
    study_id: { type: ParameterType.STRING },
    session_id: { type: ParameterType.STRING },
    /** One row per placement in the published schema (web/log.js ROW_COLUMNS): ID, Trial, AttemptNum, Tool,
     * PosX, PosY, Time, SuccessTrial, TrialOrder, SuccessPlace, RunEnd, StudyID, SessionID, Mode, Timestamp. */
    rows: { type: ParameterType.COMPLEX, array: true },
  },
};

// ----- the game and the wasm module, loaded once on the first trial ---------------------

let engine = null;
let wasmMemory = null;
function loadEngine() {
  engine ??= (async () => {
    const [mod, play] = await Promise.all([import('./pkg/vtools.js'), import('./play.js')]);
    const exports = await mod.default();
    wasmMemory = exports?.memory ?? null;
    return { wasm: mod, LevelPlayer: play.LevelPlayer, ids: new Set(mod.levels().map((l) => l.id)) };
  })();
  engine.catch(() => {
    engine = null;
  });
  return engine;
}

/** One id per page load: the journal of a trial in progress names the load it belongs to. */
const LOAD_ID = `${Date.now().toString(36)}-${Math.random().toString(36).slice(2, 10)}`;
const trialCounts = new WeakMap(); // jsPsych instance -> Virtual Tools trials started
let livePlayers = 0;

function urlParam(...names) {
  if (typeof location === 'undefined') return null;
  const p = new URLSearchParams(location.search);
  for (const n of names) if (p.get(n)) return p.get(n);
  return null;
}

/** Adds jspsych-vtools.css to the page unless it is there; resolves once it applies (the layout
 * measures styled elements), or failed to load (then the trial is unstyled, not stuck). An
 * example's own <link> to it counts. */
let stylesheet = null;
function ensureStylesheet() {
  const href = new URL('./jspsych-vtools.css', import.meta.url).href;
  const present = [...document.querySelectorAll('link[rel="stylesheet"]')].find((l) => l.href === href);
  if (present?.sheet) return Promise.resolve();
  if (present && !stylesheet) {
    stylesheet = new Promise((resolve) => {
      present.addEventListener('load', resolve, { once: true });
      present.addEventListener('error', resolve, { once: true });
      setTimeout(resolve, 3000); // it may have failed before we listened
    });
  }
  if (!stylesheet) {
    stylesheet = new Promise((resolve) => {
      const link = document.createElement('link');
      link.rel = 'stylesheet';
      link.href = href;
      link.addEventListener('load', resolve, { once: true });
      link.addEventListener('error', resolve, { once: true });
      document.head.append(link);
    });
  }
  return stylesheet;
}

function el(tag, cls, attrs = {}) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v);
  }
  return e;
}

function showError(display_element, e) {
  display_element.replaceChildren(el('p', 'vtools-error', { role: 'alert', text: `The level could not be played: ${e?.message ?? e}` }));
}

const storage = () => {
  try {
    return typeof localStorage === 'undefined' ? null : localStorage;
  } catch {
    return null;
  }
};

/** Checks the trial's parameters; every problem is named. */
function checkParams(t, ids) {
  const fail = (m) => {
    throw new Error(`virtual-tools trial: ${m}`);
  };
  const given = ['level', 'level_json', 'level_url'].filter((k) => t[k] != null);
  if (given.length !== 1) {
    fail(given.length ? `give only one of level, level_json and level_url (got ${given.join(', ')})`
      : 'give one of level (a built-in id), level_json or level_url');
  }
  if (t.level != null && !ids.has(t.level)) fail(`'${t.level}' is not a built-in level (known: ${[...ids].join(', ')})`);
  const num = (k, { int = false, positive = false, nullable = true } = {}) => {
    const v = t[k];
    if (v == null && nullable) return;
    if (typeof v !== 'number' || !Number.isFinite(v) || v < 0 || (positive && v <= 0) || (int && !Number.isInteger(v))) {
      fail(`'${k}' must be ${int ? 'an integer' : 'a number'} ${positive ? '> 0' : '>= 0'}${nullable ? ' or null' : ''}, got ${JSON.stringify(v)}`);
    }
  };
  num('time_limit_s');
  num('max_placements', { int: true, positive: true });
  num('feedback_duration', { int: true, nullable: false });
  num('auto_reset_ms', { int: true, nullable: false });
  num('scale', { positive: true });
  num('speed', { positive: true, nullable: false });
  num('trial_order', { int: true });
  for (const k of ['end_on_solve', 'show_success']) if (typeof t[k] !== 'boolean') fail(`'${k}' must be true or false`);
  if (typeof t.level_id !== 'string' || !/^[A-Za-z0-9_.-]+$/.test(t.level_id)) {
    fail(`'level_id' must be a name of letters, digits, '_', '-' or '.', got ${JSON.stringify(t.level_id)}`);
  }
}

async function levelSpec(t) {
  if (t.level != null) return t.level;
  if (t.level_json != null) {
    // The level's id is the file name's stem (src/level.rs).
    return { file: `${t.level_id}.json`, json: typeof t.level_json === 'string' ? t.level_json : JSON.stringify(t.level_json) };
  }
  let res;
  try {
    res = await fetch(t.level_url);
  } catch (e) {
    throw new Error(`virtual-tools trial: could not load the level ${t.level_url}: ${e.message}`);
  }
  if (!res.ok) throw new Error(`virtual-tools trial: could not load the level ${t.level_url}: ${res.status} ${res.statusText}`);
  return { file: t.level_url, json: await res.text() };
}

export class VirtualToolsPlugin {
  static info = info;

  constructor(jsPsych) {
    this.jsPsych = jsPsych;
  }

  /** The id of this page load (journals of trials in progress carry it). */
  static get loadId() {
    return LOAD_ID;
  }

  /** For tests and debugging: players not yet disposed, and the wasm module's memory. */
  static get debug() {
    return { livePlayers, wasmMemoryBytes: wasmMemory?.buffer.byteLength ?? null, loadId: LOAD_ID };
  }

  /**
   * The trials an earlier page load left unfinished (a reload, a crash, a closed tab), each
   * `{trial_type: "virtual-tools-interrupted", level, trial_order, participant_id, study_id,
   * session_id, load_id, started_at, saved_at, rows}`, oldest first. A placement whose run was
   * cut off is completed by simulating it (RunEnd = interrupted; SuccessPlace its outcome;
   * SuccessTrial unchanged: the participant did not see it). The journals are removed unless
   * `{keep: true}`. Journals of this page load's own trial in progress are left alone.
   */
  static async recoverInterrupted({ keep = false } = {}) {
    const ls = storage();
    if (!ls) return [];
    const keys = [];
    for (let i = 0; i < ls.length; i++) {
      const k = ls.key(i);
      if (k?.startsWith(JOURNAL_PREFIX) && !k.endsWith(`:${LOAD_ID}`)) keys.push(k);
    }
    if (!keys.length) return [];
    const { wasm } = await loadEngine();
    const out = [];
    for (const k of keys) {
      let j;
      try {
        j = JSON.parse(ls.getItem(k));
      } catch {
        continue; // unreadable: left in place for the researcher
      }
      let error = null;
      for (const r of j.rows ?? []) {
        if (r.RunEnd !== 'pending') continue;
        const src = j.source;
        let g = null;
        try {
          g = typeof src === 'string' ? new wasm.Game(src) : wasm.Game.fromJson(src.file, src.json);
          const placed = g.place(r.Tool, r.PosX, r.PosY);
          r.SuccessPlace = placed.valid && g.finish().status === 'solved';
          r.RunEnd = 'interrupted';
        } catch (e) {
          error = String(e?.message ?? e); // the row stays 'pending': its outcome is unknown
        } finally {
          g?.free();
        }
      }
      out.push({
        trial_type: INTERRUPTED_TYPE, level: j.level, trial_order: j.trial_order, participant_id: j.participant_id,
        study_id: j.study_id, session_id: j.session_id, load_id: j.load_id, started_at: j.started_at,
        saved_at: j.saved_at, rows: j.rows ?? [], ...(error ? { error } : {}),
      });
      if (!keep) ls.removeItem(k);
    }
    return out.sort((a, b) => String(a.started_at).localeCompare(String(b.started_at)));
  }

  async trial(display_element, trial, on_load) {
    let wasm, LevelPlayer, spec;
    try {
      let ids;
      ({ wasm, LevelPlayer, ids } = await loadEngine());
      checkParams(trial, ids);
      spec = await levelSpec(trial);
    } catch (e) {
      // A study that cannot go on: say so on the page (the timeline's promise rejects with it).
      showError(display_element, e);
      throw e;
    }
    await ensureStylesheet();

    const jsPsych = this.jsPsych;
    const autoOrder = trialCounts.get(jsPsych) ?? 0;
    trialCounts.set(jsPsych, autoOrder + 1);
    const order = trial.trial_order ?? autoOrder;
    const pid = trial.participant_id ?? urlParam('PROLIFIC_PID', 'participant') ?? '';
    const studyId = trial.study_id ?? urlParam('STUDY_ID') ?? '';
    const sessionId = trial.session_id ?? urlParam('SESSION_ID') ?? '';

    // ----- the view: the game's elements, as LevelPlayer expects them ---------------------
    const root = el('div', 'vtools-trial', { 'data-show-success': String(trial.show_success) });
    const prompt = el('div', 'vtools-prompt');
    if (trial.prompt != null) prompt.innerHTML = trial.prompt;
    else prompt.hidden = true;
    const game = el('div', 'vtools-game');
    const col = el('div', 'vtools-scene-col');
    const head = el('div', 'vtools-head');
    const goal = el('div', 'vtools-goal');
    const attemptsBox = el('div', 'vtools-attempts', { text: 'Attempts: ' });
    const attempts = el('b', 'vtools-attempt-count', { text: '0' });
    attemptsBox.append(attempts);
    head.append(goal, attemptsBox);
    const stage = el('div', 'vtools-stage', { 'data-phase': 'idle' });
    const canvas = el('canvas', 'vtools-scene', { 'data-ghost': 'none', 'aria-label': 'Game scene' });
    const banner = el('div', 'banner');
    banner.hidden = true;
    const tip = el('div', 'tip', { role: 'status' });
    tip.hidden = true;
    stage.append(canvas, banner, tip);
    col.append(head, stage);
    const palette = el('aside', 'vtools-palette', { 'aria-label': 'Tools' });
    const tools = el('div', 'vtools-tools');
    const reset = el('button', 'vtools-reset', { type: 'button', text: 'Reset' });
    reset.disabled = true;
    const hint = el('p', 'vtools-hint');
    palette.append(tools, reset, hint);
    game.append(col, palette);
    const actions = el('div', 'vtools-actions');
    const next = el('button', 'jspsych-btn vtools-next', { type: 'button', text: trial.next_label, 'data-unlocked': 'false' });
    next.hidden = true; // (jspsych.css gives .jspsych-btn a display; jspsych-vtools.css keeps [hidden] hidden)
    actions.append(next);
    root.append(prompt, game, actions);
    display_element.replaceChildren(root);

    return new Promise((resolve, reject) => {
      const rows = [];
      const startedAt = Date.now();
      const startedIso = new Date(startedAt).toISOString();
      let t0 = performance.now();
      let solved = false;
      let timeToSolve = null;
      let timeUp = false;
      let state = 'playing'; // 'ending' (feedback on screen), 'done'
      const timers = new Set();
      const later = (fn, ms) => {
        const id = setTimeout(() => {
          timers.delete(id);
          fn();
        }, ms);
        timers.add(id);
      };
      const journalKey = `${JOURNAL_PREFIX}${pid}:${order}:${startedAt}:${LOAD_ID}`;
      const ls = storage();
      const journal = () => {
        if (!ls || state === 'done') return;
        try {
          ls.setItem(journalKey, JSON.stringify({
            v: 1, level: levelId, source: spec, trial_order: order, participant_id: pid, study_id: studyId,
            session_id: sessionId, load_id: LOAD_ID, started_at: startedIso, saved_at: new Date().toISOString(), rows,
          }));
        } catch { /* storage full or disabled: the trial's data still go to jsPsych */ }
      };

      const ui = { canvas, stage, banner, tip, tools, reset, attempts, goalText: goal, hint };
      let fatal = null;
      const player = new LevelPlayer(wasm, ui, {
        speed: trial.speed,
        autoResetMs: trial.auto_reset_ms,
        lockOnSolve: true,
        fixedScale: trial.scale,
        onFatal: (e) => {
          fatal ??= e;
          if (state !== 'done') fail(e);
        },
        onEvent: (type, d) => onEvent(type, d),
      });
      livePlayers += 1;
      let levelId = typeof spec === 'string' ? spec : null;

      const layout = () => {
        if (state === 'done') return;
        const margin = 24;
        const chrome = (prompt.hidden ? 0 : prompt.getBoundingClientRect().height) + head.getBoundingClientRect().height +
          Math.max(actions.getBoundingClientRect().height, 48);
        const box = {
          // jsPsych's content box shrinks to its content: the container's width is what is available.
          width: Math.max(160, (jsPsych.getDisplayContainerElement?.()?.clientWidth || window.innerWidth) * 0.95 - margin),
          height: Math.max(160, window.innerHeight - chrome - 2 * margin),
        };
        game.classList.toggle('vtools-narrow', !(box.width >= box.height * 0.95));
        player.layout(box);
        canvas.dataset.sceneWidth = String(player.scene?.width ?? '');
        canvas.dataset.sceneHeight = String(player.scene?.height ?? '');
      };
      const onResize = () => layout();

      const cleanup = () => {
        state = 'done';
        for (const id of timers) clearTimeout(id);
        timers.clear();
        window.removeEventListener('resize', onResize);
        player.dispose();
        livePlayers -= 1;
        try {
          ls?.removeItem(journalKey);
        } catch { /* nothing stored then */ }
      };

      const fail = (e) => {
        cleanup();
        showError(display_element, e);
        reject(e instanceof Error ? e : new Error(String(e)));
      };

      const finish = (endedBy) => {
        if (state === 'done') return;
        state = 'ending';
        player.abandon(); // a run still going is logged (RunEnd = left) before the data are taken
        const rt = Math.round(performance.now() - t0);
        cleanup();
        display_element.replaceChildren();
        resolve({
          level: levelId, solved, placements: rows.length, rt, time_to_solve: timeToSolve, ended_by: endedBy,
          time_limit_reached: timeUp, trial_order: order, participant_id: pid, study_id: studyId,
          session_id: sessionId, rows: rows.map((r) => ({ ...r })),
        });
      };

      const showNext = () => {
        if (state !== 'playing') return;
        next.hidden = false;
        next.dataset.unlocked = 'true';
        next.focus({ preventScroll: true });
      };
      next.addEventListener('click', () => {
        if (next.hidden || state !== 'playing') return;
        finish('next');
      });

      const onEvent = (type, d) => {
        if (state === 'done') return;
        if (type === 'placed') {
          rows.push({
            ID: pid, Trial: levelId, AttemptNum: d.attempt, Tool: d.tool, PosX: d.x, PosY: d.y,
            Time: Date.now() - startedAt, SuccessTrial: solved, TrialOrder: order, SuccessPlace: false,
            RunEnd: 'pending', StudyID: studyId, SessionID: sessionId, Mode: 'jspsych',
            Timestamp: new Date().toISOString(),
          });
          // The last allowed placement: its failed run stays on screen until the trial ends.
          if (trial.max_placements != null && rows.length >= trial.max_placements) player.autoResetMs = -1;
        } else if (type === 'run_end') {
          const row = rows.find((r) => r.AttemptNum === d.attempt);
          if (row) {
            row.SuccessPlace = d.success;
            row.RunEnd = d.end;
          }
          if (state === 'playing' && d.end === 'solved') {
            solved = true;
            timeToSolve = Math.round(performance.now() - t0);
            markTrialSolved(rows, order);
            if (trial.end_on_solve) {
              state = 'ending';
              player.hint('Solved!');
              later(() => finish('solved'), trial.feedback_duration);
            } else {
              player.hint(`Solved! Press ${trial.next_label} to continue.`);
              showNext();
            }
          } else if (state === 'playing' && d.end !== 'left' && trial.max_placements != null &&
            rows.length >= trial.max_placements) {
            state = 'ending';
            player.lock();
            player.hint('No placements left.');
            later(() => finish('max_placements'), d.end === 'failed' ? trial.feedback_duration : 0);
          }
        }
        journal();
      };

      player.load(spec);
      if (fatal) return; // the level could not be read: fail() has rejected with the parser's message
      levelId = player.scene.id;
      canvas.dataset.level = levelId;
      root.dataset.level = levelId;
      window.addEventListener('resize', onResize);
      layout();
      t0 = performance.now();
      if (trial.time_limit_s != null) {
        later(() => {
          timeUp = true;
          showNext();
        }, trial.time_limit_s * 1000);
      }
      on_load?.();
    });
  }
}

export default VirtualToolsPlugin;

// ----- export ---------------------------------------------------------------------------

/** RFC 4180 CSV (jsPsych's `.csv()`: every field quoted, CRLF) -> array of objects by header. */
export function parseCSV(text) {
  const records = [];
  let rec = [];
  let field = '';
  let quoted = false;
  let i = 0;
  const endField = () => {
    rec.push(field);
    field = '';
  };
  while (i < text.length) {
    const c = text[i];
    if (quoted) {
      if (c === '"') {
        if (text[i + 1] === '"') {
          field += '"';
          i += 2;
          continue;
        }
        quoted = false;
      } else {
        field += c;
      }
      i++;
      continue;
    }
    if (c === '"') quoted = true;
    else if (c === ',') endField();
    else if (c === '\n' || c === '\r') {
      endField();
      records.push(rec);
      rec = [];
      if (c === '\r' && text[i + 1] === '\n') i++;
    } else field += c;
    i++;
  }
  if (field !== '' || rec.length) {
    endField();
    records.push(rec);
  }
  const [header, ...body] = records;
  if (!header) return [];
  return body.filter((r) => r.some((f) => f !== '')).map((r) => Object.fromEntries(header.map((h, k) => [h, r[k] ?? ''])));
}

/** The trials of `source`: a jsPsych DataCollection (`jsPsych.data.get()`), an array of trial
 * data objects, or the text of jsPsych's `.json()` or `.csv()`. */
function trialsOf(source) {
  if (source == null) return [];
  if (typeof source.values === 'function' && !Array.isArray(source)) return source.values();
  if (Array.isArray(source)) return source;
  if (typeof source === 'string') {
    const s = source.trim();
    if (s.startsWith('[') || s.startsWith('{')) {
      const v = JSON.parse(s);
      return Array.isArray(v) ? v : [v];
    }
    return parseCSV(source);
  }
  if (typeof source === 'object') return [source];
  throw new TypeError('placementsCSV: expected jsPsych data, an array of trials, or jsPsych CSV/JSON text');
}

/** The placement rows of every Virtual Tools trial in `source` (see trialsOf), in order;
 * records of `recoverInterrupted()` count too. Rows keep their values (numbers, booleans). */
export function placementRows(source) {
  const out = [];
  for (const t of trialsOf(source)) {
    if (t == null || (t.trial_type !== TRIAL_TYPE && t.trial_type !== INTERRUPTED_TYPE)) continue;
    const rows = typeof t.rows === 'string' ? (t.rows ? JSON.parse(t.rows) : []) : t.rows;
    if (Array.isArray(rows)) out.push(...rows);
  }
  return out;
}

/** A CSV of the published placement schema (web/log.js ROW_COLUMNS, booleans True/False) of the
 * Virtual Tools trials in `source`: what `vtools replay --placements FILE` reads. */
export function placementsCSV(source) {
  return toCSV(placementRows(source), ROW_COLUMNS);
}
