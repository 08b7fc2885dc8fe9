// @ts-check
/* view/agv-list — the AGVs of the map (with a route or idle), one row each: what it does at
 * the slider's time, its tags (idle, holds, blocked, waits for; on its route's line why it
 * was planned: making way for another, re-planned), and its buttons: Progress, Delay (delay
 * until, Breakdown, Repaired), Release, Remove, and on maps whose idle AGVs make way the
 * Movable switch. Rows are keyed: a redraw replaces only the rows whose content changed. */

import {
  releaseRoute, removeAgv, reportDelay, reportProgress, toggleMovable,
} from '../actions.js';
import { agvColour, esc, fmtStart, fmtT, reasonText, waitText } from '../format.js';
import { statusText } from '../motion.js';
import { makesWay } from '../movable.js';
import { notify, state, toggleDelay, toggleProgress, toggleSelectedAgv } from '../store.js';
import { motionContext } from './agvs.js';
import { $ } from './dom.js';
import { chooseAgv } from './route-form.js';

/** @typedef {import('../types.js').Route} Route */
/** @typedef {{ html: string, el: HTMLElement, status: string | null }} Row */

/** @type {Map<string, Row>} agv → its row */
const rowCache = new Map();
/** The AGV ids last put in the form's <datalist>. */
let datalistKey = '';

/** @param {string} id */
function agvRowHtml(id) {
  const { idle, holdsBy } = /** @type {NonNullable<typeof state.idx>} */ (state.idx);
  const rt = state.routes.get(id); const iw = idle.get(id);
  const holds = holdsBy.get(id);
  let tags = (iw ? '<span class="tag tag--idle">idle</span>' : '') + (holds ? `<span class="tag tag--hold">${holds} hold${holds > 1 ? 's' : ''}</span>` : '');
  if (rt && rt.blocked) tags += `<span class="tag tag--blocked" title="blocked at step ${rt.blocked.step}${rt.blocked.by ? ` by ${esc(waitText(rt.blocked.by))}` : ''}">blocked</span>`;
  else if (rt && rt.waiting_for && rt.waiting_for.length) tags += `<span class="tag tag--wait">waits for ${esc(waitText(rt.waiting_for[0]))}</span>`;
  if (rt && rt.cancelled) tags += '<span class="tag">cancelled</span>';
  // Why the route was planned leads its line (the name's line has the buttons beside it).
  const why = rt ? reasonText(rt) : '';
  let whyTag = '';
  if (rt && why) {
    const title = rt.reason === 'make_way' ? `moved out of the way of ${rt.for_agv || 'another AGV'}'s route, to a free node nearby` : 'its route was planned anew on its way';
    whyTag = `<span class="tag tag--${rt.reason === 'make_way' ? 'makeway' : 'replan'}" title="${esc(title)}">${esc(why)}</span> `;
  }
  // The switch only where it matters: the service moves movable AGVs on make-way maps only.
  const movable = makesWay(state.map) ? movableButton(state.movable.has(id)) : '';
  let sub; let actions;
  if (rt) {
    const st = rt.steps || [];
    const stops = st.filter((x) => x.tNode).length;
    const released = typeof rt.released_until === 'number' ? ` · released to step ${rt.released_until} of ${st.length - 1}` : '';
    sub = `${whyTag}${esc(st[0] ? st[0].node : '?')} → ${esc(st.length ? st[st.length - 1].node : '?')} · ${esc(fmtT(rt.start_time))} – ${esc(fmtT(rt.arrival_time))} · ${st.length} steps, ${stops} stops${released}`;
    actions = movable + '<button class="btn btn--small" type="button" data-act="progress" title="Mark progress">Progress</button><button class="btn btn--small" type="button" data-act="delay" title="Report a delay or a breakdown">Delay</button><button class="btn btn--small btn--danger" type="button" data-act="release" title="Cancel the route and release its windows">Release</button>';
  } else {
    sub = iw ? `idle at node ${esc(iw.node)} since ${esc(fmtStart(iw.start))}` : '';
    actions = movable + '<button class="btn btn--small btn--danger" type="button" data-act="remove" title="Remove the AGV and release what it holds">Remove</button>';
  }
  let inline = '';
  if (rt && state.progressOpen === id) {
    const opts = (rt.steps || []).map((x, i) => `<option value="${i}">node ${esc(x.node)} · ${esc(fmtT(x.atime))}</option>`).join('');
    inline = `<div class="inline"><select data-role="progress-node" aria-label="Node reached">${opts}</select><button class="btn btn--small btn--primary" type="button" data-act="progress-node">Reached node</button><button class="btn btn--small" type="button" data-act="progress-time">At slider time</button></div>`;
  }
  if (rt && state.delayOpen === id) {
    const until = Math.round((state.time + 10) * 100) / 100;
    inline += `<div class="inline"><label>until <input type="number" step="any" data-role="delay-until" value="${until}" aria-label="Cannot leave before (s)"></label><button class="btn btn--small btn--primary" type="button" data-act="delay-until" title="It stands at its last reported node and cannot leave before then">Delay</button><button class="btn btn--small btn--danger" type="button" data-act="breakdown" title="It holds its node with no end; routes behind it are blocked">Breakdown</button>${rt.blocked ? '<button class="btn btn--small" type="button" data-act="repaired" title="It can leave from the slider time on">Repaired</button>' : ''}</div>`;
  }
  return `<span class="swatch" style="background:${agvColour(id)}"></span><span class="agv-name">${esc(id)}${tags}</span><span class="agv-actions">${actions}</span><span class="agv-sub">${sub}</span>${rt ? '<span class="agv-status" data-status></span>' : ''}${inline}`;
}

