// A level file fetched from a URL (`?levelUrl=`), for free play, watch mode and the studio.

/** Fetches the level file at `url`: its text and file name (the URL's last path segment, or
 * null). Throws an Error naming the URL when it cannot be loaded. */
export async function fetchLevelFile(url) {
  let text;
  try {
    const res = await fetch(url, { cache: 'no-store' });
    if (!res.ok) throw new Error(`${res.status} ${res.statusText}`);
    text = await res.text();
  } catch (e) {
    throw new Error(`could not load the level file ${url}: ${e.message}`);
  }
  return { text, file: new URL(url, location.href).pathname.split('/').pop() || null };
}
