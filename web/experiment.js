// Experiment mode (?experiment=1): consent, instructions with the Intro level, the level
// sequence, the finish page. Everything a participant does is saved in localStorage after
// each change, so a reload or a crash resumes at the same level with nothing lost.

import { protocolSequence, listSequence, randomId } from './prng.js';
import { fetchLevelFile, fileName } from './levelfile.js';

/** A session's idempotency key: the study server stores one document per key. */
function randomKey() {
  return `${randomId().slice(5)}${randomId().slice(5)}`;
}
import { Store, markTrialSolved, completePending, postWithRetry, jatosSubmit, downloadLinks, download, safeName } from './log.js';

export const DEFAULT_CONFIG = {
  title: 'Virtual Tools',
  // "protocol" (the paper's experiment 1), "validation" (the 10 levels of experiment 2), or
  // a list whose entries are level ids or level files, {"url": "levels/Mine.json"} (logged as
  // the file's name without .json, here Mine).
  levels: 'protocol',
  // Shuffle an explicit list (or "validation") with the participant's seed.
  shuffle: true,
  // The level played with the instructions; null skips it.
  intro: 'Intro',
  // Seconds on a level before Next unlocks without a solution.
  timeLimitS: 120,
  completionCode: null,
  redirectUrl: null,
  declineRedirectUrl: null,
  resultsUrl: null,
  // Seconds to wait for the results server's answer before a POST counts as failed (and is retried).
  uploadTimeoutS: 30,
  // Paragraphs of the consent page.
  consent: [
    'This study is about how people solve physical puzzles. You will play short levels of a game in which you ' +
      'place a tool into a scene and watch what physics does with it. It takes about 20 to 30 minutes.',
    'We record where and when you place tools in each level, together with the anonymous identifier you came ' +
      'with. We do not record anything else about you. Participation is voluntary: you may stop at any time by ' +
      'closing this window.',
    'By pressing "I agree" you confirm that you are at least 18 years old and agree to take part.',
  ],
  contact: null,
  // Level-time speed-up: for testing the page only; participants play at 1.
  speed: 1,
  // How long a failed try stays on screen before the level resets (ms).
  autoResetMs: 1500,
};

const VALIDATION = ['Balance', 'Basic_v2', 'Collapse', 'Falling_v2', 'Launch_v2', 'Remove', 'Shove', 'Spiky',
  'Table_v2', 'Trap'];

export class ConfigError extends Error {}

/** Checks a configuration object against the known level ids; every problem is named. */
export function validateConfig(raw, knownIds, source = 'configuration') {
  const fail = (msg) => {
    throw new ConfigError(`${source}: ${msg}`);
  };
  if (raw == null || typeof raw !== 'object' || Array.isArray(raw)) fail('expected a JSON object');
  const cfg = { ...DEFAULT_CONFIG };
  for (const [k, v] of Object.entries(raw)) {
    if (k.startsWith('_') || k === 'comment') continue; // room for the researcher's notes
    if (!(k in DEFAULT_CONFIG)) fail(`unknown setting '${k}' (known: ${Object.keys(DEFAULT_CONFIG).join(', ')})`);
    cfg[k] = v;
  }
  const known = new Set(knownIds);
  const str = (k, nullable = true) => {
    if ((cfg[k] == null && nullable) || typeof cfg[k] === 'string') return;
    fail(`'${k}' must be a string${nullable ? ' or null' : ''}, got ${JSON.stringify(cfg[k])}`);
  };
  if (Array.isArray(cfg.levels)) {
    if (cfg.levels.length === 0) fail("'levels' is an empty list");
    cfg.levels.forEach((entry, i) => {
      const at = `'levels[${i}]'`;
      if (entry != null && typeof entry === 'object' && !Array.isArray(entry)) {
        levelFileEntry(entry, at, fail);
        return;
      }
      if (typeof entry !== 'string') {
        fail(`${at} must be a level id or a level file {"url": "FILE.json"}, got ${JSON.stringify(entry)}`);
      }
      if (/\.json$/i.test(entry)) {
        fail(`${at}: '${entry}' is not a level id; a level file is written {"url": ${JSON.stringify(entry)}}`);
      }
      if (!known.has(entry)) fail(`${at}: '${entry}' is not a level (known: ${knownIds.join(', ')})`);
    });
  } else if (cfg.levels !== 'protocol' && cfg.levels !== 'validation') {
    fail(`'levels' must be "protocol", "validation" or a list of level ids and level files, got ${JSON.stringify(cfg.levels)}`);
  }
  if (typeof cfg.shuffle !== 'boolean') fail(`'shuffle' must be true or false`);
  str('intro');
  if (cfg.intro != null && !known.has(cfg.intro)) fail(`'intro': '${cfg.intro}' is not a level`);
  for (const k of ['timeLimitS', 'speed', 'autoResetMs', 'uploadTimeoutS']) {
    if (typeof cfg[k] !== 'number' || !Number.isFinite(cfg[k]) || cfg[k] < 0) fail(`'${k}' must be a number >= 0`);
  }
  if (cfg.speed <= 0) fail(`'speed' must be positive`);
  for (const k of ['title', 'completionCode', 'redirectUrl', 'declineRedirectUrl', 'resultsUrl', 'contact']) str(k);
  // Where the data go and where the participant is sent: https, or this page's own server.
  // (Anything else could send the data in clear text or elsewhere, or run script: javascript:.)
  for (const k of ['redirectUrl', 'declineRedirectUrl', 'resultsUrl']) {
    if (cfg[k] != null) {
      let u;
      try {
        u = new URL(cfg[k], location.href);
      } catch {
        fail(`'${k}' is not a URL: ${cfg[k]}`);
      }
      if (u.protocol !== 'https:' && u.origin !== location.origin) {
        fail(`'${k}' must be an https: URL or on this page's own server (${location.origin}); refused: ${cfg[k]}`);
      }
    }
  }
  if (!Array.isArray(cfg.consent) || cfg.consent.some((p) => typeof p !== 'string')) {
    fail(`'consent' must be a list of paragraphs (strings)`);
  }
  return cfg;
}

