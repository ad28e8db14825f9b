// The example study of web/jspsych-example.html: a jsPsych 8 timeline with instructions, the
// Intro level, three levels from the paper and a survey question. The data are saved in this
// browser after every trial (localStorage) and, inside JATOS, appended to the study result one
// trial per line (JSON Lines); the finish page offers jsPsych's CSV, the placements CSV (the
// published schema, for `vtools replay --placements`) and everything as JSON.
//
// URL parameters: PROLIFIC_PID / participant, STUDY_ID, SESSION_ID (stamped on the rows); for
// tests only: speed (level-time speed-up), time_limit_s, scale, feedback_duration.
//
// Reload (as in any jsPsych study): the timeline starts again from the instructions with empty
// jsPsych data; the trials finished before are kept in this browser's saved data (and in JATOS,
// where a study must allow reloads for a reload to go on at all), and the trial the reload cut
// off is recovered from the plugin's journal (VirtualToolsPlugin.recoverInterrupted) and saved
// with the data of the page load it belongs to.

import { VirtualToolsPlugin, placementsCSV } from './jspsych-vtools.js';
import { download, safeName, maybeJatos } from './log.js';

const LEVELS = ['Basic', 'Catapult', 'Launch_A'];

function formatDuration(s) {
  if (s % 60 === 0 && s >= 60) return s === 60 ? '1 minute' : `${s / 60} minutes`;
  return `${s} seconds`;
}
const params = new URLSearchParams(location.search);

function fatal(msg) {
  document.body.replaceChildren();
  const p = document.createElement('p');
  p.className = 'vtools-error';
  p.id = 'example-error';
  p.textContent = msg;
  document.body.append(p);
  document.documentElement.dataset.example = 'error';
}

function num(name, fallback) {
  if (!params.has(name)) return fallback;
  const v = params.get(name);
  if (v === '' || v === 'null') return null;
  const n = Number(v);
  return Number.isFinite(n) && n >= 0 ? n : fallback;
}

function participantId() {
  const jq = window.jatos?.urlQueryParameters ?? {};
  const given = params.get('PROLIFIC_PID') || params.get('participant') || jq.PROLIFIC_PID || jq.participant;
  if (given) return String(given);
  const key = 'vtools-jspsych-example:anonymous';
  try {
    let id = localStorage.getItem(key);
    if (!id) {
      id = `anon-${Math.random().toString(36).slice(2, 12)}`;
      localStorage.setItem(key, id);
    }
    return id;
  } catch {
    return `anon-${Math.random().toString(36).slice(2, 12)}`;
  }
}

/** The data saved in this browser: one entry per page load (a reload starts a new one). */
class SavedData {
  constructor(pid) {
    this.key = `vtools-jspsych-example:${pid}`;
    this.error = null;
    let doc = null;
    try {
      doc = JSON.parse(localStorage.getItem(this.key) ?? 'null');
    } catch (e) {
      this.error = String(e.message ?? e);
    }
    this.doc = doc && Array.isArray(doc.loads) ? doc : { participant: pid, loads: [] };
  }

  load(id) {
    let l = this.doc.loads.find((x) => x.load_id === id);
    if (!l) {
      l = { load_id: id, started_at: new Date().toISOString(), finished_at: null, trials: [], interrupted: [] };
      this.doc.loads.push(l);
    }
    return l;
  }

  save() {
    try {
      localStorage.setItem(this.key, JSON.stringify(this.doc));
      this.error = null;
      return true;
    } catch (e) {
      this.error = `${e.name}: ${e.message}`;
      return false;
    }
  }
}

