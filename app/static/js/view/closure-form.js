// @ts-check
/* view/closure-form — closing and reopening from the map: the "Close…" mode (its button and
 * hint), the small form a node or lane opens in that mode (reason, from, to, replan) which
 * closes it (actions.js addClosure), and the offer to reopen a closed node or lane, in any
 * mode. Refusals (409, 422) are reported (the toast); the form stays open to try again. */

import { addClosure, reopenClosure } from '../actions.js';
import { closureBody, closureWhat } from '../closures.js';
import { esc, fmtSpan, waitText } from '../format.js';
import { notify, setClosing, setPick, state } from '../store.js';
import { $ } from './dom.js';
import { toast } from './toast.js';

/** @typedef {import('../types.js').NodeId} NodeId */
/** @typedef {import('../types.js').Closure} Closure */
/** @typedef {{ nodes: NodeId[], lanes: NodeId[][] }} Target */

/** What the open form is about (null: it is closed). */
let current = /** @type {Target | null} */ (null);
/** Where it was opened (a screen point; null: the map's top left). */
let openedAt = /** @type {{ x: number, y: number } | null} */ (null);
/** Where the focus goes back to when the form closes. */
let returnFocus = /** @type {HTMLElement | null} */ (null);

const pop = () => /** @type {HTMLFormElement} */ ($('#closure-pop'));

/** The closures that hold any part of a target now.  @param {Target} t @returns {Closure[]} */
export function closuresOf(t) {
  /** @type {Map<string, Closure>} */ const seen = new Map();
  for (const n of t.nodes) for (const c of state.closures.atNode(n)) seen.set(String(c.id), c);
  for (const l of t.lanes) for (const c of state.closures.atLane(l[0], l[1])) seen.set(String(c.id), c);
  return [...seen.values()];
}

/**
 * A node or lane chosen (a click on the map at a screen point, or typed: `at` null). Closed
 * already: offer to reopen it; else, when `close`, the form to close it; else nothing.
 * @param {Target} t @param {{ x: number, y: number } | null} at @param {boolean} close
 * @returns {boolean} whether something was offered
 */
export function offer(t, at, close) {
  const closed = closuresOf(t);
  if (closed.length) { show(t, reopenHtml(t, closed), at); return true; }
  if (close) { show(t, closeHtml(t), at); return true; }
  hidePop();
  return false;
}

/** @param {Target} t */
const label = (t) => closureWhat(t);

/** @param {Target} t */
function closeHtml(t) {
  return `<h3>Close ${esc(label(t))}</h3>`
    + '<label class="field"><span>Reason</span><input name="reason" placeholder="e.g. spill, maintenance"></label>'
    + '<div class="closure-times"><label class="field"><span>from (s)</span><input name="from" inputmode="decimal" placeholder="now" title="empty: now on the server clock"></label>'
    + '<label class="field"><span>to (s)</span><input name="to" inputmode="decimal" placeholder="open-ended" title="empty: until reopened"></label></div>'
    + '<label class="check"><input type="checkbox" name="replan"> replan the routes that meet it</label>'
    + '<div class="form-actions"><button class="btn btn--small" type="button" data-act="cancel">Cancel</button>'
    + `<button class="btn btn--small btn--primary" type="submit" data-act="close">Close ${esc(label(t))}</button></div>`;
}

/** @param {Target} t @param {Closure[]} closed */
function reopenHtml(t, closed) {
  const items = closed.map((c) => `<li><span><b>${esc(c.id)}</b> · ${esc(c.state || 'active')} · ${esc(closureWhat(c))} · ${esc(fmtSpan(c.start, c.end))}`
    + `${c.reason ? ` · ${esc(c.reason)}` : ''}${(c.waiting_for || []).length ? ` · waits for ${esc((c.waiting_for || []).map(waitText).join(', '))}` : ''}</span>`
    + `<button class="btn btn--small btn--danger" type="button" data-reopen="${esc(c.id)}">Reopen</button></li>`).join('');
  return `<h3>${esc(label(t)[0].toUpperCase() + label(t).slice(1))} is closed</h3><ul class="closure-pop-list">${items}</ul>`
    + '<div class="form-actions"><button class="btn btn--small" type="button" data-act="cancel">Keep closed</button></div>';
}

