// @ts-check
/* main — the page's start: which map to show (the #map= of the address, else paper-8x8,
 * else the first), loading it, and the one subscriber of the store, which redraws what a
 * change touches. A redraw rebuilds the derived indexes and every view; the time of each
 * is kept in probe.js for the browser test.
 *
 * The web view: plain JS modules + SVG, no build step, no external resources. It talks to
 * the REST contract (v1), with URLs relative to the page (api.js):
 *   GET  v1/maps, v1/maps/{id}?include=geometry, v1/maps/{id}/routes, …/reservations
 *   GET  v1/maps/{id}/closures, …/agvs
 *   POST v1/maps/{id}/routes, …/agvs/{agv}/progress, …/agvs/{agv}/delay, …/reservations, …/closures
 *   PATCH v1/maps/{id}/agvs/{agv} (its `movable`)
 *   DELETE v1/maps/{id}/routes/{agv}, …/agvs/{agv}, …/reservations/{rid}, …/closures/{cid}
 *   GET  v1/maps/{id}/events (Server-Sent Events: live.js)
 * The modules: format, geometry, motion, windows, closures, movable (pure, tested with `node --test`); store
 * (the state and every change to it); api, sync, live (the service), key (the API key),
 * report (what those have to say); actions (the controller: every user action that asks
 * the service something); view/* (the DOM).
 * The layers: views call actions.js, never api.js or sync.js; api, sync, live and actions
 * import no view, they report (report.js, key.js's prompt, live.js's hooks) and this
 * module, the only one that knows both sides, wires those to the toast, the key dialog,
 * the header and the event log (tests/web/js/layers.test.mjs keeps it so).
 * The views never call each other's redraws: they change the store and notify it, and
 * this module, which knows them all, draws. */

import { api, enc, mapPath } from './api.js';
import { problemText } from './format.js';
import { askKey, forgetKey, getKey, setKeyPrompt } from './key.js';
import { closeEvents, openEvents, wireLive } from './live.js';
import { probe } from './probe.js';
import { onReport } from './report.js';
import { beginMapLoad, notify, reindex, setClosing, setMap, setMaps, setPick, state, subscribe } from './store.js';
import { loadState } from './sync.js';
import { initAgvList, renderAgvList, updateStatuses } from './view/agv-list.js';
import { drawAgvs, placeAgvs } from './view/agvs.js';
import { hidePop, initClosureForm, showClosing } from './view/closure-form.js';
import { initClosureList, renderClosureList } from './view/closures.js';
import { $ } from './view/dom.js';
import { initGantt, placeCursor, renderGantt } from './view/gantt.js';
import { logEvent } from './view/event-log.js';
import { renderMapList, renderMeta, setLive, showMapId } from './view/header.js';
import { promptKey, showKeyButton } from './view/key-dialog.js';
import { drawClosures, drawHolds, drawRoutes, drawSelection, markHoldsNow } from './view/layers.js';
import { applyView, drawStatic, fitView, initMap, showEmpty, showPicking } from './view/map.js';
import { initNodePanel, renderNodePanel } from './view/node-panel.js';
import { initRouteForm, showHeadingFor, showPick } from './view/route-form.js';
import { initTimebar, play, showTime, updateSlider } from './view/timebar.js';
import { toast } from './view/toast.js';

// ---- maps ----------------------------------------------------------------------------------
/** @returns {Promise<boolean>} whether the list could be read */
async function loadMapList() {
  const r = await api('GET', 'v1/maps');
  if (!r.ok) { showEmpty(`Could not list the maps: ${problemText(r).detail || problemText(r).title}`); return false; }
  setMaps((r.data && r.data.items) || []);
  renderMapList();
  return true;
}

