// A level file fetched from a URL (`?levelUrl=`), for free play, watch mode and the studio.

/** Fetches the level file at `url`: its text and file name (the URL's last path segment,
 * decoded: `my%20level.json` is `my level.json`, as the command line names that file; or null).
 * Throws an Error naming the URL when it cannot be loaded. */
export async function fetchLevelFile(url) {
  let text;
  try {
    const res = await fetch(url, { cache: 'no-store' });
    if (!res.ok) throw new Error(`${res.status} ${res.statusText}`);
    text = await res.text();
  } catch (e) {
    throw new Error(`could not load the level file ${url}: ${e.message}`);
  }
  return { text, file: fileName(new URL(url, location.href)) || null };
}

/** The last path segment of URL `u`, decoded (as it is when it is not valid percent-encoding). */
export function fileName(u) {
  const seg = u.pathname.split('/').pop() ?? '';
  try {
    return decodeURIComponent(seg);
  } catch {
    return seg;
  }
}