/** Checks the form of a level file entry of `levels`, `{"url": URL}` (relative to the page): the
 * URL must be on this page's own server (where the page's Content-Security-Policy lets it load
 * under `vtools serve` too, and where the study's files are kept together) and name a file. Its
 * content is checked by `loadLevelFiles`. */
function levelFileEntry(entry, at, fail) {
  if (!('url' in entry)) fail(`${at}: a level file entry needs "url", e.g. {"url": "levels/Mine.json"}`);
  for (const k of Object.keys(entry)) {
    if (k !== 'url' && !k.startsWith('_')) fail(`${at}: unknown key '${k}' in a level file entry (it takes "url")`);
  }
  const raw = entry.url;
  if (typeof raw !== 'string' || raw.trim() === '') fail(`${at}.url must be a non-empty string, got ${JSON.stringify(raw)}`);
  let u;
  try {
    u = new URL(raw, location.href);
  } catch {
    fail(`${at}.url is not a URL: ${raw}`);
  }
  if (u.origin !== location.origin) {
    fail(`${at}.url must be on this page's own server (${location.origin}); refused: ${raw}`);
  }
  if (!fileName(u)) fail(`${at}.url must name a file (e.g. levels/Mine.json), got ${raw}`);
}

/**
 * Fetches the level files of a validated configuration's `levels` list and checks each with the
 * crate's parser (`wasm.validateLevel`, what free play's `levelUrl` and `vtools` use). Returns
 * `ids`, the level id of every entry (a file's: its name without .json, as the parser and the
 * command line name it), and `files`, `{id: {url, file, json}}`. A file that cannot be loaded or
 * parsed, or whose id is a built-in level's or another file's, is a ConfigError naming the entry.
 */
