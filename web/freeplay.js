// Free play: any level from the chooser, as often as wanted. Placements are logged in the same
// row format as the experiment (kept in localStorage, downloadable from the footer, cleared by
// its "Clear" link), so the page can also serve for piloting and demonstrations.

import { Store, markTrialSolved, completePending, downloadLinks, safeName } from './log.js';
import { fetchLevelFile } from './levelfile.js';

const GROUP_LABELS = { intro: 'Introduction', practice: 'Practice', original: 'Original (experiment 1)',
  validation: 'Validation (experiment 2)' };
const GROUP_ORDER = ['intro', 'practice', 'original', 'validation'];

export class FreePlay {
  constructor({ wasm, player, ui, levels, params, watch = false }) {
    this.wasm = wasm;
    this.player = player;
    this.ui = ui;
    this.levels = levels;
    this.pid = params.get('participant') || params.get('PROLIFIC_PID') || 'freeplay';
    // Free play resumes the log, not the level: a reload starts the chosen level afresh.
    this.resumes = false;
    this.store = new Store(`vtools:freeplay:${this.pid}`);
    const saved = this.store.load();
    this.rows = Array.isArray(saved?.rows) ? saved.rows : [];
    this.events = Array.isArray(saved?.events) ? saved.events : [];
    this.visits = Number.isInteger(saved?.visits) ? saved.visits : 0;
    this.visit = null;
    this.watch = watch;
    const known = new Set(levels.map((l) => l.id));
    completePending(wasm, this.rows, (id) => known.has(id));
    if (this.store.error) this.warn(`The placements of earlier visits: ${this.store.error}.`);
  }

  save() {
    const ok = this.store.save({ rows: this.rows, events: this.events, visits: this.visits });
    this.warn(ok ? '' : `The placements ${this.store.error}: download them before leaving (links at the bottom).`);
  }

  warn(text) {
    this.ui.warning.textContent = text;
    this.ui.warning.hidden = !text;
  }

  clear() {
    this.rows = [];
    this.events = [];
    this.store.remove();
    this.ui.dataCount.textContent = '0';
    this.warn('');
  }

  start(initial, levelUrl) {
    const ui = this.ui;
    const sel = ui.chooser;
    sel.replaceChildren();
    for (const g of GROUP_ORDER) {
      const ids = this.levels.filter((l) => l.group === g);
      if (!ids.length) continue;
      const og = document.createElement('optgroup');
      og.label = GROUP_LABELS[g] ?? g;
      for (const l of ids) {
        const o = document.createElement('option');
        o.value = l.id;
        o.textContent = l.id.replace(/_/g, ' ');
        og.append(o);
      }
      sel.append(og);
    }
    ui.chooserBox.hidden = false;
    sel.addEventListener('change', () => this.open(sel.value));
    downloadLinks(ui.dataLinks, () => this.doc(), () => `vtools_freeplay_${safeName(this.pid)}`);
    const clear = document.createElement('button');
    clear.type = 'button';
    clear.className = 'link';
    clear.id = 'data-clear';
    clear.textContent = 'Clear';
    clear.title = 'Forget the placements kept in this browser';
    clear.addEventListener('click', () => {
      if (confirm(`Forget the ${this.rows.length} placement(s) kept in this browser?`)) this.clear();
    });
    ui.dataLinks.append(clear);
    ui.dataLinks.hidden = false;
    ui.dataLabel.textContent = this.watch ? 'Your placements:' : 'Placements:';
    ui.dataCount.textContent = String(this.rows.length);
    this.player.onEvent = (type, d) => this.onPlayer(type, d);
    if (levelUrl) return this.openUrl(levelUrl);
    const known = this.levels.some((l) => l.id === initial);
    this.open(known ? initial : 'Basic');
    if (initial && !known) this.player.flashTip(`There is no level '${initial}'; showing Basic.`);
  }

  /** A level file from a URL (`?levelUrl=`), e.g. one being designed; not in the chooser. */
  async openUrl(url) {
    const got = await fetchLevelFile(url);
    const { text } = got;
    const file = got.file || url;
    this.player.abandon();
    this.visit = { id: file.replace(/\.json$/i, ''), order: this.visits++, startedAt: Date.now(), solved: false };
    this.ui.game.hidden = false;
    this.player.load({ file, json: text });
    this.ui.chooser.value = '';
    this.event('level_start', { text: url });
    this.onOpen?.({ file, json: text });
    this.onLayout?.();
  }

  open(id) {
    this.player.abandon(); // a run still going is logged with the level it ran on
    this.ui.chooser.value = id;
    const url = new URL(location.href);
    url.searchParams.set('level', id);
    history.replaceState(null, '', url);
    this.visit = { id, order: this.visits++, startedAt: Date.now(), solved: false };
    this.ui.game.hidden = false;
    this.player.load(id);
    this.event('level_start');
    this.onOpen?.(id);
    this.onLayout?.();
  }

  event(type, detail = {}) {
    const v = this.visit;
    this.events.push({
      ID: this.pid, Trial: v?.id ?? '', TrialOrder: v?.order ?? '', Event: type, Tool: detail.tool ?? '',
      Detail: detail.text ?? '', Time: v ? Date.now() - v.startedAt : '', Timestamp: new Date().toISOString(),
      StudyID: '', SessionID: '', Mode: 'free',
    });
    this.ui.dataCount.textContent = String(this.rows.length);
    this.save();
  }

  onPlayer(type, d) {
    const v = this.visit;
    if (type === 'placed') {
      this.rows.push({
        ID: this.pid, Trial: v.id, AttemptNum: d.attempt, Tool: d.tool, PosX: d.x, PosY: d.y,
        Time: Date.now() - v.startedAt, SuccessTrial: v.solved, TrialOrder: v.order, SuccessPlace: false,
        RunEnd: 'pending', StudyID: '', SessionID: '', Mode: 'free', Timestamp: new Date().toISOString(),
      });
    } else if (type === 'run_end') {
      const row = this.rows.find((r) => r.TrialOrder === v.order && r.AttemptNum === d.attempt);
      if (row) {
        row.SuccessPlace = d.success;
        row.RunEnd = d.end;
      }
      if (d.end === 'solved') {
        v.solved = true;
        markTrialSolved(this.rows, v.order);
      }
    } else {
      this.event(type, { tool: d.tool, text: d.source ? `${d.source}; ${d.during}` : '' });
      return;
    }
    this.ui.dataCount.textContent = String(this.rows.length);
    this.save();
  }

  doc() {
    return { participant: this.pid, mode: 'free', rows: this.rows, events: this.events };
  }
}
