// Boot: load the wasm module, then start free play, the experiment (?experiment=1) or free play
// beside the model (?watch=1: the model alone, ?watch=split: a person and the model). The
// page's readiness and crashes are shown on #status[data-state="loading"|"ready"|"error"],
// which the browser tests wait on.

import init, * as wasm from './pkg/vtools.js';
import { LevelPlayer } from './play.js';
import { FreePlay } from './freeplay.js';
import { Experiment, loadConfig, identify } from './experiment.js';
import { downloadLinks, safeName, maybeJatos } from './log.js';

const $ = (id) => document.getElementById(id);
const statusEl = $('status');
let controller = null;

function setStatus(state, text) {
  statusEl.dataset.state = state;
  statusEl.textContent = text;
}

/** A crash: say so on the page (and keep the participant's data reachable). */
function fatal(err) {
  const msg = err instanceof Error ? err.message : String(err);
  console.error(err);
  if (statusEl.dataset.state === 'error') return;
  setStatus('error', `Something went wrong: ${msg}`);
  const page = $('page');
  $('game').hidden = true;
  // Nothing of a level is on screen any more: no counter to read.
  $('attempts-box').hidden = true;
  page.hidden = false;
  page.dataset.page = 'error';
  page.replaceChildren();
  const card = document.createElement('div');
  card.className = 'card error';
  const h = document.createElement('h1');
  h.textContent = 'Something went wrong';
  const p = document.createElement('p');
  p.id = 'error-message';
  p.textContent = msg;
  card.append(h, p);
  if (controller?.doc) {
    const q = document.createElement('p');
    q.textContent = controller.resumes
      ? 'Your data so far is kept in this browser; reloading the page continues where you were. ' +
        'You can also download it:'
      : 'The placements of this session are kept in this browser (a reload keeps them for the download links ' +
        'at the bottom of the page). You can also download them now:';
    const links = document.createElement('div');
    links.className = 'downloads';
    downloadLinks(links, () => controller.doc(), () => `vtools_${safeName(controller.state?.pid ?? controller.pid ?? 'data')}`);
    card.append(q, links);
  }
  page.append(card);
}

window.addEventListener('error', (e) => fatal(e.error ?? e.message));
window.addEventListener('unhandledrejection', (e) => fatal(e.reason ?? 'unhandled promise rejection'));

function params() {
  const p = new URLSearchParams(location.search);
  // JATOS passes the study link's query parameters here.
  const jq = window.jatos?.urlQueryParameters;
  if (jq) for (const [k, v] of Object.entries(jq)) if (!p.has(k)) p.set(k, String(v));
  return p;
}

/** The space for scene and palette: the window below the header, minus margins. */
function layout(player) {
  const header = Math.ceil($('topbar').getBoundingClientRect().bottom);
  const footer = Math.ceil($('footer').getBoundingClientRect().height);
  const goal = Math.ceil($('goal-text').getBoundingClientRect().height) || 32;
  const pad = 12;
  const box = { width: window.innerWidth - 2 * pad, height: window.innerHeight - header - footer - goal - 3 * pad };
  player.layout(box);
  // Whole-pixel offsets keep the canvas on the CSS pixel grid, so a pointer at pixel (i, j)
  // maps to an exact world coordinate (see input.js).
  const game = $('game');
  const w = Math.ceil(game.getBoundingClientRect().width);
  $('app').style.paddingLeft = `${Math.max(pad, Math.floor((window.innerWidth - w) / 2))}px`;
}

/** Runs a few ticks once, so that the browser compiles the physics code now and not during
 * the participant's first placement (measured: a 30 ms stall on a cold first run). */
function warmUp() {
  const g = new wasm.Game('Intro');
  try {
    g.place('obj2', 60, 540);
    for (let i = 0; i < 5; i++) g.tick();
    g.stepFrames();
  } finally {
    g.free();
  }
}