export async function loadLevelFiles(cfg, wasm, knownIds, source = 'configuration') {
  const files = {};
  if (!Array.isArray(cfg.levels)) return { ids: null, files };
  const fail = (msg) => {
    throw new ConfigError(`${source}: ${msg}`);
  };
  const known = new Set(knownIds);
  const texts = await Promise.all(cfg.levels.map((e) => (typeof e === 'string' ? null
    : fetchLevelFile(e.url).then((got) => ({ got }), (error) => ({ error })))));
  const ids = cfg.levels.map((entry, i) => {
    if (typeof entry === 'string') return entry;
    const at = `'levels[${i}]'`;
    const { got, error } = texts[i];
    if (error) fail(`${at}: ${error.message}`);
    const url = new URL(entry.url, location.href);
    const { file } = got; // non-null: validateConfig checked that the URL names a file
    const res = wasm.validateLevel(file, got.text);
    if (!res.ok) fail(`${at}: the level file ${entry.url} is not a valid level: ${res.text}`);
    const id = res.id;
    // The study server takes ids of up to 256 characters (src/results.rs).
    if ([...id].length > 256) fail(`${at}: the level file's name ${entry.url} is longer than 256 characters`);
    if (known.has(id)) {
      fail(`${at}: the level file ${entry.url} would be logged as '${id}', the id of a built-in level; ` +
        'give the file another name');
    }
    const same = files[id];
    if (same && same.url !== url.href) {
      fail(`${at}: the level files ${same.entry} and ${entry.url} would both be logged as '${id}'; ` +
        'give them different names');
    }
    if (!same) files[id] = { url: url.href, entry: entry.url, file, json: got.text };
    return id;
  });
  for (const f of Object.values(files)) delete f.entry;
  return { ids, files };
}

/** Loads the configuration: `?config=URL`, else experiment.json next to the page. With `wasm`,
 * the level files of its `levels` list are loaded and checked too (`loadLevelFiles`). */
export async function loadConfig(params, knownIds, wasm = null) {
  const url = params.get('config') ?? 'experiment.json';
  let res;
  try {
    res = await fetch(url, { cache: 'no-store' });
  } catch (e) {
    throw new ConfigError(`could not load the experiment configuration ${url}: ${e.message}`);
  }
  if (!res.ok) throw new ConfigError(`could not load the experiment configuration ${url}: ${res.status} ${res.statusText}`);
  let raw;
  try {
    raw = await res.json();
  } catch (e) {
    throw new ConfigError(`${url}: not valid JSON (${e.message})`);
  }
  // `vtools serve` names its results endpoint (relative to the page) on every response.
  const serverResults = res.headers.get('Vtools-Results');
  const config = validateConfig(raw, knownIds, url);
  const { ids: levelIds, files: levelFiles } = wasm ? await loadLevelFiles(config, wasm, knownIds, url) : { ids: null, files: {} };
  return { config, source: url, serverResults, levelIds, levelFiles };
}

/** The main level sequence for a participant (the Intro level is not part of it): level ids.
 * `ids`: the id of each entry of a `levels` list (`loadLevelFiles`; without level files, the
 * list itself). */
export function sequenceFor(cfg, pid, ids = null) {
  if (cfg.levels === 'protocol') return protocolSequence(pid);
  if (cfg.levels === 'validation') return listSequence(pid, VALIDATION, cfg.shuffle);
  if (!ids && cfg.levels.some((e) => typeof e !== 'string')) throw new Error('sequenceFor: the level files are not loaded');
  return listSequence(pid, ids ?? cfg.levels, cfg.shuffle);
}

const ANON_KEY = 'vtools:anonymous-participant';

/** Participant, study and session ids from the URL (Prolific's names, or `participant`). */
export function identify(params) {
  const studyId = params.get('STUDY_ID') || null;
  const sessionId = params.get('SESSION_ID') || null;
  let pid = params.get('PROLIFIC_PID') || params.get('participant') || null;
  let anonymous = false;
  if (!pid) {
    anonymous = true;
    try {
      pid = localStorage.getItem(ANON_KEY);
      if (!pid) {
        pid = randomId();
        localStorage.setItem(ANON_KEY, pid);
      }
    } catch {
      pid = randomId();
    }
  }
  return { pid, studyId, sessionId, anonymous };
}

export class Experiment {
  /**
   * @param {object} o  wasm, player (LevelPlayer), ui (elements), config, configSource, ids,
   *                    onFatal; levelIds and levelFiles from loadConfig (a `levels` list with
   *                    level files)
   */
  constructor(o) {
    Object.assign(this, o);
    this.store = new Store(`vtools:session:${this.ids.studyId ?? '-'}:${this.ids.pid}`, { durable: true });
    this.unlockTimer = 0;
    /** A reload continues the session where it was (the error page says so). */
    this.resumes = true;
    /** Another tab of this browser has the session: this one shows a note and saves nothing. */
    this.blocked = false;
    this.storageWarned = false;
  }

  // ----- state ------------------------------------------------------------------------

