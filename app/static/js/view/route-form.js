// @ts-check
/* view/route-form — "Request a route": the form (start and goal typed or picked on the
 * map; a known AGV may leave the start out: it starts where it stands), its checks, the
 * request, and the answer in words (or the problem, field by field). A dry run is drawn as
 * a preview; a committed route joins the map, with the make-way routes of the AGVs it moved
 * out of its way (maps with `idle_agvs: make_way`). */

import { planRoute } from '../actions.js';
import { esc, fmtDuration, fmtT, madeWayText, problemText, r3 } from '../format.js';
import { parseNode } from '../geometry.js';
import { notify, setPick, state } from '../store.js';
import { $, input } from './dom.js';

/** Show which field a click on the map fills (state.pick), if any. */
export function showPick() {
  const which = state.pick;
  for (const b of document.querySelectorAll('.pick')) b.classList.toggle('active', /** @type {HTMLElement} */ (b).dataset.pick === which);
  $('#pick-hint').hidden = !which;
  if (which) $('#pick-what').textContent = which;
}

/** A node picked on the map goes into the start or goal field.
 *  @param {'start' | 'goal'} which @param {string} nodeId */
export function fillPicked(which, nodeId) {
  const field = input(which === 'start' ? '#f-start' : '#f-goal');
  field.value = nodeId;
  field.removeAttribute('aria-invalid');
}

/** Grids take a compass heading, graphs degrees.  @param {boolean} isGrid */
export function showHeadingFor(isGrid) {
  $('#f-heading-grid').hidden = !isGrid;
  $('#f-heading-deg').hidden = isGrid;
}

/** An AGV chosen in the list: its id into the form, and where it will start from. */
function prefillFromAgv() {
  const id = input('#f-agv').value.trim();
  const rt = state.routes.get(id);
  const iw = state.idx && state.idx.idle.get(id);
  if (rt && rt.steps && rt.steps.length) { // its next route starts where this one ends
    const goal = rt.steps[rt.steps.length - 1];
    input('#f-start').value = String(goal.node);
    input('#f-time').value = String(r3(goal.atime));
  } else if (iw) {
    input('#f-start').value = String(iw.node);
  }
}

/** @param {string} id */
export function chooseAgv(id) {
  input('#f-agv').value = id;
  prefillFromAgv();
}

/** @param {string} html @param {boolean} ok */
function showResult(html, ok) {
  const el = $('#form-result');
  el.className = `result ${ok ? 'result--ok' : 'result--err'}`;
  el.innerHTML = html;
  el.hidden = false;
}

/** @param {SubmitEvent} e */
async function onSubmit(e) {
  e.preventDefault();
  const f = /** @type {HTMLFormElement} */ (e.target);
  const field = (/** @type {string} */ name) => /** @type {HTMLInputElement} */ (f.elements.namedItem(name));
  const agv = field('agv_id').value.trim();
  // An AGV the map knows starts where it stands when the start is left out (the service's rule).
  const known = state.routes.has(agv) || !!(state.idx && state.idx.idle.has(agv));
  const problems = [];
  for (const [name, label] of [['agv_id', 'AGV'], ['start', 'start node'], ['goal', 'goal node']]) {
    const bad = !field(name).value.trim() && !(name === 'start' && known);
    field(name).setAttribute('aria-invalid', bad ? 'true' : 'false');
    if (bad) problems.push(`give the ${label}`);
  }
  /** @type {Record<string, any>} */
  const body = { agv_id: agv, goal: parseNode(state.geo, field('goal').value),
    algorithm: field('algorithm').value, heuristic: field('heuristic').value, dry_run: field('dry_run').checked };
  if (field('start').value.trim()) body.start = parseNode(state.geo, field('start').value);
  const tText = field('start_time').value.trim();
  if (tText) {
    const t = Number(tText);
    if (!Number.isFinite(t)) { problems.push('the start time must be a number of seconds'); field('start_time').setAttribute('aria-invalid', 'true'); } else { body.start_time = t; field('start_time').setAttribute('aria-invalid', 'false'); }
  }
  if (state.map && state.map.kind === 'grid') {
    if (field('start_heading').value) body.start_heading = field('start_heading').value;
  } else {
    const h = input('#f-heading-deg').value.trim();
    if (h) { const n = Number(h); body.start_heading = Number.isFinite(n) ? n : h; }
  }
  if (problems.length) {
    showResult(`<h3>Not sent</h3><p>Please ${esc(problems.join(', '))}.</p>`, false);
    return;
  }
  const btn = /** @type {HTMLButtonElement} */ ($('#f-submit'));
  btn.disabled = true;
  btn.textContent = 'Planning…';
  // The request, and what the page does with the answer (preview, or the map and the
  // slider): actions.js. This form shows the answer in words.
  const r = await planRoute(body);
  btn.disabled = false;
  btn.textContent = 'Plan route';
  if (!r.ok) {
    const p = problemText(r);
    showResult(`<h3>${esc(p.title)}</h3>${p.detail ? `<p>${esc(p.detail)}</p>` : ''}${p.errors.length ? `<ul>${p.errors.map((x) => `<li>${esc(x)}</li>`).join('')}</ul>` : ''}`, false);
    return;
  }
  /** @type {import('../types.js').RouteCommitted} */
  const rt = r.data;
  const made = rt.made_way || [];
  /** @param {import('../types.js').Route} m */
  const where = (m) => { const ms = m.steps || []; return `${m.agv_id} ${ms.length ? `${ms[0].node} → ${ms[ms.length - 1].node}` : ''}`; };
  const movedWhere = madeWayText(made, { dry: body.dry_run, each: where });
  const st = rt.steps || [];
  const stops = st.filter((s) => s.tNode).length;
  const stats = rt.stats || {};
  const head = body.dry_run ? `Dry run for ${rt.agv_id} — nothing committed` : `Route committed for ${rt.agv_id}`;
  const stepsTxt = st.map((s) => `${s.node}${s.tNode ? '•' : ''}@${fmtT(s.atime).replace(' s', '')}`).join(' → ');
  showResult(`<h3>${esc(head)}</h3><p>${esc(st[0] ? st[0].node : '')} → ${esc(st.length ? st[st.length - 1].node : '')}: leaves ${esc(fmtT(rt.start_time))}, arrives ${esc(fmtT(rt.arrival_time))} (${esc(fmtDuration(rt.arrival_time - rt.start_time))}, ${st.length} steps, ${stops} stops)</p>`
    + `<p class="muted">${esc(stats.algorithm || body.algorithm)} / ${esc(stats.heuristic || body.heuristic)}${stats.expanded !== undefined ? ` · ${esc(stats.expanded)} expanded, ${esc(stats.generated)} generated` : ''}${stats.planning_ms !== undefined ? ` · ${esc(Number(stats.planning_ms).toFixed(2))} ms` : ''}</p>`
    + (movedWhere ? `<p class="made-way">${esc(movedWhere[0].toUpperCase() + movedWhere.slice(1))}</p>` : '')
    + `<p class="steps" title="node@arrival time, • = stops there">${esc(stepsTxt)}</p>`, true);
}

export function initRouteForm() {
  for (const b of document.querySelectorAll('.pick')) {
    b.addEventListener('click', () => {
      const which = /** @type {'start' | 'goal'} */ (/** @type {HTMLElement} */ (b).dataset.pick);
      setPick(state.pick === which ? null : which);
      notify('pick');
    });
  }
  $('#f-agv').addEventListener('change', prefillFromAgv);
  $('#route-form').addEventListener('submit', (e) => { onSubmit(/** @type {SubmitEvent} */ (e)); });
}
