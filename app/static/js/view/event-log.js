// @ts-check
/* view/event-log — the "Events" panel: the last 60 events of the map's stream, newest first,
 * each with its id, type and what it was about (for a route: whose, from where to where, and
 * why, when it was not a plain request: "P: 3 → 11, making way for A"). */

import { closureWhat } from '../closures.js';
import { esc, fmtT, reasonText } from '../format.js';
import { $ } from './dom.js';

/** @param {string} id the event id @param {string} type @param {unknown} data */
export function logEvent(id, type, data) {
  const ol = $('#events');
  const d = /** @type {Record<string, any>} */ (data && typeof data === 'object' ? data : {});
  let what = '';
  if (type.startsWith('route.')) {
    const st = d.steps || [];
    const why = reasonText(d);
    what = `${d.agv_id ?? ''}${st.length ? `: ${st[0].node} → ${st[st.length - 1].node}` : ''}${why ? `, ${why}` : ''}`;
  } else if (type === 'progress') what = `${d.agv_id ?? ''} at ${d.node !== undefined && d.node !== null ? `node ${d.node}` : fmtT(d.time)}${d.released !== undefined ? `, ${d.released} released` : ''}`;
  else if (type.startsWith('hold.')) what = `${d.agv_id ?? ''} at node ${d.node ?? '?'}`;
  else if (type.startsWith('closure.')) what = `${d.id ?? ''}: ${closureWhat(d)}${d.state && type !== 'closure.removed' ? ` (${d.state})` : ''}`;
  else if (type.startsWith('agv.')) what = `${d.agv_id ?? ''}${d.node !== undefined ? ` at node ${d.node}` : ''}`;
  else if (type === 'reset') what = 'missed too much: reloading';
  const li = document.createElement('li');
  li.className = 'fresh';
  li.dataset.type = type;
  li.innerHTML = `<span class="ev-id">#${esc(id || '')}</span><span class="ev-type">${esc(type)}</span><span class="ev-what" title="${esc(what)}">${esc(what)}</span>`;
  ol.prepend(li);
  while (ol.children.length > 60) /** @type {Element} */ (ol.lastElementChild).remove();
}