  fresh() {
    const c = this.config;
    return {
      v: 1,
      pid: this.ids.pid,
      studyId: this.ids.studyId,
      sessionId: this.ids.sessionId,
      sessionKey: randomKey(),
      revision: 0,
      configSource: this.configSource,
      config: c,
      sequence: sequenceFor(c, this.ids.pid, this.levelIds),
      // The level files of the sequence, {id: {url, file, json}}: a resumed session plays the
      // text it started with, even if the file changed since.
      levelFiles: this.levelFiles ?? {},
      intro: c.intro,
      phase: 'consent',
      level: null,
      rows: [],
      events: [],
      startedAt: new Date().toISOString(),
      finishedAt: null,
      upload: { done: false, error: null, via: null },
      userAgent: navigator.userAgent,
    };
  }

  save() {
    if (this.blocked) return;
    // Counts the saves: of two documents of a session the server keeps the higher revision.
    this.state.revision = (this.state.revision ?? 0) + 1;
    if (this.store.save(this.state)) {
      if (this.storageWarned) {
        this.storageWarned = false;
        this.warn('');
        this.event('storage_ok');
        this.store.save(this.state);
      }
      return;
    }
    // Nothing is lost while the page stays open (the session is in memory and is uploaded or
    // downloaded at the end), but a reload would lose what was not saved: say so, offer the
    // download now, and ask before the page is left.
    if (!this.storageWarned) {
      this.storageWarned = true;
      this.event('storage_failed', { text: this.store.error });
      this.warn(`Your progress ${this.store.error}. Please do not reload or close this page until the end, ` +
        'and keep a copy of your data:', true);
    }
  }

  /** The warning line; `withDownload` adds a button that downloads the session as JSON. */
  warn(text, withDownload = false) {
    const w = this.ui.warning;
    w.replaceChildren(text);
    w.hidden = !text;
    w.dataset.kind = withDownload ? 'storage' : '';
    if (withDownload) {
      const b = document.createElement('button');
      b.type = 'button';
      b.id = 'warning-download';
      b.className = 'link';
      b.dataset.download = 'json';
      b.textContent = 'Download your data';
      b.addEventListener('click', () => this.downloadDoc());
      w.append(' ', b);
    }
  }

  downloadDoc() {
    download(`vtools_${safeName(this.state.pid)}.json`, JSON.stringify(this.doc(), null, 1), 'application/json');
  }

  /** The session's data are neither in this browser's storage nor confirmed by a server. */
  unsaved() {
    return this.state && !this.blocked && this.store.error != null && !this.state.upload?.done;
  }

  /** Resolves once the latest save is on disk (its IndexedDB copy written); false if it failed. */
  flushed() {
    return this.store.flushed();
  }

  /** The document that is downloaded or uploaded. */
  doc() {
    const s = this.state;
    return {
      participant: s.pid, studyId: s.studyId, sessionId: s.sessionId, sessionKey: s.sessionKey, revision: s.revision,
      startedAt: s.startedAt, finishedAt: s.finishedAt,
      configSource: s.configSource, config: s.config, intro: s.intro, sequence: s.sequence, userAgent: s.userAgent,
      ...(Object.keys(s.levelFiles ?? {}).length ? { levelFiles: s.levelFiles } : {}),
      rows: s.rows, events: s.events,
    };
  }

  /** What the player loads for level `id`: a level file's text, else the built-in id. */
  levelSpec(id) {
    const f = this.state.levelFiles?.[id];
    return f ? { file: f.file, json: f.json } : id;
  }

  levelAt(order) {
    const s = this.state;
    return order === 0 ? s.intro : s.sequence[order - 1];
  }

  event(type, detail = {}) {
    const s = this.state;
    const lv = s.level;
    s.events.push({
      ID: s.pid, Trial: lv?.id ?? '', TrialOrder: lv?.order ?? '', Event: type, Tool: detail.tool ?? '',
      Detail: detail.text ?? '', Time: lv ? Date.now() - lv.startedAt : '', Timestamp: new Date().toISOString(),
      StudyID: s.studyId ?? '', SessionID: s.sessionId ?? '', Mode: 'experiment',
    });
  }

  // ----- flow -------------------------------------------------------------------------

