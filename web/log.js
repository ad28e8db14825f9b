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
 * the same (deterministic) simulation, `RunEnd = interrupted`. A level that cannot be loaded by
 * id any more (a level file from a URL: `canLoad` false) keeps `SuccessPlace` empty. */
export function completePending(wasm, rows, canLoad = () => true) {
  for (const r of rows) {
    if (r.RunEnd !== 'pending') continue;
    r.RunEnd = 'interrupted';
    if (!canLoad(r.Trial)) {
      r.SuccessPlace = null;
      continue;
    }
    const g = new wasm.Game(r.Trial);
    try {
      const placed = g.place(r.Tool, r.PosX, r.PosY);
      r.SuccessPlace = placed.valid && g.finish().status === 'solved';
    } finally {
      g.free();
    }
  }
}

/** JSON in localStorage under one key, with loud failures (a full or disabled storage must
 * not silently lose data). */
export class Store {
  constructor(key) {
    this.key = key;
    this.error = null;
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
    try {
      localStorage.setItem(this.key, JSON.stringify(value));
      this.error = null;
      return true;
    } catch (e) {
      this.error = `could not save in this browser (${e.name}: ${e.message})`;
      return false;
    }
  }

  remove() {
    try {
      localStorage.removeItem(this.key);
    } catch { /* nothing stored then */ }
  }
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/**
 * POSTs `doc` as JSON to `url`, retrying on network errors and non-2xx answers with
 * exponential backoff (delayMs, 2 delayMs, ...). Resolves when the server accepted it;
 * rejects with the last error after `tries` attempts.
 */
export async function postWithRetry(url, doc, { tries = 6, delayMs = 1000, onAttempt = () => {} } = {}) {
  const body = JSON.stringify(doc);
  let last;
  for (let i = 0; i < tries; i++) {
    onAttempt(i + 1, tries);
    try {
      const res = await fetch(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body });
      if (res.ok) return true;
      last = new Error(`the server answered ${res.status} ${res.statusText}`);
    } catch (e) {
      last = e;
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