/** The map the address asks for, else paper-8x8, else the first.  @returns {string | null} */
function wantedMap() {
  const m = /(?:^|[#&])map=([^&]+)/.exec(location.hash);
  const want = m ? decodeURIComponent(m[1]) : null;
  if (want && state.maps.some((x) => x.id === want)) return want;
  if (state.maps.some((x) => x.id === 'paper-8x8')) return 'paper-8x8';
  return state.maps.length ? state.maps[0].id : null;
}

/** Show a map: its geometry (drawn once), then its routes and windows, then live.
 *  @param {string | null} id */
async function loadMap(id) {
  closeEvents();
  hidePop();
  const seq = beginMapLoad(id);
  if (!id) { showEmpty('The service holds no maps yet: POST /v1/maps adds one.'); return; }
  history.replaceState(null, '', `#map=${enc(id)}`);
  showMapId();
  const r = await api('GET', mapPath('?include=geometry'));
  if (seq !== state.loadSeq) return;
  if (!r.ok) { showEmpty(`Could not load map ${id}: ${problemText(r).detail || problemText(r).title}`); return; }
  setMap(r.data);
  showEmpty(state.geo ? '' : `Map ${id} has no nodes in its resource (GET /v1/maps/{id}?include=geometry): it cannot be drawn.`);
  drawStatic();
  renderMeta();
  showHeadingFor(r.data.kind === 'grid');
  fitView();
  openEvents(); // first, so that no change falls between the snapshot and the stream
  if (await loadState(seq)) notify('load');
}

// ---- redraw --------------------------------------------------------------------------------
/** Rebuild the derived indexes and every view, timing each phase.  @param {string} reason */
function redraw(reason) {
  const t0 = performance.now();
  /** @type {Record<string, number>} */
  const phases = {};
  let tp = t0;
  const phase = (/** @type {string} */ name) => { const now = performance.now(); phases[name] = Math.round((now - tp) * 100) / 100; tp = now; };
  reindex(); phase('index');
  updateSlider();
  drawClosures(); phase('closures');
  drawHolds(); phase('holds');
  drawRoutes(); phase('routes');
  drawAgvs(); phase('agvs');
  renderAgvList(); phase('list');
  renderNodePanel(); phase('node');
  renderClosureList(); phase('closures-list');
  renderGantt(); phase('gantt');
  // Flush style and layout inside the measurement, so that the number includes it.
  void document.body.offsetHeight; phase('layout');
  const ms = performance.now() - t0;
  const R = probe.__redraws;
  R.phases = phases;
  probe.__lastRedrawMs = ms;
  R.count += 1;
  R.byReason[reason] = (R.byReason[reason] || 0) + 1;
  R.log.push({ reason, ms: Math.round(ms * 100) / 100, routes: state.routes.size, windows: state.windows.size });
  if (R.log.length > 50) R.log.shift();
  if (reason === 'event') probe.__lastEventRedrawMs = ms;
}

/** While playing, the AGV list's words and the holds' highlight follow at most every 150 ms. */
let statusTick = 0;
/** The slider moved: markers, cursor, readout; statuses and holds, throttled while playing. */
function onTime() {
  showTime();
  placeAgvs();
  placeCursor();
  const now = performance.now();
  if (!state.playing || now - statusTick > 150) {
    statusTick = now;
    updateStatuses();
    markHoldsNow();
  }
}

subscribe((reason) => {
  switch (reason) {
    case 'time': onTime(); break;
    case 'view': applyView(); break;
    case 'pick': showPick(); showPicking(!!state.pick); break;
    case 'closing': showClosing(); break;
    case 'playing': if (!state.playing) updateStatuses(); break;
    case 'node': // a node selected: its ring, its panel, its row
      reindex();
      drawSelection();
      renderNodePanel();
      renderGantt();
      break;
    default: redraw(reason);
  }
});

// ---- start ---------------------------------------------------------------------------------
// What the layers below the views report, shown: outcomes and refusals as toasts, the key
// asked for with the dialog, the stream's state in the header and its events in the log.
onReport(toast);
setKeyPrompt(promptKey);
wireLive({
  status: setLive,
  logged: logEvent,
  mapGone: async () => { // show another one
    await loadMapList();
    loadMap(wantedMap() === state.mapId ? (state.maps[0] && state.maps[0].id) || null : wantedMap());
  },
});
initMap();
initGantt();
initTimebar();
initAgvList();
initNodePanel();
initRouteForm();
initClosureForm();
initClosureList();

$('#map-select').addEventListener('change', (e) => loadMap(/** @type {HTMLSelectElement} */ (e.target).value));
$('#map-select').addEventListener('focus', () => { loadMapList(); });
$('#key-button').addEventListener('click', async () => {
  forgetKey();
  const k = await askKey('Enter the API key to use for this tab (or cancel to forget it).');
  if (!k) showKeyButton(false);
  if (state.mapId) loadMap(state.mapId);
});
window.addEventListener('hashchange', () => {
  const want = wantedMap();
  if (want && want !== state.mapId) loadMap(want);
});
document.addEventListener('keydown', (e) => {
  if (e.key === 'Escape' && state.pick) { setPick(null); notify('pick'); return; }
  if (e.key === 'Escape' && state.closing) { setClosing(false); notify('closing'); return; }
  const tag = (e.target && /** @type {HTMLElement} */ (e.target).tagName) || '';
  if (e.key === ' ' && !/INPUT|SELECT|TEXTAREA|BUTTON/.test(tag)) { e.preventDefault(); play(!state.playing); }
});

async function start() {
  if (getKey()) showKeyButton(true);
  probe.__ready = false;
  if (await loadMapList()) await loadMap(wantedMap());
  probe.__ready = true;
}
start();