  /**
   * One tab per session: the first tab of a participant holds a Web Lock named after the
   * session for as long as it is open (the browser releases it when the tab closes or
   * crashes). A later tab of the same participant waits a moment for it (a reload's old page
   * may still hold it), then says that the study is open elsewhere, takes no placements and
   * saves nothing; it continues by itself (reloads) once the other tab is gone. Without Web
   * Locks (a page over plain http), a BroadcastChannel asks the open tabs instead.
   */
  async claim() {
    const name = `vtools:${this.store.key}`;
    let channel = null;
    try {
      channel = new BroadcastChannel(name);
    } catch { /* no channel: no note to the other tab */ }
    this.channel = channel;
    let owned;
    if (navigator.locks?.request) {
      owned = await new Promise((resolve) => {
        navigator.locks.request(name, { signal: AbortSignal.timeout(this.claimWaitMs ?? 1500) }, () => {
          resolve(true);
          return new Promise(() => {}); // held until the page goes away
        }).catch(() => resolve(false));
      });
    } else if (channel) {
      owned = await new Promise((resolve) => {
        const t = setTimeout(() => resolve(true), 400);
        channel.addEventListener('message', (e) => {
          if (e.data?.type === 'owner') {
            clearTimeout(t);
            resolve(false);
          }
        });
        channel.postMessage({ type: 'probe' });
      });
    } else {
      owned = true;
    }
    if (owned) {
      channel?.addEventListener('message', (e) => {
        if (e.data?.type === 'probe') channel.postMessage({ type: 'owner' });
        if (e.data?.type === 'blocked' && this.state) {
          this.event('other_tab', { text: 'the session was opened in another tab, which was stopped' });
          this.save();
        }
      });
      return true;
    }
    this.blocked = true;
    channel?.postMessage({ type: 'blocked' });
    // Once the other tab is gone, this one continues the session.
    if (navigator.locks?.request) {
      navigator.locks.request(name, () => {
        location.reload();
        return new Promise(() => {});
      });
    }
    return false;
  }

  showBlocked() {
    // The tests' seam reads the rows: those saved so far, read-only.
    const stored = this.store.load();
    this.state = stored && stored.v === 1 && stored.pid === this.ids.pid ? stored : this.fresh();
    document.title = this.state.config.title;
    this.ui.title.textContent = this.state.config.title;
    this.page('other-tab', 'Open in another tab', [
      'This study is already open in another tab or window of this browser. Please continue there and close ' +
        'this one; nothing you do here would be recorded.',
      'If you have closed the other one, this page continues by itself in a moment.',
    ], []);
  }

  async start() {
    if (!(await this.claim())) return this.showBlocked();
    const stored = await this.store.loadDurable();
    if (this.store.error) this.warn(`Note: ${this.store.error}.`);
    if (stored && stored.v === 1 && stored.pid === this.ids.pid) {
      this.state = stored;
      this.state.sessionKey ??= randomKey(); // a session saved before keys existed
      completePending(this.wasm, this.state.rows, undefined, this.state.levelFiles);
      this.event('resume', { text: stored.phase });
      this.save();
    } else {
      this.state = this.fresh();
      this.event('session_start');
      this.save();
    }
    this.player.onEvent = (type, d) => this.onPlayer(type, d);
    // A resumed session keeps the settings it started with, even if the file changed since.
    this.player.speed = this.speedOverride ?? this.state.config.speed;
    this.player.autoResetMs = this.state.config.autoResetMs;
    // While the session is only in memory, leaving the page asks first.
    window.addEventListener('beforeunload', (e) => {
      if (this.unsaved()) e.preventDefault();
    });
    this.show();
  }

  show() {
    const s = this.state;
    document.title = s.config.title;
    this.ui.title.textContent = s.config.title;
    clearTimeout(this.unlockTimer);
    switch (s.phase) {
      case 'consent': return this.showConsent();
      case 'instructions': return this.showInstructions();
      case 'ready': return this.showReady();
      case 'level': return this.showLevel();
      case 'finish': return this.showFinish();
      case 'declined': return this.showDeclined();
      default: throw new Error(`unknown experiment phase '${s.phase}' in the saved session`);
    }
  }

  go(phase) {
    this.state.phase = phase;
    this.save();
    this.show();
  }

