// @ts-check
/* view/node-panel — the selected node: its coordinates and windows (the ones held at the
 * slider's time highlighted), a button to remove a hold or reopen a closure, a form to add
 * a hold (the requests: actions.js). */

import { addHold, removeHold, reopenClosure } from '../actions.js';
import { agvColour, esc, fmtStart, fmtT, r3, reasonText } from '../format.js';
import { isNow } from '../motion.js';
import { state } from '../store.js';
import { $ } from './dom.js';
import { toast } from './toast.js';

export function renderNodePanel() {
  const box = $('#node-info');
  const key = state.selNode;
  if (key === null) {
    $('#node-title').textContent = 'Node';
    box.innerHTML = '<p class="muted">Click a node on the map or a row of the chart to list its windows.</p>';
    return;
  }
  $('#node-title').textContent = `Node ${key}`;
  const g = state.geo; const i = g ? g.byKey.get(key) : undefined;
  const list = state.windows.atNode(key);
  const facts = !g || i === undefined ? '<span>not on the map</span>'
    : `<span>x <b>${esc(r3(g.xs[i]))}</b></span><span>y <b>${esc(r3(g.ys[i]))}</b></span><span><b>${list.length}</b> window${list.length === 1 ? '' : 's'}</span>`;
  /** @param {import('../types.js').TimeWindow} w */
  const why = (w) => { const rt = w.kind === 'route' ? state.routes.get(w.agv_id) : undefined; const t = rt ? reasonText(rt) : ''; return t ? ` <span class="muted small">(${esc(t)})</span>` : ''; };
  const rows = list.map((w) => `<tr class="${isNow(w, state.time) ? 'now' : ''}"><td>${esc(w.kind)}</td><td class="holder"><span class="swatch" style="display:inline-block;vertical-align:-1px;width:9px;height:9px;background:${w.kind === 'closure' ? '#c62828' : agvColour(w.agv_id)}"></span> ${esc(w.agv_id)}${why(w)}</td><td>${esc(fmtStart(w.start))}</td><td>${esc(fmtT(w.end))}</td><td>${w.atime !== null && w.atime !== undefined ? esc(fmtT(w.atime)) : ''}${w.kind === 'route' ? (w.tNode ? ' stop' : ' pass') : ''}</td><td>${w.kind === 'hold' ? `<button class="btn btn--small btn--danger" type="button" data-del-hold="${esc(w.id)}" title="Remove this hold">✕</button>` : ''}${w.kind === 'closure' ? `<button class="btn btn--small btn--danger" type="button" data-reopen="${esc(w.agv_id)}" title="Reopen (closure ${esc(w.agv_id)})">Reopen</button>` : ''}</td></tr>`).join('');
  box.innerHTML = `<div class="node-facts">${facts}</div>`
    + (list.length ? `<table class="win-table"><thead><tr><th>kind</th><th>holder</th><th>from</th><th>to</th><th>at</th><th></th></tr></thead><tbody>${rows}</tbody></table>` : '<p class="muted">No windows: nobody holds this node.</p>')
    + (i !== undefined ? `<form class="hold-form" data-hold-form><label class="field"><span>Hold for</span><input name="holder" placeholder="forklift-3" required></label><label class="field"><span>from (s)</span><input name="start" inputmode="decimal" value="${esc(r3(state.time))}" required></label><label class="field"><span>to (s)</span><input name="end" inputmode="decimal" placeholder="no end"></label><button class="btn btn--small" type="submit">Hold</button></form>` : '');
}

/** The panel's buttons (remove a hold) and form (add one). */
export function initNodePanel() {
  const box = $('#node-info');
  box.addEventListener('click', async (e) => {
    const rb = /** @type {HTMLButtonElement | null} */ (/** @type {HTMLElement} */ (e.target).closest('[data-reopen]'));
    if (rb) { rb.disabled = true; if (!(await reopenClosure(/** @type {string} */ (rb.dataset.reopen)))) rb.disabled = false; return; }
    const b = /** @type {HTMLButtonElement | null} */ (/** @type {HTMLElement} */ (e.target).closest('[data-del-hold]'));
    if (!b) return;
    const id = /** @type {string} */ (b.dataset.delHold);
    b.disabled = true;
    if (!(await removeHold(id))) b.disabled = false;
  });
  box.addEventListener('submit', async (e) => {
    const form = /** @type {HTMLFormElement | null} */ (/** @type {HTMLElement} */ (e.target).closest('[data-hold-form]'));
    if (!form) return;
    e.preventDefault();
    const field = (/** @type {string} */ name) => /** @type {HTMLInputElement} */ (form.elements.namedItem(name)).value.trim();
    const holder = field('holder');
    const start = Number(field('start'));
    const end = field('end') === '' ? null : Number(field('end'));
    if (!holder || !Number.isFinite(start) || (end !== null && !Number.isFinite(end))) {
      toast('A hold needs a holder, a start time and an end time (or none).', true);
      return;
    }
    if (state.selNode !== null) await addHold(state.selNode, holder, start, end);
  });
}
