// @ts-check
/* key — the API key of this tab (sessionStorage), and asking the user for one. How to ask
 * is wired in by main.js (the page's <dialog>, view/key-dialog.js): api.js and live.js need
 * a key, not a view, so they stay importable by `node --test`. */

const KEY_STORE = 'agv-planner.api-key';

/** The key in use, '' when none.  @returns {string} */
export const getKey = () => sessionStorage.getItem(KEY_STORE) || '';

export function forgetKey() { sessionStorage.removeItem(KEY_STORE); }

/** @typedef {(reason: string) => Promise<string | null>} KeyPrompt */

/** Until main.js wires the dialog in, nobody is asked: a refused request stays refused. */
let prompt = /** @type {KeyPrompt} */ (async () => null);

/** How to ask the user for a key.  @param {KeyPrompt} fn */
export function setKeyPrompt(fn) { prompt = fn; }

/** Ask for a key, saying why. Resolves to the key (kept for the tab), or null when the user
 *  cancelled.  @param {string} reason @returns {Promise<string | null>} */
export async function askKey(reason) {
  const key = await prompt(reason);
  if (key) sessionStorage.setItem(KEY_STORE, key);
  return key || null;
}