  page(phaseName, title, paragraphs, buttons) {
    const ui = this.ui;
    ui.game.hidden = true;
    ui.next.hidden = true;
    ui.progress.textContent = '';
    ui.attemptsBox.hidden = true;
    const p = ui.page;
    p.hidden = false;
    p.dataset.page = phaseName;
    p.replaceChildren();
    const card = document.createElement('div');
    card.className = 'card';
    const h = document.createElement('h1');
    h.textContent = title;
    card.append(h);
    for (const t of paragraphs) {
      if (t instanceof Node) {
        card.append(t);
        continue;
      }
      const el = document.createElement('p');
      el.textContent = t;
      card.append(el);
    }
    const row = document.createElement('div');
    row.className = 'actions';
    for (const [label, id, fn, cls] of buttons) {
      const b = document.createElement('button');
      b.type = 'button';
      b.id = id;
      b.textContent = label;
      b.className = cls ?? 'primary';
      b.addEventListener('click', fn);
      row.append(b);
    }
    card.append(row);
    p.append(card);
    card.querySelector('button.primary')?.focus({ focusVisible: false });
    return card;
  }

  showConsent() {
    const c = this.state.config;
    const paras = [...c.consent];
    if (c.contact) paras.push(`Questions: ${c.contact}`);
    this.page('consent', 'Consent', paras, [
      ['I agree', 'consent-yes', () => {
        this.event('consent', { text: 'agree' });
        this.go('instructions');
      }],
      ['I do not agree', 'consent-no', () => {
        this.event('consent', { text: 'decline' });
        this.go('declined');
      }, 'secondary'],
    ]);
  }

  showDeclined() {
    const url = this.state.config.declineRedirectUrl;
    this.page('declined', 'Thank you', ['You chose not to take part. You may close this window now.'],
      url ? [['Return', 'decline-return', () => location.assign(url)]] : []);
  }

  showInstructions() {
    const s = this.state;
    const n = s.sequence.length;
    const limit = formatDuration(s.config.timeLimitS);
    const legend = document.createElement('ul');
    legend.className = 'legend';
    for (const [cls, text] of [
      ['black', 'Black objects are fixed in place.'],
      ['blue', 'Blue objects can move.'],
      ['red', 'Red objects must reach the green goal.'],
      ['green', 'Green areas are goals.'],
      ['grey', 'Tools cannot be placed in grey areas.'],
    ]) {
      const li = document.createElement('li');
      const sw = document.createElement('span');
      sw.className = `swatch ${cls}`;
      li.append(sw, text);
      legend.append(li);
    }
    const paras = [
      `In this game you will see ${n} level${n === 1 ? '' : 's'}. In each, your goal is written above the scene, usually: get the red ` +
        'object into the green goal.',
      'Beside the scene are three tools. Choose one, then click (or tap) in the scene to place it. The tool drops ' +
        'in at that spot and everything moves under gravity. A tool cannot overlap other objects.',
      legend,
      'You can try as many times as you like. Each try counts as an attempt, so think before you place. Reset ' +
        `stops a try. The Next button unlocks when you solve the level or after ${limit}.`,
    ];
    if (s.intro) paras.push('First, a practice level to try it out.');
    this.page('instructions', 'How to play', paras, [
      [s.intro ? 'Start the practice level' : 'Start', 'instructions-start', () => {
        if (s.intro) this.enterLevel(0);
        else this.enterLevel(1);
      }],
    ]);
  }

  showReady() {
    const n = this.state.sequence.length;
    this.page('ready', 'Well done', [
      n === 1 ? 'That was the practice. Now the experiment starts.' :
        `That was the practice. Now the experiment starts: ${n} levels, one after the other.`,
      'Try to solve each level in as few attempts as you can.',
    ], [['Start the experiment', 'ready-start', () => this.enterLevel(1)]]);
  }

  enterLevel(order) {
    const s = this.state;
    s.level = { id: this.levelAt(order), order, startedAt: Date.now(), solved: false, timeUp: false, attempts: 0 };
    s.phase = 'level';
    // A level file's start names its URL.
    this.event('level_start', { text: s.levelFiles?.[s.level.id]?.url ?? '' });
    this.save();
    this.show();
  }

  showLevel() {
    const s = this.state;
    const lv = s.level;
    const ui = this.ui;
    ui.page.hidden = true;
    ui.game.hidden = false;
    ui.attemptsBox.hidden = false;
    ui.next.hidden = false;
    ui.progress.textContent = lv.order === 0 ? 'Practice level' : `Level ${lv.order} of ${s.sequence.length}`;
    ui.progress.dataset.order = String(lv.order);
    this.player.load(this.levelSpec(lv.id), { attempts: lv.attempts, locked: lv.solved });
    this.player.lockOnSolve = true;
    this.updateNext();
    this.onLayout?.();
  }

