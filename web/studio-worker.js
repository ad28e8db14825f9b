// A worker of the level studio (studio.js), with its own wasm instance: chunks of the
// solution map (`gridChunk`: the crate's grid::chunk, the point rule of `vtools grid`) and the
// level's run without a tool (for the "solved without a tool" warning).
//
// Messages in: {type: 'chunk', file, json, tool, from, xy} | {type: 'notool', file, json}.
// Out: {type: 'chunk', tool, from, result: Uint8Array (0 invalid, 1 valid, 2 solved)} |
// {type: 'notool', json, outcome} | {type: 'error', message}.

import init, * as wasm from './pkg/vtools.js';

const ready = init();

self.onmessage = async (e) => {
  const m = e.data;
  try {
    await ready;
    if (m.type === 'chunk') {
      const result = wasm.gridChunk(m.file, m.json, m.tool, m.xy);
      self.postMessage({ type: 'chunk', tool: m.tool, from: m.from, result }, [result.buffer]);
    } else if (m.type === 'notool') {
      const g = wasm.Game.fromJson(m.file, m.json);
      try {
        self.postMessage({ type: 'notool', json: m.json, outcome: g.finish() });
      } finally {
        g.free();
      }
    }
  } catch (err) {
    self.postMessage({ type: 'error', message: String(err?.message ?? err) });
  }
};
