// @ts-check
/* view/closures — the "Closures" panel: every closure of the shown map (id, what it closes,
 * pending or active, its time and reason, the AGVs it affects, whom it waits for) with a
 * Reopen button each; and a field to close a node or lane by typing it (the keyboard's way
 * to what a click in "Close…" mode does). */

import { reopenClosure } from '../actions.js';
import { byNatural, esc, fmtSpan, waitText } from '../format.js';
import { closureWhat, parseTarget } from '../closures.js';
import { parseNode } from '../geometry.js';
import { state } from '../store.js';
import { offer } from './closure-form.js';
import { $, input } from './dom.js';
import { toast } from './toast.js';

export function renderClosureList() {
  const box = $('#closures');
  const list = [...state.closures.values()].sort((a, b) => byNatural(a.id, b.id));
  $('#closure-count').textContent = String(list.length);
  if (!list.length) { box.innerHTML = '<p class="muted">Nothing closed.</p>'; return; }
  box.innerHTML = list.map((c) => {
    const st = c.state || 'active';
    const affected = c.affected || []; const waits = c.waiting_for || [];
    const sub = [fmtSpan(c.start, c.end), c.reason || '',
      affected.length ? `affects ${affected.join(', ')}` : 'affects no AGV',
      waits.length ? `waits for ${waits.map(waitText).join(', ')} to leave` : ''].filter(Boolean).join(' · ');
    return `<div class="closure-row closure-row--${esc(st)}" data-closure="${esc(c.id)}">`
      + `<span class="closure-id">${esc(c.id)}</span>`
      + `<span class="closure-what">${esc(closureWhat(c))}<span class="tag ${st === 'pending' ? 'tag--pending' : 'tag--closed'}">${esc(st)}</span></span>`
      + `<button class="btn btn--small btn--danger" type="button" data-reopen="${esc(c.id)}" aria-label="Reopen ${esc(closureWhat(c))} (${esc(c.id)})">Reopen</button>`
      + `<span class="closure-sub">${esc(sub)}</span></div>`;
  }).join('');
}

export function initClosureList() {
  $('#closures').addEventListener('click', async (e) => {
    const b = /** @type {HTMLButtonElement | null} */ (/** @type {HTMLElement} */ (e.target).closest('[data-reopen]'));
    if (!b) return;
    b.disabled = true;
    if (!(await reopenClosure(/** @type {string} */ (b.dataset.reopen)))) b.disabled = false;
  });
  $('#closure-add').addEventListener('submit', (e) => {
    e.preventDefault();
    const field = input('#closure-target');
    const g = state.geo;
    const has = (/** @type {string} */ t) => !!g && g.byKey.has(t);
    const t = parseTarget(field.value.replace(/^\s*(node|lane)s?\s+/i, ''), has, (x) => parseNode(g, x));
    if (!t) { field.setAttribute('aria-invalid', 'true'); toast('Type a node (12) or a lane (3-4) to close.', true); return; }
    field.removeAttribute('aria-invalid');
    offer(t, null, true);
  });
}