async function boot() {
  const t0 = performance.now();
  setStatus('loading', 'Loading the physics engine…');
  await maybeJatos();
  await init();
  // The level studio (web/studio.js): ?edit=1 is the editor; ?studio=KEY plays its level (Play, Watch).
  if ((params().has('edit') || params().has('studio')) && await (await import('./studio.js')).hook({ wasm, params: params(), setStatus, fatal, t0 })) return;
  warmUp();
  const p = params();
  const levels = wasm.levels();
  const scale = Number(p.get('scale'));
  const speed = Number(p.get('speed'));
  const ui = {
    canvas: $('scene'), stage: $('stage'), banner: $('banner'), tip: $('tip'), tools: $('tools'),
    reset: $('reset-btn'), attempts: $('attempt-count'), goalText: $('goal-text'), hint: $('hint'),
  };
  let watch = null;
  const relayout = () => (watch ? watch.layout() : layout(player));
  const player = new LevelPlayer(wasm, ui, {
    onFatal: fatal,
    fixedScale: scale > 0 ? scale : null,
    speed: speed > 0 ? speed : 1,
  });
  const shell = {
    game: $('game'), page: $('page'), next: $('next-btn'), progress: $('progress'), title: $('title'),
    attemptsBox: $('attempts-box'), warning: $('warning'), chooser: $('level-chooser'), chooserBox: $('chooser-box'),
    dataLinks: $('data-links'), dataCount: $('data-count'), dataLabel: $('data-label'),
  };
  // Participants see no developer status line; free play and `debug=1` keep it. (The element
  // stays: its data-state is what the tests wait on, and an error still shows on the page.)
  if (p.get('experiment') === '1' && p.get('debug') !== '1') statusEl.dataset.quiet = '';
  if (p.get('experiment') === '1') {
    // The settings, and the level files of their `levels` list, fetched and parsed before anything starts.
    const { config, source, serverResults, levelIds, levelFiles } = await loadConfig(p, levels.map((l) => l.id), wasm);
    controller = new Experiment({
      wasm, player, ui: shell, config, configSource: source, ids: identify(p), speedOverride: speed > 0 ? speed : null,
      serverResults, levelIds, levelFiles,
    });
    controller.onLayout = () => layout(player);
    await controller.start();
  } else {
    shell.dataLinks.parentElement.hidden = false;
    controller = new FreePlay({ wasm, player, ui: shell, levels, params: p, watch: Boolean(p.get('watch')) });
    if (p.get('watch')) {
      const { Watch } = await import('./watch.js');
      watch = new Watch({ wasm, human: player, params: p, speed: speed > 0 ? speed : 1, onFatal: fatal });
    }
    const modeLink = $('mode-link');
    modeLink.hidden = false;
    controller.onOpen = (spec) => {
      // The other mode on the same level (a level file's URL is kept as it is).
      const url = new URL(location.href);
      if (watch) url.searchParams.delete('watch'); else url.searchParams.set('watch', '1');
      modeLink.href = url.search || '?';
      modeLink.textContent = watch ? 'Play' : 'Watch the model';
      watch?.setLevel(spec);
    };
    controller.onLayout = relayout;
    await controller.start(p.get('level'), p.get('levelUrl'));
    if (watch) await watch.ready();
  }
  window.addEventListener('resize', relayout);
  // A change of devicePixelRatio (zoom, moving to another screen) re-renders at the new density.
  const watchDpr = () => {
    const mq = matchMedia(`(resolution: ${window.devicePixelRatio}dppx)`);
    mq.addEventListener('change', () => {
      relayout();
      watchDpr();
    }, { once: true });
  };
  watchDpr();
  relayout();
  // A seam for tests and debugging: the data logged so far and the frame timings.
  window.vtools = {
    rows: () => structuredClone(controller.doc().rows),
    events: () => structuredClone(controller.doc().events),
    // The experiment's saves reach disk a few ms after the placement (see log.js); free play
    // keeps localStorage only.
    flushed: async () => (controller.flushed ? controller.flushed() : true),
    stats: () => structuredClone(player.stats),
    player,
    watch: watch?.seam(),
  };
  if (statusEl.dataset.state === 'error') return;
  performance.mark('vtools-ready');
  setStatus('ready', `Ready (${Math.round(performance.now() - t0)} ms${watch ? `; model loaded in ${Math.round(watch.info.loadMs)} ms` : ''})`);
}

boot().catch(fatal);
