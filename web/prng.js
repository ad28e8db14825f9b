// Seeded randomness for the experiment's level order, so that the same participant id always
// gets the same sequence (a reload, or the same person opening the link twice).
//
// hashString: cyrb53 (a public-domain 53-bit string hash by bryc) reduced to 32 bits.
// mulberry32: a public-domain 32-bit PRNG (Tommy Ettinger); uniform in [0, 1). Both are
// small, fast and identical in every JS engine (integer arithmetic only via Math.imul).

export function hashString(str) {
  let h1 = 0xdeadbeef, h2 = 0x41c6ce57;
  for (let i = 0; i < str.length; i++) {
    const ch = str.charCodeAt(i);
    h1 = Math.imul(h1 ^ ch, 2654435761);
    h2 = Math.imul(h2 ^ ch, 1597334677);
  }
  h1 = Math.imul(h1 ^ (h1 >>> 16), 2246822507) ^ Math.imul(h2 ^ (h2 >>> 13), 3266489909);
  h2 = Math.imul(h2 ^ (h2 >>> 16), 2246822507) ^ Math.imul(h1 ^ (h1 >>> 13), 3266489909);
  return (h1 ^ h2) >>> 0;
}

export function mulberry32(seed) {
  let a = seed >>> 0;
  return function next() {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** An in-place Fisher-Yates shuffle driven by `rng`. */
export function shuffle(items, rng) {
  for (let i = items.length - 1; i > 0; i--) {
    const j = Math.floor(rng() * (i + 1));
    [items[i], items[j]] = [items[j], items[i]];
  }
  return items;
}

/** The paper's experiment 1 (Allen, Smith & Tenenbaum 2020): the 8 unmatched levels plus one
 * variant (A or B) of each of the 6 matched pairs, in random order, with the practice level
 * FridgeMagnet inserted at a random position. Draw order (documented so analyses can
 * reproduce it): one draw per pair in the order below (< 0.5 picks A), then the shuffle, then
 * FridgeMagnet's slot (0..14). */
export const UNMATCHED = ['Basic', 'Bridge', 'Catapult', 'Chaining', 'Gap', 'SeeSaw', 'Unbox', 'Unsupport'];
export const PAIRS = ['Falling', 'Launch', 'Prevention', 'Shafts', 'Table', 'Towers'];
export const PRACTICE = 'FridgeMagnet';

export function protocolSequence(participantId) {
  const rng = mulberry32(hashString(String(participantId)));
  const chosen = PAIRS.map((p) => `${p}_${rng() < 0.5 ? 'A' : 'B'}`);
  const levels = shuffle([...UNMATCHED, ...chosen], rng);
  const slot = Math.floor(rng() * (levels.length + 1));
  levels.splice(slot, 0, PRACTICE);
  return levels;
}

/** An explicit level list, optionally shuffled with the participant's seed. */
export function listSequence(participantId, ids, doShuffle) {
  const out = [...ids];
  return doShuffle ? shuffle(out, mulberry32(hashString(`list:${participantId}`))) : out;
}

/** A random participant id for sessions that bring none (crypto when available). */
export function randomId() {
  const bytes = new Uint8Array(8);
  if (globalThis.crypto?.getRandomValues) globalThis.crypto.getRandomValues(bytes);
  else for (let i = 0; i < bytes.length; i++) bytes[i] = Math.floor(Math.random() * 256);
  return 'anon-' + Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join('');
}