  unlocked() {
    const lv = this.state.level;
    return lv.solved || Date.now() - lv.startedAt >= this.state.config.timeLimitS * 1000;
  }

  updateNext() {
    const lv = this.state.level;
    const ui = this.ui;
    clearTimeout(this.unlockTimer);
    const open = this.unlocked();
    ui.next.disabled = !open;
    ui.next.title = open ? '' : `Unlocks when you solve the level or after ${formatDuration(this.state.config.timeLimitS)}`;
    ui.next.dataset.unlocked = String(open);
    ui.next.textContent = lv.order === this.state.sequence.length ? 'Finish' : 'Next';
    ui.next.onclick = () => this.next();
    if (!open) {
      const wait = lv.startedAt + this.state.config.timeLimitS * 1000 - Date.now();
      this.unlockTimer = setTimeout(() => {
        if (!lv.timeUp) {
          lv.timeUp = true;
          this.event('time_limit');
          this.save();
        }
        this.updateNext();
      }, Math.max(0, wait) + 5);
    }
  }

  next() {
    const s = this.state;
    if (!this.unlocked()) return;
    const lv = s.level;
    this.player.abandon(); // a run still going is logged with this level
    this.event('next', { text: lv.solved ? 'solved' : 'time limit' });
    if (lv.order === 0) {
      s.level = null;
      this.go('ready');
      this.sendProgress();
    } else if (lv.order < s.sequence.length) {
      this.enterLevel(lv.order + 1);
      this.sendProgress();
    } else {
      s.level = null;
      s.finishedAt = new Date().toISOString();
      this.player.unload();
      this.go('finish');
    }
  }

  onPlayer(type, d) {
    const s = this.state;
    const lv = s.level;
    if (!lv) return;
    if (type === 'placed') {
      s.rows.push({
        ID: s.pid, Trial: lv.id, AttemptNum: d.attempt, Tool: d.tool, PosX: d.x, PosY: d.y,
        Time: Date.now() - lv.startedAt, SuccessTrial: lv.solved, TrialOrder: lv.order, SuccessPlace: false,
        RunEnd: 'pending', StudyID: s.studyId ?? '', SessionID: s.sessionId ?? '', Mode: 'experiment',
        Timestamp: new Date().toISOString(),
      });
      lv.attempts = d.attempt + 1;
    } else if (type === 'run_end') {
      const row = s.rows.find((r) => r.TrialOrder === lv.order && r.AttemptNum === d.attempt);
      if (row) {
        row.SuccessPlace = d.success;
        row.RunEnd = d.end;
      }
      if (d.end === 'solved') {
        lv.solved = true;
        markTrialSolved(s.rows, lv.order);
        this.event('solved', { tool: d.tool });
        this.updateNext();
      }
    } else if (type === 'tool_select' || type === 'tool_deselect') {
      this.event(type, { tool: d.tool });
    } else if (type === 'reset') {
      this.event('reset', { tool: d.tool, text: `${d.source}; ${d.during}` });
    }
    this.save();
  }

  /** Where the results go without JATOS or a `resultsUrl`: `vtools serve`, if it served the page. */
  serverUrl() {
    return window.jatos || this.state.config.resultsUrl ? null : this.serverResults ?? null;
  }

  /** The session so far, to `vtools serve` after each level, so a participant who closes the
   * tab still leaves the levels played on the server. A failure only warns: the final upload
   * (and the next level's) sends everything again. */
  sendProgress() {
    const url = this.serverUrl();
    if (!url) return;
    postWithRetry(url, this.doc(), { tries: 3, timeoutMs: (this.state.config.uploadTimeoutS ?? 30) * 1000 })
      .catch((e) => console.warn(`progress not saved: ${e?.message ?? e}`));
  }

  // ----- the end ----------------------------------------------------------------------