async function main() {
  if (typeof window.initJsPsych !== 'function' || typeof window.jsPsychInstructions === 'undefined') {
    return fatal('jsPsych is not installed next to this page (web/vendor/node_modules): run `bash web/build.sh`.');
  }
  await maybeJatos();
  const jatos = window.jatos ?? null;
  const jq = jatos?.urlQueryParameters ?? {};
  const pid = participantId();
  const studyId = params.get('STUDY_ID') || jq.STUDY_ID || null;
  const sessionId = params.get('SESSION_ID') || jq.SESSION_ID || null;
  const timeLimitS = num('time_limit_s', 120);
  const speed = num('speed', 1) || 1;
  const scale = num('scale', null) || null;
  const feedback = num('feedback_duration', 1500) ?? 1500;

  // The data: this page load's trials, and what an earlier load left unfinished.
  const saved = new SavedData(pid);
  const thisLoad = saved.load(VirtualToolsPlugin.loadId);
  const interrupted = await VirtualToolsPlugin.recoverInterrupted();
  for (const rec of interrupted) saved.load(rec.load_id).interrupted.push(rec);
  saved.save();

  // JATOS: one line per trial (and per recovered trial), appended in order; a line that could
  // not be appended stays queued (with the ones after it) until a retry.
  const unsent = [];
  let pumping = null;
  let jatosError = null;
  const pump = () => {
    pumping ??= (async () => {
      while (unsent.length) {
        try {
          await jatos.appendResultData(`${JSON.stringify(unsent[0])}\n`);
          unsent.shift();
        } catch (e) {
          jatosError = e;
          break;
        }
      }
      pumping = null;
    })();
    return pumping;
  };
  const toJatos = (obj) => {
    if (!jatos) return;
    unsent.push(obj);
    pump(); // after a failure: the lines still queued go first
  };
  for (const rec of interrupted) toJatos(rec);

  const jsPsych = window.initJsPsych({
    on_data_update(data) {
      thisLoad.trials = jsPsych.data.get().values();
      saved.save();
      toJatos(data);
    },
  });
  window.jsPsych = jsPsych; // for tests and the browser's console
  jsPsych.data.addProperties({ participant_id: pid, load_id: VirtualToolsPlugin.loadId });

  const level = (id, promptHtml, phase) => ({
    type: VirtualToolsPlugin, level: id, prompt: promptHtml, time_limit_s: timeLimitS, speed, scale,
    feedback_duration: feedback, participant_id: pid, study_id: studyId, session_id: sessionId, data: { phase },
  });
  const limitText = timeLimitS == null ? '' : ` If you have not solved a level after ${formatDuration(timeLimitS)}, a ` +
    'Next button appears: you may keep trying, or move on.';
  const timeline = [
    {
      type: window.jsPsychInstructions,
      data: { phase: 'instructions' },
      show_clickable_nav: true,
      pages: [
        '<div class="vtools-page"><h1>Virtual Tools</h1><p>In this study you play short levels of a physics game. It takes about 10 minutes.</p>' +
          '<p>In each level your goal is written above the scene, usually: get the red object into the green goal.</p></div>',
        '<div class="vtools-page"><p>Beside the scene are three tools. Choose one, then click in the scene to place it: the tool drops in at that ' +
          'spot and everything moves under gravity. A tool cannot overlap other objects.</p>' +
          '<ul class="vtools-legend">' +
          '<li><span class="vtools-swatch black"></span>Black objects are fixed in place.</li>' +
          '<li><span class="vtools-swatch blue"></span>Blue objects can move.</li>' +
          '<li><span class="vtools-swatch red"></span>Red objects must reach the green goal.</li>' +
          '<li><span class="vtools-swatch green"></span>Green areas are goals.</li>' +
          '<li><span class="vtools-swatch grey"></span>Tools cannot be placed in grey areas.</li></ul></div>',
        `<div class="vtools-page"><p>You can try as many times as you like; Reset stops a try. A level ends when you solve it.${limitText}</p>` +
          '<p>First, a practice level.</p></div>',
      ],
    },
    level('Intro', '<p><b>Practice level</b></p>', 'practice'),
    {
      type: window.jsPsychHtmlButtonResponse,
      data: { phase: 'ready' },
      stimulus: `<p>That was the practice. Now ${LEVELS.length} levels follow, one after the other.</p>` +
        '<p>Try to solve each level in as few attempts as you can.</p>',
      choices: ['Start'],
    },
    ...LEVELS.map((id, i) => level(id, `<p>Level ${i + 1} of ${LEVELS.length}</p>`, 'test')),
    {
      type: window.jsPsychSurveyMultiChoice,
      data: { phase: 'survey' },
      questions: [{
        prompt: 'Overall, how difficult were the levels?', name: 'difficulty', required: true,
        options: ['Very easy', 'Easy', 'Neither easy nor hard', 'Hard', 'Very hard'],
      }],
    },
  ];

  document.documentElement.dataset.example = 'running';
  await jsPsych.run(timeline);
  thisLoad.finished_at = new Date().toISOString();
  thisLoad.trials = jsPsych.data.get().values();
  const savedLocally = saved.save();
  showFinish({ jsPsych, saved, pid, savedLocally, jatos, flush: async () => {
    jatosError = null;
    await pump();
    if (unsent.length) throw jatosError ?? new Error('not sent');
  } });
}

function button(label, id, fn) {
  const b = document.createElement('button');
  b.type = 'button';
  b.className = 'jspsych-btn';
  b.id = id;
  b.textContent = label;
  b.addEventListener('click', fn);
  return b;
}

async function showFinish({ jsPsych, saved, pid, savedLocally, jatos, flush }) {
  const box = jsPsych.getDisplayElement();
  const card = document.createElement('div');
  card.id = 'vtools-finish';
  card.dataset.saved = 'pending';
  const h = document.createElement('h1');
  h.textContent = 'Thank you!';
  const status = document.createElement('p');
  status.id = 'save-status';
  const name = `vtools_jspsych_${safeName(pid)}`;
  const links = document.createElement('p');
  links.append(
    button('jsPsych data (CSV)', 'dl-jspsych', () => jsPsych.data.get().localSave('csv', `${name}.csv`)),
    ' ',
    button('Placements (CSV)', 'dl-placements', () => download(`${name}_placements.csv`, placementsCSV(jsPsych.data.get()), 'text/csv')),
    ' ',
    button('Everything saved in this browser (JSON)', 'dl-all', () => download(`${name}_all.json`, JSON.stringify(saved.doc, null, 1), 'application/json')),
  );
  card.append(h, status, document.createElement('p'), links);
  card.children[2].textContent = 'You can keep a copy of your data:';
  box.replaceChildren(card);
  document.documentElement.dataset.example = 'finished';

  const local = savedLocally ? 'Your data are saved in this browser.' : `Your data could not be saved in this browser (${saved.error}).`;
  if (!jatos) {
    status.textContent = local;
    card.dataset.saved = savedLocally ? 'yes' : 'failed';
    return;
  }
  const attempt = async () => {
    status.textContent = 'Saving your data…';
    try {
      await flush();
      card.dataset.saved = 'yes';
      status.textContent = 'Your data have been saved.';
      if (jatos.endStudy) jatos.endStudy(true);
    } catch (e) {
      card.dataset.saved = 'failed';
      status.textContent = `Your data could not be sent (${e?.message ?? e}). ${local} Please try again, or download them below ` +
        'and send them to the researcher. ';
      status.append(button('Try again', 'retry-save', () => attempt()));
    }
  };
  attempt();
}

main().catch((e) => {
  console.error(e);
  fatal(`Something went wrong: ${e?.message ?? e}`);
});
