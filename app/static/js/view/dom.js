// @ts-check
/* view/dom — the few DOM helpers every view uses. */

export const SVGNS = 'http://www.w3.org/2000/svg';

/** The page's element for a selector; the page has every one the views ask for, so a
 *  missing one is a bug that should fail loudly.
 *  @param {string} sel @returns {HTMLElement} */
export function $(sel) {
  const el = document.querySelector(sel);
  if (!el) throw new Error(`the page has no ${sel}`);
  return /** @type {HTMLElement} */ (el);
}

/** An <input>, <select> or <output> by selector, typed so its `value` can be read.
 *  @param {string} sel @returns {HTMLInputElement} */
export const input = (sel) => /** @type {HTMLInputElement} */ ($(sel));

/**
 * Keep one SVG <g> per AGV in `layer`, rebuilt only when its item changed (by identity):
 * `build` fills a new group, `update` (optional) refreshes a kept one.
 * @template T
 * @template {{ item: T, el: SVGGElement }} C
 * @param {Element} layer
 * @param {Map<string, C>} cache agv → its group
 * @param {ReadonlyMap<string, T>} wanted agv → item
 * @param {(fresh: C) => void} build
 * @param {(kept: C) => void} [update]
 */
export function syncKeyed(layer, cache, wanted, build, update) {
  for (const [agv, c] of cache) {
    if (!wanted.has(agv)) { c.el.remove(); cache.delete(agv); }
  }
  for (const [agv, item] of wanted) {
    const c = cache.get(agv);
    if (c && c.item === item) { if (update) update(c); continue; }
    const el = /** @type {SVGGElement} */ (document.createElementNS(SVGNS, 'g'));
    const fresh = /** @type {C} */ ({ item, el });
    build(fresh);
    if (c) c.el.replaceWith(el); else layer.appendChild(el);
    cache.set(agv, fresh);
  }
}