  showFinish() {
    const s = this.state;
    const c = s.config;
    const status = document.createElement('p');
    status.id = 'save-status';
    const links = document.createElement('div');
    links.className = 'downloads';
    downloadLinks(links, () => this.doc(), () => `vtools_${safeName(s.pid)}`);
    const code = document.createElement('p');
    code.id = 'completion';
    code.hidden = true;
    const buttons = [];
    if (this.ids.anonymous) {
      buttons.push(['Start a new session', 'new-session', () => {
        try {
          localStorage.removeItem(ANON_KEY);
        } catch { /* then a new id is made anyway */ }
        location.reload();
      }, 'secondary']);
    }
    const card = this.page('finish', 'Thank you!', ['You have finished all levels.', status, code,
      'You can keep a copy of your data:', links], buttons);
    card.dataset.saved = 'pending';
    this.upload(status, code, card);
  }

  async upload(status, code, card) {
    const s = this.state;
    const c = s.config;
    const done = (via) => {
      if (via === 'browser' && this.store.error) {
        // No server, and the browser could not keep it: the data are safe once downloaded.
        card.dataset.saved = 'download';
        status.textContent = `Your data ${this.store.error}. Please download it (JSON below) and send it to the ` +
          'researcher; your completion code appears after the download.';
        const saved = () => {
          if (s.upload.done) return;
          s.upload = { done: true, error: null, via: 'download' };
          this.event('saved', { text: 'download' });
          this.save();
          card.dataset.saved = 'yes';
          status.textContent = 'Thank you: you have downloaded your data.';
          this.complete(code);
        };
        card.querySelectorAll('[data-download]').forEach((b) => b.addEventListener('click', saved));
        return;
      }
      s.upload = { done: true, error: null, via };
      this.event('saved', { text: via });
      this.save();
      card.dataset.saved = 'yes';
      status.textContent = via === 'browser' ? 'Your data is saved in this browser.'
        : via === 'download' ? 'Thank you: you have downloaded your data.' : 'Your data has been saved.';
      this.complete(code);
    };
    if (s.upload.done) return done(s.upload.via);
    try {
      if (window.jatos) {
        status.textContent = 'Saving your data…';
        await jatosSubmit(this.doc());
        return done('jatos');
      }
      const url = c.resultsUrl ?? this.serverUrl();
      if (url) {
        await postWithRetry(url, this.doc(), {
          timeoutMs: (c.uploadTimeoutS ?? 30) * 1000,
          onAttempt: (i, n) => (status.textContent = i === 1 ? 'Saving your data…' : `Saving your data (try ${i} of ${n})…`),
        });
        return done(c.resultsUrl ? 'post' : 'server');
      }
      return done('browser');
    } catch (e) {
      s.upload = { done: false, error: String(e?.message ?? e), via: null };
      this.event('save_failed', { text: s.upload.error });
      this.save();
      card.dataset.saved = 'failed';
      status.textContent = `Your data could not be sent (${s.upload.error}). It is kept in this browser. ` +
        'Please check your connection and try again, or download it below and send it to the researcher.';
      const retry = document.createElement('button');
      retry.type = 'button';
      retry.id = 'retry-save';
      retry.className = 'primary';
      retry.textContent = 'Try again';
      retry.addEventListener('click', () => {
        retry.remove();
        card.dataset.saved = 'pending';
        this.upload(status, code, card);
      });
      status.append(' ', retry);
    }
  }

  /** After the data is safe: the completion code, and the redirect when configured. */
  complete(codeEl) {
    const c = this.state.config;
    if (c.completionCode) {
      codeEl.hidden = false;
      codeEl.replaceChildren('Your completion code: ');
      const b = document.createElement('strong');
      b.className = 'code';
      b.textContent = c.completionCode;
      codeEl.append(b);
    }
    if (c.redirectUrl) {
      const a = document.createElement('a');
      a.href = c.redirectUrl;
      a.id = 'redirect-link';
      a.textContent = 'continue';
      const p = document.createElement('p');
      p.append('Taking you back in a moment… (or ', a, ')');
      codeEl.after(p);
      if (window.jatos?.endStudyAndRedirect) window.jatos.endStudyAndRedirect(c.redirectUrl, true);
      else setTimeout(() => location.assign(c.redirectUrl), 2500);
    } else if (window.jatos?.endStudy) {
      window.jatos.endStudy(true);
    }
  }
}

export function formatDuration(s) {
  if (s % 60 === 0 && s >= 60) return s === 60 ? '1 minute' : `${s / 60} minutes`;
  return `${s} seconds`;
}