/** The Movable switch of a row: a toggle button (aria-pressed), so Tab reaches it and
 *  Enter or Space flips it.  @param {boolean} on */
function movableButton(on) {
  const title = on ? 'Movable: the service may move it out of the way while it stands idle or parked (click: keep it where it stands)'
    : 'Not movable: it keeps its node while it stands idle or parked (click: let the service move it out of the way)';
  return `<button class="btn btn--small btn--toggle" type="button" data-act="movable" aria-pressed="${on}" title="${esc(title)}">movable</button>`;
}

/** The list, from state.idx.agvs; also the form's AGV suggestions. */
export function renderAgvList() {
  if (!state.idx) return;
  const box = $('#routes');
  const { agvs } = state.idx;
  $('#agv-count').textContent = String(agvs.length);
  const dk = agvs.join('\u0000');
  if (dk !== datalistKey) { datalistKey = dk; $('#agv-list').innerHTML = agvs.map((a) => `<option value="${esc(a)}">`).join(''); }
  if (!agvs.length) {
    rowCache.clear();
    box.innerHTML = '<p class="muted">No routes or idle AGVs on this map yet. Request one above.</p>';
    return;
  }
  const empty = box.querySelector(':scope > p');
  if (empty) empty.remove();
  const want = new Set(agvs);
  for (const [id, c] of rowCache) if (!want.has(id)) { c.el.remove(); rowCache.delete(id); }
  /** @type {HTMLElement | null} */
  let prev = null;
  for (const id of agvs) {
    const html = agvRowHtml(id);
    let c = rowCache.get(id);
    if (!c || c.html !== html) {
      const el = document.createElement('div');
      el.dataset.agv = id;
      el.innerHTML = html;
      if (c) c.el.replaceWith(el);
      c = { html, el, status: null };
      rowCache.set(id, c);
      const rt = state.routes.get(id);
      if (rt) setStatus(c, rt);
    }
    const cls = `agv-row${state.selAgv === id ? ' sel' : ''}`;
    if (c.el.className !== cls) c.el.className = cls;
    /** @type {ChildNode | null} */
    const next = prev ? prev.nextSibling : box.firstChild;
    if (next !== c.el) box.insertBefore(c.el, next);
    prev = c.el;
  }
}

/** @param {Row} c @param {Route} rt */
function setStatus(c, rt) {
  const s = c.el.querySelector('[data-status]');
  if (!s) return;
  const ctx = motionContext(rt);
  const txt = ctx ? statusText(rt, state.time, ctx) : '';
  if (c.status !== txt) { s.textContent = txt; c.status = txt; }
}

/** Each row's "what it does now", for state.time. */
export function updateStatuses() {
  for (const [id, c] of rowCache) {
    const rt = state.routes.get(id);
    if (rt) setStatus(c, rt);
  }
}

/**
 * A button of a row: opening and closing its controls here, what the service must hear
 * in actions.js (which reports the outcome).
 * @param {string} act its data-act
 * @param {string} id the AGV
 * @param {HTMLElement} row
 */
async function onAction(act, id, row) {
  switch (act) {
    case 'release': await releaseRoute(id); break;
    case 'remove': await removeAgv(id); break;
    case 'progress': {
      toggleProgress(id);
      renderAgvList();
      const sel = /** @type {HTMLSelectElement | null} */ ($('#routes').querySelector(`.agv-row[data-agv="${CSS.escape(id)}"] select`));
      const rt = state.routes.get(id);
      if (state.progressOpen && sel && rt) { // preselect the step the vehicle is at or last passed
        let i = 0;
        while (i + 1 < rt.steps.length && rt.steps[i + 1].atime <= state.time) i++;
        sel.value = String(i);
      }
      break;
    }
    case 'progress-node': // the step chosen in the row's select
      await reportProgress(id, Number(/** @type {HTMLSelectElement} */ (row.querySelector('[data-role="progress-node"]')).value));
      break;
    case 'progress-time': // where its route has it at the slider's time
      await reportProgress(id, null);
      break;
    case 'movable': {
      if (!(await toggleMovable(id))) break;
      // The row was drawn anew: keep the keyboard where it was.
      const again = /** @type {HTMLElement | null} */ ($('#routes').querySelector(`.agv-row[data-agv="${CSS.escape(id)}"] [data-act="movable"]`));
      if (again) again.focus();
      break;
    }
    case 'delay':
      toggleDelay(id);
      renderAgvList();
      break;
    // Delay: it cannot leave before the time typed; a breakdown has no end (null);
    // repaired: it can leave from the slider's time on.
    case 'delay-until':
      await reportDelay(id, Number(/** @type {HTMLInputElement} */ (row.querySelector('[data-role="delay-until"]')).value));
      break;
    case 'breakdown': await reportDelay(id, null); break;
    case 'repaired': await reportDelay(id, state.time); break;
    default: break;
  }
}

/** Clicks on the list: a row selects its AGV (and fills the form), a button acts. */
export function initAgvList() {
  $('#routes').addEventListener('click', async (e) => {
    const target = /** @type {HTMLElement} */ (e.target);
    const row = /** @type {HTMLElement | null} */ (target.closest('.agv-row'));
    if (!row) return;
    const id = /** @type {string} */ (row.dataset.agv);
    const act = /** @type {HTMLButtonElement | null} */ (target.closest('[data-act]'));
    if (!act) {
      if (target.closest('select')) return;
      toggleSelectedAgv(id);
      chooseAgv(id);
      notify('select');
      return;
    }
    act.disabled = true;
    try {
      await onAction(/** @type {string} */ (act.dataset.act), id, row);
    } finally { act.disabled = false; }
  });
}