/** Show the form with `html`, by a screen point (or the map's top left), focus inside.
 *  @param {Target} t @param {string} html @param {{ x: number, y: number } | null} at */
function show(t, html, at) {
  const f = pop();
  if (!current) returnFocus = /** @type {HTMLElement | null} */ (document.activeElement);
  current = t; openedAt = at;
  f.innerHTML = html;
  f.setAttribute('aria-label', f.querySelector('h3')?.textContent || 'Closure');
  f.hidden = false;
  const wrap = $('#map-wrap').getBoundingClientRect();
  const w = f.offsetWidth; const h = f.offsetHeight;
  const x = at ? at.x - wrap.left + 14 : 12; const y = at ? at.y - wrap.top + 14 : 44;
  f.style.left = `${Math.max(6, Math.min(x, wrap.width - w - 6))}px`;
  f.style.top = `${Math.max(6, Math.min(y, wrap.height - h - 6))}px`;
  const first = /** @type {HTMLElement | null} */ (f.querySelector('input, [data-reopen]'));
  if (first) first.focus();
}

/** Close the form; the focus goes back where it was. */
export function hidePop() {
  const f = pop();
  if (f.hidden) return;
  f.hidden = true; f.innerHTML = ''; current = null;
  if (returnFocus && document.contains(returnFocus)) returnFocus.focus();
  returnFocus = null;
}

/** @param {HTMLFormElement} f */
async function onSubmit(f) {
  if (!current) return;
  const t = current;
  const field = (/** @type {string} */ name) => /** @type {HTMLInputElement} */ (f.elements.namedItem(name));
  const built = closureBody(t, { reason: field('reason').value, from: field('from').value, to: field('to').value, replan: field('replan').checked });
  if ('error' in built) { toast(`Not sent: ${built.error}.`, true); return; }
  const btn = /** @type {HTMLButtonElement} */ (f.querySelector('[data-act="close"]'));
  btn.disabled = true;
  const ok = await addClosure(built.body);
  btn.disabled = false;
  if (ok) hidePop();
}

/** Show the mode: the button pressed, the hint, the cursor. */
export function showClosing() {
  const b = $('#close-mode');
  b.setAttribute('aria-pressed', String(state.closing));
  b.classList.toggle('active', state.closing);
  $('#close-hint').hidden = !state.closing;
  $('#map').classList.toggle('closing', state.closing);
  if (!state.closing && current && !closuresOf(current).length) hidePop();
}

export function initClosureForm() {
  $('#close-mode').addEventListener('click', () => {
    setClosing(!state.closing);
    if (state.closing && state.pick) { setPick(null); notify('pick'); }
    notify('closing');
  });
  const f = pop();
  f.addEventListener('submit', (e) => { e.preventDefault(); onSubmit(f); });
  f.addEventListener('click', async (e) => {
    const el = /** @type {HTMLElement} */ (e.target);
    if (el.closest('[data-act="cancel"]')) { hidePop(); return; }
    const b = /** @type {HTMLButtonElement | null} */ (el.closest('[data-reopen]'));
    if (!b) return;
    b.disabled = true;
    if (await reopenClosure(/** @type {string} */ (b.dataset.reopen))) {
      const t = current;
      if (t && closuresOf(t).length) offer(t, openedAt, false); else hidePop();
    } else b.disabled = false;
  });
  // Esc closes the form (and only the form: the page's own Esc handler does not see it).
  f.addEventListener('keydown', (e) => { if (e.key === 'Escape') { e.stopPropagation(); e.preventDefault(); hidePop(); } });
  f.addEventListener('pointerdown', (e) => e.stopPropagation());
}
