// The data the page writes: one row per placement in the original experiment's columns (plus a
// few extra ones that readers of the original files ignore), an event list, CSV/JSON export,
// persistence in localStorage and upload (a results URL with retry, or JATOS).

/** Placement rows. The first ten are the authors' columns, in their order (see README). */
export const ROW_COLUMNS = [
  'ID', 'Trial', 'AttemptNum', 'Tool', 'PosX', 'PosY', 'Time', 'SuccessTrial', 'TrialOrder', 'SuccessPlace',
  'RunEnd', 'StudyID', 'SessionID', 'Mode', 'Timestamp',
];

export const EVENT_COLUMNS = ['ID', 'Trial', 'TrialOrder', 'Event', 'Tool', 'Detail', 'Time', 'Timestamp', 'StudyID',
  'SessionID', 'Mode'];

function csvField(v) {
  if (v === true) return 'True';
  if (v === false) return 'False';
  if (v == null) return '';
  const s = typeof v === 'number' ? (Number.isFinite(v) ? String(v) : '') : String(v);
  return /[",\r\n]/.test(s) || /^\s|\s$/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

/** CSV text with a header; booleans as True/False like the published files. */
export function toCSV(rows, columns) {
  const lines = [columns.join(',')];
  for (const r of rows) lines.push(columns.map((c) => csvField(r[c])).join(','));
  return lines.join('\n') + '\n';
}

/** Marks every row of (participant, trial order) as belonging to a solved level: SuccessTrial
 * is whether the level was eventually solved, as in the published data. */
export function markTrialSolved(rows, trialOrder) {
  for (const r of rows) if (r.TrialOrder === trialOrder) r.SuccessTrial = true;
}

/** Placements whose run a reload cut off (`RunEnd` pending): their outcome is computed now with
 * the same (deterministic) simulation, `RunEnd = interrupted`. A level file's rows are run on
 * its text in `files` (`{id: {file, json}}`, the experiment's level files); a level that cannot
 * be loaded any more (free play's `levelUrl`: `canLoad` false) keeps `SuccessPlace` empty. */
export function completePending(wasm, rows, canLoad = () => true, files = {}) {
  for (const r of rows) {
    if (r.RunEnd !== 'pending') continue;
    r.RunEnd = 'interrupted';
    const file = files?.[r.Trial];
    if (!file && !canLoad(r.Trial)) {
      r.SuccessPlace = null;
      continue;
    }
    const g = file ? wasm.Game.fromJson(file.file, file.json) : new wasm.Game(r.Trial);
    try {
      const placed = g.place(r.Tool, r.PosX, r.PosY);
      r.SuccessPlace = placed.valid && g.finish().status === 'solved';
    } finally {
      g.free();
    }
  }
}

// IndexedDB, for a second copy of a Store: Chromium writes localStorage to disk a few seconds
// after a change (a browser killed in between loses the latest saves; measured in
// www-tests/tests/faults.test.mjs), while a 'strict' IndexedDB transaction is on disk when it
// completes (the default durability may leave it in the OS's buffers).
const IDB_NAME = 'vtools';
const IDB_STORE = 'store';
let idbPromise = null;

function idb() {
  idbPromise ??= new Promise((resolve) => {
    try {
      const req = indexedDB.open(IDB_NAME, 1);
      req.onupgradeneeded = () => req.result.createObjectStore(IDB_STORE);
      req.onsuccess = () => resolve(req.result);
      req.onerror = () => resolve(null);
      req.onblocked = () => resolve(null);
    } catch {
      resolve(null); // no IndexedDB here: localStorage alone
    }
  });
  return idbPromise;
}

async function idbDo(mode, fn) {
  const db = await idb();
  if (!db) throw new Error('IndexedDB is not available');
  return new Promise((resolve, reject) => {
    const tx = db.transaction(IDB_STORE, mode, { durability: 'strict' });
    const req = fn(tx.objectStore(IDB_STORE));
    tx.oncomplete = () => resolve(req.result);
    tx.onerror = () => reject(tx.error);
    tx.onabort = () => reject(tx.error ?? new Error('IndexedDB transaction aborted'));
  });
}

/** JSON in localStorage under one key, with loud failures (a full or disabled storage must
 * not silently lose data). `durable`: also a copy in IndexedDB (written after each save, the
 * latest state only), which `loadDurable` prefers when it is newer (a higher `revision`). */
export class Store {
  constructor(key, { durable = false } = {}) {
    this.key = key;
    this.error = null;
    this.durable = durable;
    this.pending = null;
    this.writing = null;
    this.mirrorError = null;
  }

  /** The saved value: localStorage's, or IndexedDB's copy when that one is newer. */
  async loadDurable() {
    const local = this.load();
    if (!this.durable) return local;
    let copy = null;
    try {
      const text = await idbDo('readonly', (st) => st.get(this.key));
      copy = typeof text === 'string' ? JSON.parse(text) : null;
    } catch { /* no copy */ }
    if (copy && (!local || (copy.revision ?? 0) > (local.revision ?? 0))) return copy;
    return local;
  }

  /** Writes the latest saved text to IndexedDB; one transaction at a time. */
  mirror(text) {
    this.pending = text;
    this.writing ??= (async () => {
      while (this.pending != null) {
        const t = this.pending;
        this.pending = null;
        try {
          await idbDo('readwrite', (st) => st.put(t, this.key));
          this.mirrorError = null;
        } catch (e) {
          this.mirrorError = e;
        }
      }
      this.writing = null;
    })();
  }

  /** Resolves once the last save is in IndexedDB too (or could not be written there). */
  async flushed() {
    while (this.writing) await this.writing;
    return this.mirrorError == null;
  }

  load() {
    let text;
    try {
      text = localStorage.getItem(this.key);
    } catch (e) {
      this.error = `browser storage is not available (${e.message})`;
      return null;
    }
    if (text == null) return null;
    try {
      return JSON.parse(text);
    } catch (e) {
      // Keep the unreadable text for the researcher instead of overwriting it.
      try {
        localStorage.setItem(`${this.key}:corrupt:${Date.now()}`, text);
      } catch { /* storage full: nothing more to do */ }
      this.error = `the saved session could not be read (${e.message}); it was set aside`;
      return null;
    }
  }

  save(value) {
    const text = JSON.stringify(value);
    if (this.durable) this.mirror(text);
    try {
      localStorage.setItem(this.key, text);
      this.error = null;
      this.full = false;
      return true;
    } catch (e) {
      // QuotaExceededError (code 22; Firefox: NS_ERROR_DOM_QUOTA_REACHED): the storage is full.
      this.full = e?.name === 'QuotaExceededError' || e?.code === 22 || e?.name === 'NS_ERROR_DOM_QUOTA_REACHED';
      this.error = this.full ? 'could not be saved in this browser: its storage is full'
        : `could not be saved in this browser (${e.name}: ${e.message})`;
      return false;
    }
  }

  remove() {
    try {
      localStorage.removeItem(this.key);
    } catch { /* nothing stored then */ }
    if (this.durable) idbDo('readwrite', (st) => st.delete(this.key)).catch(() => {});
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * POSTs `doc` as JSON to `url`, retrying on network errors, non-2xx answers and answers that
 * take longer than `timeoutMs` with exponential backoff (delayMs, 2 delayMs, ...). Resolves
 * when the server accepted it; rejects with the last error after `tries` attempts. A retry
 * sends the same document again: the server recognises it by its `sessionKey` (one per
 * session) and `revision`, so a POST that arrived but whose answer was lost is stored once.
 */
export async function postWithRetry(url, doc, { tries = 6, delayMs = 1000, timeoutMs = 30000, onAttempt = () => {} } = {}) {
  const body = JSON.stringify(doc);
  let last;
  for (let i = 0; i < tries; i++) {
    onAttempt(i + 1, tries);
    try {
      const signal = timeoutMs > 0 ? AbortSignal.timeout(timeoutMs) : undefined;
      const res = await fetch(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body, signal });
      if (res.ok) return true;
      last = new Error(`the server answered ${res.status} ${res.statusText}`);
    } catch (e) {
      last = e?.name === 'TimeoutError' ? new Error(`the server did not answer within ${timeoutMs / 1000} s`) : e;
    }
    if (i + 1 < tries) await sleep(delayMs * 2 ** i);
  }
  throw last;
}

/** Appends the results to the JATOS study result (jatos.js 3.5+ returns a promise). */
export async function jatosSubmit(doc) {
  const j = window.jatos;
  await j.appendResultData(JSON.stringify(doc));
  return true;
}

/** Offers `text` as a file download. */
export function download(filename, text, type) {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = document.createElement('a');
  a.href = url;
  a.download = filename;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

/** Buttons that download the rows (CSV), the events (CSV) and everything (JSON). */
export function downloadLinks(container, getDoc, baseName) {
  container.replaceChildren();
  const mk = (label, fn) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'link';
    b.textContent = label;
    b.addEventListener('click', fn);
    container.append(b);
    return b;
  };
  const name = () => `${baseName()}`;
  mk('Placements (CSV)', () => download(`${name()}_placements.csv`, toCSV(getDoc().rows, ROW_COLUMNS), 'text/csv'))
    .dataset.download = 'csv';
  mk('Events (CSV)', () => download(`${name()}_events.csv`, toCSV(getDoc().events, EVENT_COLUMNS), 'text/csv'))
    .dataset.download = 'events';
  mk('All data (JSON)', () => download(`${name()}.json`, JSON.stringify(getDoc(), null, 1), 'application/json'))
    .dataset.download = 'json';
}

/** A file-name-safe version of an id. */
export function safeName(s) {
  return String(s).replace(/[^A-Za-z0-9_.-]+/g, '_').slice(0, 80) || 'data';
}

/** Loads jatos.js when the page runs inside JATOS (its study URLs live under /publix/). */
export async function maybeJatos() {
  if (window.jatos || !location.pathname.includes('/publix/')) return;
  await new Promise((resolve) => {
    const s = document.createElement('script');
    s.src = 'jatos.js';
    s.onload = resolve;
    s.onerror = resolve; // not inside JATOS after all
    document.head.append(s);
  });
  if (window.jatos?.onLoad) await new Promise((resolve) => window.jatos.onLoad(resolve));
}
