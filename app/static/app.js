/* AGV route planner — web view.
 *
 * Plain JS + SVG, no build step, no external resources. Talks to the REST contract (v1):
 *   GET  v1/maps, v1/maps/{id}?include=geometry, v1/maps/{id}/routes, …/reservations
 *   POST v1/maps/{id}/routes, …/agvs/{agv}/progress, …/reservations
 *   DELETE v1/maps/{id}/routes/{agv}, …/agvs/{agv}, …/reservations/{rid}
 *   GET  v1/maps/{id}/events (Server-Sent Events, redraw on each)
 * URLs are relative to the page, so the app may live under a path prefix.
 *
 * Drawing: the map's static layer (cells, lanes, one-way arrows, nodes) is built once per
 * map as a handful of <path>s; node ids are drawn only for the nodes in view when they are
 * big enough to read. Routes, holds, idle AGVs and the Gantt chart are redrawn on every
 * change; the Gantt chart draws only the rows in view. The redraw time is exposed as
 * window.__lastRedrawMs (and per reason in window.__redraws) for the browser test.
 */
(() => {
  'use strict';

  // ---- small helpers -------------------------------------------------------------------
  const $ = (sel) => document.querySelector(sel);
  const SVGNS = 'http://www.w3.org/2000/svg';
  const KEY_STORE = 'agv-planner.api-key';
  const EVENT_TYPES = ['route.committed', 'route.released', 'progress', 'hold.added',
    'hold.removed', 'agv.idle', 'agv.removed', 'reset',
    'route.retimed', 'route.advanced', 'route.blocked', 'hold.active'];
  const HEADINGS = { E: 0, N: 90, W: 180, S: 270 };
  const esc = (v) => String(v).replace(/[&<>"']/g, (c) => (
    { '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
  const enc = encodeURIComponent;
  const r3 = (v) => Math.round(v * 1000) / 1000;
  const byNatural = (a, b) => String(a).localeCompare(String(b), undefined, { numeric: true });

  function fmtT(t, { open = 'no end', always = 'always' } = {}) {
    if (t === null || t === undefined) return open;
    if (t === -Infinity) return always;
    if (t === Infinity) return open;
    if (Math.abs(t) >= 1e8) { // Unix seconds (the server's clock): show the time of day
      const d = new Date(t * 1000);
      const p = (n, w = 2) => String(n).padStart(w, '0');
      return `${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}.${Math.floor(d.getMilliseconds() / 100)}`;
    }
    return `${t.toFixed(2)} s`;
  }
  const fmtStart = (t) => fmtT(t, { open: 'always' });

  const colourCache = new Map();
  function fnv(text) {
    let h = 2166136261;
    for (const ch of String(text)) { h ^= ch.codePointAt(0); h = Math.imul(h, 16777619) >>> 0; }
    return h;
  }
  /** A stable number per AGV: the trailing number of ids like "AGV7" (so AGV1, AGV2, …
   *  get far-apart hues by the golden angle), a hash otherwise. Same in every window. */
  function agvSlot(id) {
    const m = /^(.*?)(\d{1,9})$/.exec(String(id));
    return m ? Number(m[2]) : fnv(id);
  }
  function agvColour(id) {
    let c = colourCache.get(id);
    if (c) return c;
    const k = agvSlot(id);
    const m = /^(.*?)(\d{1,9})$/.exec(String(id));
    const shift = m && m[1] !== 'AGV' ? fnv(m[1]) % 360 : 0; // other prefixes, other hues
    const hue = (k * 137.508 + 250 + shift) % 360;
    const light = [58, 66, 50][k % 3];
    c = `oklch(${light}% 0.17 ${hue.toFixed(1)})`;
    colourCache.set(id, c);
    return c;
  }

  function headingDeg(h) {
    if (h === null || h === undefined || h === '') return null;
    if (typeof h === 'string' && h.toUpperCase() in HEADINGS) return HEADINGS[h.toUpperCase()];
    const n = Number(h);
    return Number.isFinite(n) ? n : null;
  }
  function turnDelta(from, to) { return ((to - from + 540) % 360) - 180; }

  // ---- the windows the page knows, indexed by node and by holder ---------------------------
  const startOf = (w) => (w.start === null || w.start === undefined ? -Infinity : w.start);
  class WindowStore {
    constructor() { this.clear(); }
    clear() {
      this.byId = new Map(); this.byNode = new Map(); this.byAgv = new Map();
      this.unsorted = new Set(); this.nodesChanged = true;
    }
    get size() { return this.byId.size; }
    get(id) { return this.byId.get(id); }
    values() { return this.byId.values(); }
    set(id, w) {
      if (this.byId.has(id)) this.delete(id);
      this.byId.set(id, w);
      const k = String(w.node);
      let list = this.byNode.get(k);
      if (!list) { list = []; this.byNode.set(k, list); this.nodesChanged = true; }
      list.push(w);
      this.unsorted.add(k);
      let mine = this.byAgv.get(w.agv_id);
      if (!mine) { mine = new Set(); this.byAgv.set(w.agv_id, mine); }
      mine.add(id);
    }
    delete(id) {
      const w = this.byId.get(id);
      if (!w) return;
      this.byId.delete(id);
      const k = String(w.node);
      const list = this.byNode.get(k);
      if (list) {
        const i = list.indexOf(w);
        if (i >= 0) list.splice(i, 1);
        if (!list.length) { this.byNode.delete(k); this.nodesChanged = true; }
      }
      const mine = this.byAgv.get(w.agv_id);
      if (mine) { mine.delete(id); if (!mine.size) this.byAgv.delete(w.agv_id); }
    }
    deleteAgv(agv) {
      const mine = this.byAgv.get(agv);
      if (mine) for (const id of [...mine]) this.delete(id);
    }
    ofAgv(agv) { return [...(this.byAgv.get(agv) || [])].map((id) => this.byId.get(id)); }
    /** The windows of a node, by start. */
    atNode(k) {
      const list = this.byNode.get(k);
      if (!list) return [];
      if (this.unsorted.has(k)) { list.sort((a, b) => startOf(a) - startOf(b)); this.unsorted.delete(k); }
      return list;
    }
  }

  // ---- state ---------------------------------------------------------------------------
  const S = {
    maps: [],
    mapId: null,
    map: null, // the map resource
    geo: null, // { ids, xs, ys, byKey, lanes, U, bbox, kind, geometryFrom }
    routes: new Map(), // agv_id → route
    windows: new WindowStore(), // reservation id → window
    idx: null, // derived on each redraw
    time: 0,
    t0: 0,
    t1: 10,
    playing: false,
    speed: 1,
    selNode: null, // node key (String(id))
    selAgv: null,
    progressOpen: null,
    delayOpen: null,
    preview: null, // a dry-run route
    pick: null, // 'start' | 'goal'
    es: null,
    lastEventId: null, // of this map's stream
    esRetry: 0,
    loadSeq: 0,
    view: null, // { x, y, w, h } viewBox in map units
  };
  window.__redraws = { count: 0, log: [], byReason: {} };
  window.__lastRedrawMs = null;
  window.__events = { count: 0, lastId: null, log: [] };

  // ---- HTTP (with the API key) -----------------------------------------------------------
  let keyPrompt = null;
  const getKey = () => sessionStorage.getItem(KEY_STORE) || '';

  function askKey(reason) {
    if (keyPrompt) return keyPrompt;
    const dlg = $('#key-dialog');
    $('#key-reason').textContent = reason;
    $('#key-input').value = '';
    keyPrompt = new Promise((resolve) => {
      const done = (key) => {
        dlg.removeEventListener('close', onClose);
        $('#key-form').removeEventListener('submit', onSubmit);
        $('#key-cancel').removeEventListener('click', onCancel);
        if (dlg.open) dlg.close();
        keyPrompt = null;
        if (key) { sessionStorage.setItem(KEY_STORE, key); $('#key-button').hidden = false; }
        resolve(key || null);
      };
      const onSubmit = (e) => { e.preventDefault(); done($('#key-input').value.trim()); };
      const onCancel = () => done(null);
      const onClose = () => done(null);
      $('#key-form').addEventListener('submit', onSubmit);
      $('#key-cancel').addEventListener('click', onCancel);
      dlg.addEventListener('close', onClose);
      dlg.showModal();
      $('#key-input').focus();
    });
    return keyPrompt;
  }

  async function readBody(res) {
    if (res.status === 204) return null;
    const text = await res.text();
    if (!text) return null;
    try { return JSON.parse(text); } catch { return { detail: text }; }
  }

  /** fetch with JSON in and out; a 401/403 asks for a key and tries again. */
  async function api(method, path, body) {
    for (let attempt = 0; attempt < 5; attempt++) {
      const headers = { Accept: 'application/json, application/problem+json' };
      if (body !== undefined) headers['Content-Type'] = 'application/json';
      const key = getKey();
      if (key) headers.Authorization = `Bearer ${key}`;
      let res;
      try {
        res = await fetch(path, {
          method, headers, body: body === undefined ? undefined : JSON.stringify(body),
          cache: 'no-store',
        });
      } catch (err) {
        return { ok: false, status: 0, problem: { title: 'Service unreachable',
          detail: `the request did not reach the service (${err.message || err})` } };
      }
      if (res.status === 401 || res.status === 403) {
        const pb = await readBody(res);
        const why = res.status === 401
          ? (key ? 'The service did not accept the stored key. ' : 'This service needs an API key for its /v1 endpoints. ')
          : `The key was refused (403${pb && pb.detail ? `: ${pb.detail}` : ''}). `;
        if (res.status === 403 || key) sessionStorage.removeItem(KEY_STORE);
        const next = await askKey(`${why}Enter a key to continue.`);
        if (!next) return { ok: false, status: res.status, problem: pb || { detail: 'an API key is needed' } };
        continue;
      }
      const data = await readBody(res);
      return res.ok ? { ok: true, status: res.status, data }
        : { ok: false, status: res.status, problem: data || { detail: res.statusText } };
    }
    return { ok: false, status: 401, problem: { detail: 'no accepted API key' } };
  }

  const mapPath = (suffix = '') => `v1/maps/${enc(S.mapId)}${suffix}`;

  function problemText(r) {
    const p = r.problem || {};
    const type = String(p.type || '');
    let title;
    if (type.endsWith('/no-route')) title = 'No conflict-free route';
    else if (type.endsWith('/planning-budget-exceeded')) title = 'Planning budget exceeded';
    else if (type.endsWith('/limit-reached')) title = 'Limit reached';
    else if (r.status === 0) title = p.title || 'Service unreachable';
    else title = `${r.status} ${p.title || 'Error'}`;
    const errors = Array.isArray(p.errors) ? p.errors.map((e) => {
      const loc = (Array.isArray(e.loc) ? e.loc : []).filter((x) => x !== 'body').join(' › ');
      return loc ? `${loc}: ${e.msg}` : String(e.msg);
    }) : [];
    let detail = p.detail;
    if (detail && typeof detail !== 'string') detail = JSON.stringify(detail);
    return { title, detail: detail || '', errors };
  }

  let toastTimer = null;
  function toast(msg, err = false) {
    const el = $('#toast');
    el.textContent = msg;
    el.className = `toast${err ? ' toast--err' : ''}`;
    el.hidden = false;
    clearTimeout(toastTimer);
    toastTimer = setTimeout(() => { el.hidden = true; }, err ? 6000 : 3000);
  }
  function toastProblem(what, r) {
    const p = problemText(r);
    toast(`${what}: ${p.title}${p.detail ? ` — ${p.detail}` : ''}`, true);
  }

  // ---- maps ----------------------------------------------------------------------------
  async function loadMapList() {
    const r = await api('GET', 'v1/maps');
    if (!r.ok) { showEmpty(`Could not list the maps: ${problemText(r).detail || problemText(r).title}`); return false; }
    S.maps = (r.data && r.data.items) || [];
    const sel = $('#map-select');
    const current = S.mapId;
    sel.innerHTML = S.maps.length ? S.maps.map((m) => {
      const size = m.kind === 'grid' && m.rows ? `grid ${m.cols} × ${m.rows}` : `graph, ${m.node_count} nodes`;
      return `<option value="${esc(m.id)}">${esc(m.id)} · ${esc(size)}</option>`;
    }).join('') : '<option value="">no maps</option>';
    if (current && S.maps.some((m) => m.id === current)) sel.value = current;
    return true;
  }

  function wantedMap() {
    const m = /(?:^|[#&])map=([^&]+)/.exec(location.hash);
    const want = m ? decodeURIComponent(m[1]) : null;
    if (want && S.maps.some((x) => x.id === want)) return want;
    if (S.maps.some((x) => x.id === 'paper-8x8')) return 'paper-8x8';
    return S.maps.length ? S.maps[0].id : null;
  }

  function showEmpty(msg) {
    const el = $('#map-empty');
    el.textContent = msg;
    el.hidden = !msg;
  }

  /** Node coordinates and lanes: from the map resource when it has them, else the grid rule. */
  function buildGeometry(m) {
    const ids = []; const xs = []; const ys = [];
    const lanes = new Map(); // "i|j" (i<j) → { a, b, fwd, back }
    let from = 'resource';
    const nodes = Array.isArray(m.nodes) ? m.nodes : null;
    const arcs = Array.isArray(m.arcs) ? m.arcs : null;
    const byKey = new Map();
    const addLane = (a, b) => {
      if (a === undefined || b === undefined || a === b) return;
      const k = a < b ? `${a}|${b}` : `${b}|${a}`;
      let l = lanes.get(k);
      if (!l) { l = { a: Math.min(a, b), b: Math.max(a, b), fwd: false, back: false }; lanes.set(k, l); }
      if (a < b) l.fwd = true; else l.back = true;
    };
    let blockedCells = [];
    if (nodes && nodes.length && typeof nodes[0] === 'object') {
      for (const n of nodes) {
        byKey.set(String(n.id), ids.length);
        ids.push(n.id); xs.push(Number(n.x)); ys.push(Number(n.y));
      }
    }
    const grid = m.kind === 'grid' && m.rows && m.cols;
    const L = Number(m.spacing || (m.grid && m.grid.spacing) || 1);
    const blocked = new Set((m.blocked_nodes || (m.grid && m.grid.blocked_nodes) || []).map(Number));
    if (!ids.length && grid) {
      from = 'grid rule';
      for (let n = 1; n <= m.rows * m.cols; n++) {
        if (blocked.has(n)) continue;
        const c = (n - 1) % m.cols; const r = Math.floor((n - 1) / m.cols);
        byKey.set(String(n), ids.length);
        ids.push(n); xs.push(c * L); ys.push((m.rows - 1 - r) * L);
      }
    }
    if (grid) {
      // Blocked cells: the ones given, else every grid number that is not a node.
      if (blocked.size) blockedCells = [...blocked];
      else if (ids.length < m.rows * m.cols) {
        for (let n = 1; n <= m.rows * m.cols; n++) if (!byKey.has(String(n))) blockedCells.push(n);
      }
    }
    if (arcs) {
      for (const a of arcs) {
        const s = byKey.get(String(a.from ?? a.source ?? a[0]));
        const t = byKey.get(String(a.to ?? a.target ?? a[1]));
        addLane(s, t);
        if (a.two_way !== false && a.two_way !== undefined) addLane(t, s);
      }
    } else if (grid) {
      if (from === 'resource') from = 'resource nodes, grid lanes';
      const removed = new Set((m.blocked_arcs || (m.grid && m.grid.blocked_arcs) || [])
        .map(([a, b]) => (a < b ? `${a}|${b}` : `${b}|${a}`)));
      const oneWay = new Map((m.one_way_arcs || (m.grid && m.grid.one_way_arcs) || [])
        .map(([a, b]) => [a < b ? `${a}|${b}` : `${b}|${a}`, [a, b]]));
      for (let n = 1; n <= m.rows * m.cols; n++) {
        const i = byKey.get(String(n));
        if (i === undefined) continue;
        const c = (n - 1) % m.cols; const r = Math.floor((n - 1) / m.cols);
        for (const nb of [c + 1 < m.cols ? n + 1 : null, r + 1 < m.rows ? n + m.cols : null]) {
          if (nb === null) continue;
          const j = byKey.get(String(nb));
          if (j === undefined || removed.has(`${n}|${nb}`)) continue;
          const ow = oneWay.get(`${n}|${nb}`);
          if (ow) addLane(byKey.get(String(ow[0])), byKey.get(String(ow[1])));
          else { addLane(i, j); addLane(j, i); }
        }
      }
    }
    if (!ids.length) return null;
    let minX = Infinity; let maxX = -Infinity; let minY = Infinity; let maxY = -Infinity;
    for (let i = 0; i < ids.length; i++) {
      minX = Math.min(minX, xs[i]); maxX = Math.max(maxX, xs[i]);
      minY = Math.min(minY, ys[i]); maxY = Math.max(maxY, ys[i]);
    }
    // The unit of drawing: the grid spacing, or the typical lane length of a graph.
    let U = grid ? L : 0;
    if (!U) {
      const lens = [];
      for (const l of lanes.values()) lens.push(Math.hypot(xs[l.a] - xs[l.b], ys[l.a] - ys[l.b]));
      lens.sort((p, q) => p - q);
      U = lens.length ? lens[Math.floor(lens.length / 2)] : Math.max(maxX - minX, maxY - minY, 1) / 10;
      if (!(U > 0)) U = 1;
    }
    if (grid) {
      minX = Math.min(minX, 0); minY = Math.min(minY, 0);
      maxX = Math.max(maxX, (m.cols - 1) * L); maxY = Math.max(maxY, (m.rows - 1) * L);
    }
    return { ids, xs, ys, byKey, lanes: [...lanes.values()], U, grid: !!grid, L,
      rows: m.rows, cols: m.cols, blockedCells, from,
      bbox: { x: minX - U * 0.7, y: -maxY - U * 1.0, w: maxX - minX + U * 1.4, h: maxY - minY + U * 1.7 } };
  }

  function cellXY(g, n) {
    const c = (n - 1) % g.cols; const r = Math.floor((n - 1) / g.cols);
    return [c * g.L, (g.rows - 1 - r) * g.L];
  }

  function drawStatic() {
    const g = S.geo;
    const U = g.U;
    const f = (v) => r3(v);
    const parts = [];
    if (g.grid) {
      parts.push(`<rect class="cells-free" x="${f(-U / 2)}" y="${f(-((g.rows - 1) * g.L) - U / 2)}" width="${f(g.cols * g.L)}" height="${f(g.rows * g.L)}"/>`);
      if (g.blockedCells.length) {
        const d = [];
        for (const n of g.blockedCells) {
          const [x, y] = cellXY(g, n);
          d.push(`M${f(x - U / 2)} ${f(-y - U / 2)}h${f(U)}v${f(U)}h${f(-U)}z`);
        }
        parts.push(`<path class="cells-blocked" d="${d.join('')}"/>`);
      }
    }
    const two = []; const one = []; const arrows = [];
    const r = U * 0.16;
    for (const l of g.lanes) {
      const x1 = g.xs[l.a]; const y1 = -g.ys[l.a]; const x2 = g.xs[l.b]; const y2 = -g.ys[l.b];
      const seg = `M${f(x1)} ${f(y1)}L${f(x2)} ${f(y2)}`;
      if (l.fwd && l.back) { two.push(seg); continue; }
      one.push(seg);
      // Arrow at the middle, pointing the way the lane may be driven.
      const [sx, sy, tx, ty] = l.fwd ? [x1, y1, x2, y2] : [x2, y2, x1, y1];
      const len = Math.hypot(tx - sx, ty - sy) || 1;
      const ux = (tx - sx) / len; const uy = (ty - sy) / len;
      const mx = (sx + tx) / 2; const my = (sy + ty) / 2;
      const a = U * 0.17;
      arrows.push(`M${f(mx + ux * a)} ${f(my + uy * a)}L${f(mx - ux * a - uy * a * 0.8)} ${f(my - uy * a + ux * a * 0.8)}L${f(mx - ux * a + uy * a * 0.8)} ${f(my - uy * a - ux * a * 0.8)}z`);
    }
    if (two.length) parts.push(`<path class="lanes" stroke-width="${f(U * 0.07)}" d="${two.join('')}"/>`);
    if (one.length) parts.push(`<path class="lanes-oneway" stroke-width="${f(U * 0.06)}" d="${one.join('')}"/>`);
    if (arrows.length) parts.push(`<path class="arrows" d="${arrows.join('')}"/>`);
    const dots = [];
    for (let i = 0; i < g.ids.length; i++) {
      const x = g.xs[i]; const y = -g.ys[i];
      dots.push(`M${f(x - r)} ${f(y)}a${f(r)} ${f(r)} 0 1 0 ${f(2 * r)} 0a${f(r)} ${f(r)} 0 1 0 ${f(-2 * r)} 0`);
    }
    parts.push(`<path class="nodes" stroke-width="${f(U * 0.035)}" d="${dots.join('')}"/>`);
    $('#layer-static').innerHTML = parts.join('');
    const hatch = $('#hatch');
    const hw = r3(U * 0.16);
    hatch.setAttribute('width', hw); hatch.setAttribute('height', hw);
    hatch.querySelector('rect').setAttribute('width', hw);
    hatch.querySelector('rect').setAttribute('height', hw);
    const ln = hatch.querySelector('line');
    ln.setAttribute('y2', hw); ln.setAttribute('stroke-width', r3(U * 0.07));
  }

  async function loadMap(id) {
    const seq = ++S.loadSeq;
    closeEvents();
    S.mapId = id;
    S.routes = new Map(); S.windows.clear(); S.selNode = null; S.selAgv = null;
    S.preview = null; S.progressOpen = null; S.delayOpen = null; S.lastEventId = null;
    if (!id) { showEmpty('The service holds no maps yet: POST /v1/maps adds one.'); return; }
    history.replaceState(null, '', `#map=${enc(id)}`);
    $('#map-select').value = id;
    const r = await api('GET', mapPath('?include=geometry'));
    if (seq !== S.loadSeq) return;
    if (!r.ok) { showEmpty(`Could not load map ${id}: ${problemText(r).detail || problemText(r).title}`); return; }
    S.map = r.data;
    S.geo = buildGeometry(S.map);
    if (!S.geo) {
      showEmpty(`Map ${id} is a graph and its resource has no node coordinates (GET /v1/maps/{id}?include=geometry): it cannot be drawn.`);
      $('#layer-static').innerHTML = '';
    } else {
      showEmpty('');
      drawStatic();
    }
    renderMeta();
    const isGrid = S.map.kind === 'grid';
    $('#f-heading-grid').hidden = !isGrid;
    $('#f-heading-deg').hidden = isGrid;
    fitView();
    openEvents(); // first, so no change falls between the snapshot and the stream
    await loadState(seq);
  }

  function renderMeta() {
    const m = S.map; const v = m.vehicle || {};
    const size = m.kind === 'grid' ? `grid ${m.cols} × ${m.rows}` : 'graph';
    const veh = [`v ${v.speed} m/s`, v.acceleration != null ? `a ${v.acceleration}` : 'a ∞',
      v.deceleration != null ? `d ${v.deceleration}` : 'd ∞', `rot ${v.rotation_time} s/90°`,
      `clearance ${v.clearance} s`].join(' · ');
    $('#map-meta').innerHTML = `<b>${esc(size)}</b> · ${esc(m.node_count)} nodes · ${esc(m.arc_count)} arcs · <span title="vehicle profile">${esc(veh)}</span>`;
  }

  async function loadState(seq = S.loadSeq) {
    const [routes, res] = await Promise.all([api('GET', mapPath('/routes')), api('GET', mapPath('/reservations'))]);
    if (seq !== S.loadSeq) return;
    if (!routes.ok || !res.ok) {
      toastProblem('Could not load the map state', routes.ok ? res : routes);
      return;
    }
    S.routes = new Map(((routes.data && routes.data.items) || []).map((rt) => [rt.agv_id, rt]));
    S.windows.clear();
    for (const w of (res.data && res.data.items) || []) S.windows.set(w.id, w);
    redraw('load');
  }

  // ---- view (pan and zoom of the map) ------------------------------------------------------
  const svg = $('#map');
  function fitView() {
    if (!S.geo) return;
    S.view = { ...S.geo.bbox };
    applyView();
  }
  let markerK = 1;
  /** Sizes in screen pixels: route strokes, and a floor for the markers when zoomed out. */
  function updateScale() {
    if (!S.geo) return;
    const px = pxPerUnit() * S.geo.U; // pixels per lane
    const layer = $('#layer-routes');
    layer.style.setProperty('--rw', `${Math.min(7, Math.max(1.6, px * 0.1)).toFixed(2)}px`);
    layer.style.setProperty('--rws', `${Math.min(10, Math.max(3.2, px * 0.16)).toFixed(2)}px`);
    const endK = Math.min(16, Math.max(7, px * 0.28)) / (px * 0.28);
    layer.style.setProperty('--k', endK.toFixed(3));
    $('#layer-holds').style.setProperty('--k', (Math.min(40, Math.max(8, px * 0.72)) / (px * 0.72)).toFixed(3));
    // Idle AGVs' names: at most 12.5 px (moving ones scale with their marker)
    $('#layer-holds').style.setProperty('--fs', `${r3(Math.min(S.geo.U * 0.26, 12.5 / pxPerUnit()))}px`);
    const k = Math.min(30, Math.max(10, px * 0.54)) / (px * 0.54);
    $('#layer-agvs').classList.toggle('tiny', px < 18);
    $('#layer-holds').classList.toggle('tiny', px < 18);
    if (Math.abs(k - markerK) > 1e-3) { markerK = k; placeAgvs(); }
    $('#layer-holds').style.setProperty('--idle-k', (Math.min(34, Math.max(8, px * 0.68)) / (px * 0.68)).toFixed(3));
  }
  function applyView() {
    const v = S.view;
    const vb = `${r3(v.x)} ${r3(v.y)} ${r3(v.w)} ${r3(v.h)}`;
    svg.setAttribute('viewBox', vb);
    $('#map-static').setAttribute('viewBox', vb);
    updateScale();
    scheduleLabels();
  }
  const mapSize = { w: 0, h: 0 };
  new ResizeObserver(() => {
    const b = svg.getBoundingClientRect();
    mapSize.w = b.width; mapSize.h = b.height;
    updateScale();
    scheduleLabels();
  }).observe(svg);
  function pxPerUnit() {
    const v = S.view;
    if (!v || !mapSize.w) return 1;
    return Math.min(mapSize.w / v.w, mapSize.h / v.h);
  }
  function toMap(clientX, clientY) {
    const m = svg.getScreenCTM();
    if (!m) return null;
    const p = new DOMPoint(clientX, clientY).matrixTransform(m.inverse());
    return { x: p.x, y: p.y };
  }
  function zoomAt(factor, cx, cy) {
    if (!S.view) return;
    const v = S.view;
    const p = cx === undefined ? { x: v.x + v.w / 2, y: v.y + v.h / 2 } : toMap(cx, cy);
    const bb = S.geo.bbox;
    const maxW = Math.max(bb.w, bb.h) * 3; const minW = S.geo.U * 3;
    const w = Math.min(maxW, Math.max(minW, v.w / factor));
    const k = w / v.w;
    S.view = { x: p.x - (p.x - v.x) * k, y: p.y - (p.y - v.y) * k, w, h: v.h * k };
    applyView();
  }
  svg.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX, e.clientY);
  }, { passive: false });
  let drag = null;
  svg.addEventListener('pointerdown', (e) => {
    if (e.button !== 0) return;
    drag = { x: e.clientX, y: e.clientY, view: { ...S.view }, moved: false, id: e.pointerId };
  });
  svg.addEventListener('pointermove', (e) => {
    if (!drag || !S.view) return;
    const dx = e.clientX - drag.x; const dy = e.clientY - drag.y;
    if (!drag.moved && Math.hypot(dx, dy) < 4) return;
    if (!drag.moved) { drag.moved = true; svg.setPointerCapture(drag.id); svg.classList.add('dragging'); }
    const k = 1 / pxPerUnit();
    S.view = { ...drag.view, x: drag.view.x - dx * k, y: drag.view.y - dy * k };
    applyView();
  });
  svg.addEventListener('pointerup', (e) => {
    if (!drag) return;
    const wasDrag = drag.moved;
    drag = null;
    svg.classList.remove('dragging');
    if (!wasDrag) onMapClick(e);
  });
  svg.addEventListener('pointercancel', () => { drag = null; svg.classList.remove('dragging'); });
  $('#zoom-in').addEventListener('click', () => zoomAt(1.5));
  $('#zoom-out').addEventListener('click', () => zoomAt(1 / 1.5));
  $('#zoom-fit').addEventListener('click', fitView);
  $('#show-labels').addEventListener('change', scheduleLabels);
  $('#show-routes').addEventListener('change', () => redraw('toggle'));

  function nearestNode(mx, my) {
    const g = S.geo;
    if (!g) return null;
    let best = -1; let bestD = Infinity;
    if (g.grid) {
      const c = Math.round(mx / g.L); const row = g.rows - 1 - Math.round(-my / g.L);
      const k = g.byKey.get(String(row * g.cols + c + 1));
      if (c >= 0 && c < g.cols && row >= 0 && row < g.rows && k !== undefined) best = k;
      if (best >= 0) bestD = Math.hypot(g.xs[best] - mx, -g.ys[best] - my);
    } else {
      for (let i = 0; i < g.ids.length; i++) {
        const d = Math.hypot(g.xs[i] - mx, -g.ys[i] - my);
        if (d < bestD) { bestD = d; best = i; }
      }
    }
    return best >= 0 && bestD <= g.U * 0.6 ? best : null;
  }

  function onMapClick(e) {
    const p = toMap(e.clientX, e.clientY);
    if (!p) return;
    const i = nearestNode(p.x, p.y);
    if (S.pick) {
      if (i === null) return;
      const input = S.pick === 'start' ? $('#f-start') : $('#f-goal');
      input.value = String(S.geo.ids[i]);
      input.removeAttribute('aria-invalid');
      setPick(null);
      return;
    }
    selectNode(i === null ? null : String(S.geo.ids[i]), { scroll: true });
  }

  // Node ids: only those in view, and only when they are big enough to read.
  let labelsQueued = false;
  function scheduleLabels() {
    if (labelsQueued) return;
    labelsQueued = true;
    requestAnimationFrame(() => { labelsQueued = false; drawLabels(); });
  }
  function drawLabels() {
    const layer = $('#layer-labels');
    const g = S.geo;
    if (!g || !S.view || !$('#show-labels').checked) { layer.innerHTML = ''; return; }
    const px = pxPerUnit() * g.U;
    if (px < 16) { layer.innerHTML = ''; return; }
    const v = S.view; const pad = g.U;
    const out = [];
    const ppu = pxPerUnit();
    const fs = r3(Math.min(g.U * (px > 40 ? 0.2 : 0.24), 13 / ppu)); // at most 13 px
    const dy = r3(px > 40 ? -Math.min(g.U * 0.3, 17 / ppu) : 0);
    for (let i = 0; i < g.ids.length && out.length < 4000; i++) {
      const x = g.xs[i]; const y = -g.ys[i];
      if (x < v.x - pad || x > v.x + v.w + pad || y < v.y - pad || y > v.y + v.h + pad) continue;
      out.push(`<text class="node-label" x="${r3(x)}" y="${r3(y + dy)}">${esc(g.ids[i])}</text>`);
    }
    layer.setAttribute('font-size', fs);
    layer.innerHTML = out.join('');
  }

  // ---- derived indexes ------------------------------------------------------------------------
  let rowsCache = { rows: [], sel: undefined };
  function buildIndex() {
    const store = S.windows;
    const idle = new Map(); const holds = []; const holdsBy = new Map();
    let t0 = Infinity; let t1 = -Infinity;
    for (const w of store.values()) {
      const a = w.start; const b = w.end;
      if (a !== null && a !== undefined && a > -Infinity) { if (a < t0) t0 = a; if (a > t1) t1 = a; }
      if (b !== null && b !== undefined && b < Infinity) { if (b < t0) t0 = b; if (b > t1) t1 = b; }
      if (w.kind === 'idle') idle.set(w.agv_id, w);
      else if (w.kind === 'hold') { holds.push(w); holdsBy.set(w.agv_id, (holdsBy.get(w.agv_id) || 0) + 1); }
    }
    const see = (t) => { if (t !== null && t !== undefined && Number.isFinite(t)) { if (t < t0) t0 = t; if (t > t1) t1 = t; } };
    for (const rt of S.routes.values()) { see(rt.start_time); see(rt.arrival_time); }
    if (S.preview) { see(S.preview.start_time); see(S.preview.arrival_time); }
    if (t0 === Infinity) { t0 = 0; t1 = 10; }
    if (t1 - t0 < 1) t1 = t0 + 1;
    const span = t1 - t0;
    S.t0 = t0 - span * 0.02;
    S.t1 = t1 + span * 0.06;
    // Gantt rows: the nodes that have windows (and the selected one), in map order.
    if (store.nodesChanged || rowsCache.sel !== S.selNode) {
      const g = S.geo;
      const order = (k) => { const i = g ? g.byKey.get(k) : undefined; return i === undefined ? Infinity : i; };
      const rows = [...store.byNode.keys()];
      if (S.selNode !== null && !store.byNode.has(S.selNode)) rows.push(S.selNode);
      rows.sort((a, b) => order(a) - order(b) || byNatural(a, b));
      rowsCache = { rows, sel: S.selNode };
      store.nodesChanged = false;
    }
    const agvs = [...new Set([...S.routes.keys(), ...idle.keys()])].sort(byNatural);
    S.idx = { idle, holds, holdsBy, rows: rowsCache.rows, agvs };
  }

  // ---- redraw ------------------------------------------------------------------------------
  function redraw(reason) {
    const t0 = performance.now();
    const phases = {};
    let tp = t0;
    const phase = (name) => { const now = performance.now(); phases[name] = Math.round((now - tp) * 100) / 100; tp = now; };
    buildIndex(); phase('index');
    updateSlider();
    drawHolds(); phase('holds');
    drawRoutes(); phase('routes');
    drawAgvs(); phase('agvs');
    renderAgvList(); phase('list');
    renderNodePanel(); phase('node');
    renderGantt(); phase('gantt');
    // Flush style and layout inside the measurement, so the number includes it.
    void document.body.offsetHeight; phase('layout');
    const ms = performance.now() - t0;
    window.__redraws.phases = phases;
    window.__lastRedrawMs = ms;
    const R = window.__redraws;
    R.count += 1;
    R.byReason[reason] = (R.byReason[reason] || 0) + 1;
    R.log.push({ reason, ms: Math.round(ms * 100) / 100, routes: S.routes.size, windows: S.windows.size });
    if (R.log.length > 50) R.log.shift();
    if (reason === 'event') window.__lastEventRedrawMs = ms;
  }

  function nodeXY(key) {
    const g = S.geo;
    const i = g ? g.byKey.get(String(key)) : undefined;
    return i === undefined ? null : [g.xs[i], -g.ys[i]];
  }

  function drawHolds() {
    const g = S.geo; const layer = $('#layer-holds');
    if (!g) { layer.innerHTML = ''; return; }
    const U = g.U; const out = [];
    for (const w of S.idx.holds) {
      const p = nodeXY(w.node);
      if (!p) continue;
      const s = U * 0.36;
      const now = isNow(w, S.time) ? ' now' : '';
      const pend = w.state === 'pending' ? ' pending' : '';
      const waits = pend && (w.waiting_for || []).length ? `; pending, waits for ${(w.waiting_for || []).map(waitText).join(', ')}` : '';
      out.push(`<rect class="hold-mark${now}${pend}" data-hold="${esc(w.id)}" x="${r3(p[0] - s)}" y="${r3(p[1] - s)}" width="${r3(2 * s)}" height="${r3(2 * s)}" rx="${r3(U * 0.06)}" stroke-width="${r3(U * 0.05)}"><title>hold by ${esc(w.agv_id)} at node ${esc(w.node)}: ${esc(fmtStart(w.start))} – ${esc(fmtT(w.end))}${esc(waits)}</title></rect>`);
    }
    for (const w of S.idx.idle.values()) {
      const p = nodeXY(w.node);
      if (!p) continue;
      const s = U * 0.34; const col = agvColour(w.agv_id);
      out.push(`<g class="idle" data-agv="${esc(w.agv_id)}"><rect class="idle-mark" x="${r3(p[0] - s)}" y="${r3(p[1] - s)}" width="${r3(2 * s)}" height="${r3(2 * s)}" rx="${r3(U * 0.08)}" stroke="${col}" stroke-width="${r3(U * 0.07)}"/>`
        + `<text class="idle-text" x="${r3(p[0])}" y="${r3(p[1])}" font-size="${r3(U * 0.2)}" fill="${col}">idle</text>`
        + `<text class="agv-label" x="${r3(p[0])}" y="${r3(p[1] - U * 0.5)}" font-size="${r3(U * 0.26)}" stroke-width="${r3(U * 0.06)}">${esc(w.agv_id)}</text>`
        + `<title>${esc(w.agv_id)} idle at node ${esc(w.node)} since ${esc(fmtStart(w.start))}</title></g>`);
    }
    layer.innerHTML = out.join('');
  }

  /** The route as a polyline, shifted sideways by `off` (map units) so that routes sharing a
   *  lane stay apart; corners are mitred. */
  function routePathD(rt, off = 0, from = 0, to = Infinity) {
    const pts = [];
    for (const s of (rt.steps || []).slice(from, to === Infinity ? undefined : to + 1)) {
      const p = nodeXY(s.node);
      if (p && !(pts.length && pts[pts.length - 1][0] === p[0] && pts[pts.length - 1][1] === p[1])) pts.push(p);
    }
    if (!pts.length) return '';
    const out = [];
    const normal = (a, b) => {
      const dx = b[0] - a[0]; const dy = b[1] - a[1]; const l = Math.hypot(dx, dy) || 1;
      return [-dy / l, dx / l];
    };
    for (let i = 0; i < pts.length; i++) {
      let x = pts[i][0]; let y = pts[i][1];
      if (off && pts.length > 1) {
        const n1 = i > 0 ? normal(pts[i - 1], pts[i]) : null;
        const n2 = i < pts.length - 1 ? normal(pts[i], pts[i + 1]) : null;
        let nx; let ny; let k = 1;
        if (n1 && n2) {
          nx = n1[0] + n2[0]; ny = n1[1] + n2[1];
          const l = Math.hypot(nx, ny);
          if (l < 1e-6) { nx = n1[0]; ny = n1[1]; } else {
            nx /= l; ny /= l; k = 1 / Math.max(0.35, nx * n1[0] + ny * n1[1]);
          }
        } else [nx, ny] = n1 || n2;
        x += nx * off * k; y += ny * off * k;
      }
      out.push(`${r3(x)} ${r3(y)}`);
    }
    return `M${out.join('L')}`;
  }

  // Routes and AGV markers are keyed by AGV: a redraw rebuilds only the ones that changed.
  const routeEls = new Map(); // agv → { route, sel, el }
  let routesShown = true;
  function routeMarkup(rt, sel) {
    const U = S.geo.U;
    const col = agvColour(rt.agv_id);
    const off = ((agvSlot(rt.agv_id) % 5) - 2) * U * 0.075;
    const steps = rt.steps || [];
    const a = steps.length ? nodeXY(steps[0].node) : null;
    const b = steps.length ? nodeXY(steps[steps.length - 1].node) : null;
    const q = U * 0.2;
    // Execution: the released part solid, the rest (beyond released_until) dashed.
    const last = steps.length - 1;
    const ru = typeof rt.released_until === 'number' ? Math.min(rt.released_until, last) : last;
    const lines = ru < last
      ? `<path class="route-line" d="${routePathD(rt, off, 0, ru)}" stroke="${col}" vector-effect="non-scaling-stroke"/>`
        + `<path class="route-line route-horizon" d="${routePathD(rt, off, ru)}" stroke="${col}" vector-effect="non-scaling-stroke"><title>${esc(rt.agv_id)}: not released beyond step ${ru} (node ${esc(steps[ru].node)})</title></path>`
      : `<path class="route-line" d="${routePathD(rt, off)}" stroke="${col}" vector-effect="non-scaling-stroke"/>`;
    return lines + executionMarks(rt, ru)
      + (a ? `<circle class="route-end" cx="${r3(a[0])}" cy="${r3(a[1])}" r="${r3(U * 0.14)}" fill="${col}" stroke-width="${r3(U * 0.04)}"/>` : '')
      + (b ? `<path class="route-end" d="M${r3(b[0])} ${r3(b[1] - q)}L${r3(b[0] + q)} ${r3(b[1])}L${r3(b[0])} ${r3(b[1] + q)}L${r3(b[0] - q)} ${r3(b[1])}z" fill="${col}" stroke-width="${r3(U * 0.04)}"/>` : '')
      + `<title>${esc(rt.agv_id)}: ${esc(steps.length ? steps[0].node : '')} → ${esc(steps.length ? steps[steps.length - 1].node : '')}, ${esc(fmtT(rt.start_time))} – ${esc(fmtT(rt.arrival_time))}</title>`;
  }

  /** Who the route waits for (a dotted line from where it must stop to the awaited node)
   *  and where it is blocked (a red ring). */
  function executionMarks(rt, ru) {
    const U = S.geo.U; const steps = rt.steps || []; const out = [];
    const here = steps[ru] ? nodeXY(steps[ru].node) : null;
    if (rt.blocked && steps[rt.blocked.step]) {
      const p = nodeXY(steps[rt.blocked.step].node);
      if (p) out.push(`<circle class="route-blocked" cx="${r3(p[0])}" cy="${r3(p[1])}" r="${r3(U * 0.3)}" stroke-width="${r3(U * 0.07)}"><title>${esc(rt.agv_id)} blocked at step ${rt.blocked.step}${rt.blocked.by ? ` by ${esc(waitText(rt.blocked.by))}` : ''}</title></circle>`);
    }
    for (const w of rt.waiting_for || []) {
      const p = w.node !== undefined ? nodeXY(w.node) : (w.lane ? nodeXY(w.lane[0]) : null);
      if (!p || !here) continue;
      out.push(`<path class="route-wait" d="M${r3(here[0])} ${r3(here[1])}L${r3(p[0])} ${r3(p[1])}" stroke-width="${r3(U * 0.05)}" stroke-dasharray="${r3(U * 0.08)} ${r3(U * 0.08)}"><title>${esc(rt.agv_id)} waits for ${esc(waitText(w))}</title></path>`);
    }
    return out.join('');
  }

  function waitText(w) {
    const who = w.agv_id !== undefined ? w.agv_id : (w.hold_id !== undefined ? `hold ${w.hold_id}` : (w.closure_id !== undefined ? `closure ${w.closure_id}` : '?'));
    const where = w.node !== undefined ? `node ${w.node}` : (w.lane ? `lane ${w.lane[0]}–${w.lane[1]}` : '');
    return `${who}${where ? ` at ${where}` : ''}`;
  }

  function syncKeyed(layer, cache, wanted, build, update) {
    for (const [agv, c] of cache) {
      if (!wanted.has(agv)) { c.el.remove(); cache.delete(agv); }
    }
    for (const [agv, item] of wanted) {
      const c = cache.get(agv);
      if (c && c.item === item) { if (update) update(c); continue; }
      const el = document.createElementNS(SVGNS, 'g');
      const fresh = { item, el };
      build(fresh);
      if (c) c.el.replaceWith(el); else layer.appendChild(el);
      cache.set(agv, fresh);
    }
  }

  function drawRoutes() {
    const g = S.geo; const layer = $('#layer-routes');
    const show = !!g && $('#show-routes').checked;
    if (!show || !routesShown) { layer.textContent = ''; routeEls.clear(); }
    routesShown = show;
    if (show) {
      const sel = S.selAgv;
      layer.setAttribute('class', sel ? 'has-sel' : '');
      syncKeyed(layer, routeEls, S.routes, (c) => {
        c.sel = sel === c.item.agv_id;
        c.el.setAttribute('class', `route${c.sel ? ' sel' : ''}`);
        c.el.dataset.agv = c.item.agv_id;
        c.el.innerHTML = routeMarkup(c.item, c.sel);
      }, (c) => {
        const on = sel === c.item.agv_id;
        if (on === c.sel) return;
        c.sel = on;
        c.el.setAttribute('class', `route${on ? ' sel' : ''}`);
      });
    }
    drawSelection();
  }

  function drawSelection() {
    const g = S.geo; const layer = $('#layer-select');
    if (!g) { layer.innerHTML = ''; return; }
    const out = [];
    if (S.preview) {
      const d = routePathD(S.preview);
      if (d) out.push(`<path d="${d}" fill="none" stroke="#1d2533" stroke-width="${r3(g.U * 0.08)}" stroke-dasharray="${r3(g.U * 0.2)} ${r3(g.U * 0.14)}" stroke-linecap="round"><title>dry run for ${esc(S.preview.agv_id)} (not committed)</title></path>`);
    }
    if (S.selNode !== null) {
      const p = nodeXY(S.selNode);
      if (p) out.push(`<circle class="sel-ring" cx="${r3(p[0])}" cy="${r3(p[1])}" r="${r3(g.U * 0.42)}" stroke-width="${r3(g.U * 0.07)}"/>`);
    }
    layer.innerHTML = out.join('');
  }

  // AGV markers: rebuilt when their route changes, moved on every tick of the slider.
  const agvEls = new Map(); // agv → { item: route, el, rot, cls }
  function drawAgvs() {
    const g = S.geo; const layer = $('#layer-agvs');
    if (!g) { layer.textContent = ''; agvEls.clear(); return; }
    const U = g.U;
    const changed = [];
    syncKeyed(layer, agvEls, S.routes, (c) => {
      const col = agvColour(c.item.agv_id);
      c.el.dataset.agv = c.item.agv_id;
      c.el.innerHTML = `<circle class="agv-ring" r="${r3(U * 0.4)}" stroke-width="${r3(U * 0.06)}" stroke-dasharray="${r3(U * 0.12)} ${r3(U * 0.08)}"/>`
        + `<g class="agv-rot"><rect class="agv-body" x="${r3(-U * 0.27)}" y="${r3(-U * 0.2)}" width="${r3(U * 0.54)}" height="${r3(U * 0.4)}" rx="${r3(U * 0.07)}" fill="${col}" stroke-width="${r3(U * 0.035)}"/>`
        + `<path class="agv-nose" d="M${r3(U * 0.08)} ${r3(-U * 0.12)}L${r3(U * 0.25)} 0L${r3(U * 0.08)} ${r3(U * 0.12)}z"/></g>`
        + `<text class="agv-label" y="${r3(-U * 0.45)}" font-size="${r3(U * 0.26)}" stroke-width="${r3(U * 0.06)}">${esc(c.item.agv_id)}</text>`;
      c.rot = c.el.lastChild.previousSibling;
      c.cls = '';
      changed.push(c);
    });
    placeAgvs(S.selAgv !== lastPlacedSel ? null : changed);
  }

  /** The heading a route starts with: the resource's `start_heading` when it has one, else
   *  what this page asked for when it requested the route. */
  const askedHeadings = new Map(); // "agv|start_time" → heading
  function startHeadingOf(rt) {
    if (rt.start_heading !== undefined && rt.start_heading !== null) return headingDeg(rt.start_heading);
    const h = askedHeadings.get(`${rt.agv_id}|${rt.start_time}`);
    return h === undefined ? null : headingDeg(h);
  }

  /** Where a vehicle is at time t: node or lane position, heading, and what it is doing. */
  function fracAlong(tau, L, stoppedStart, stoppedEnd) {
    const v = Number(S.map.vehicle && S.map.vehicle.speed) || 1;
    const a = stoppedStart ? Number(S.map.vehicle && S.map.vehicle.acceleration) || 0 : 0;
    const d = stoppedEnd ? Number(S.map.vehicle && S.map.vehicle.deceleration) || 0 : 0;
    if (!(L > 0) || (!a && !d)) return tau;
    let ta = a ? v / a : 0; let td = d ? v / d : 0;
    let vp = v; let tc;
    const La = vp * ta / 2; const Ld = vp * td / 2;
    if (La + Ld <= L) tc = (L - La - Ld) / v;
    else { // too short to reach v: triangular (or one-sided) profile
      if (a && d) vp = Math.sqrt(2 * L * a * d / (a + d));
      else if (a) vp = Math.sqrt(2 * a * L); else vp = Math.sqrt(2 * d * L);
      ta = a ? vp / a : 0; td = d ? vp / d : 0; tc = 0;
    }
    const T = ta + tc + td;
    const t = tau * T;
    let s;
    if (t < ta) s = 0.5 * (vp / ta) * t * t;
    else if (t < ta + tc) s = vp * ta / 2 + vp * (t - ta);
    else { const u = T - t; s = td ? L - 0.5 * (vp / td) * u * u : vp * ta / 2 + vp * (t - ta); }
    return Math.min(1, Math.max(0, s / L));
  }

  function agvAt(rt, t) {
    const st = rt.steps || [];
    const n = st.length;
    if (!n) return null;
    const p0 = nodeXY(st[0].node);
    if (!p0) return null;
    const asked = startHeadingOf(rt);
    const h0 = headingDeg(st[0].heading_out) ?? asked ?? 0;
    if (t < st[0].atime) return { x: p0[0], y: p0[1], h: asked ?? h0, state: 'pending', node: st[0].node };
    let lo = 0; let hi = n - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (st[mid].atime <= t) lo = mid; else hi = mid - 1; }
    const s = st[lo];
    const p = nodeXY(s.node) || p0;
    if (lo === n - 1 || s.dtime === null || s.dtime === undefined || t <= s.dtime) {
      const hin = headingDeg(s.heading_in) ?? (lo === 0 ? asked : null);
      const hout = headingDeg(s.heading_out);
      if (lo === n - 1) return { x: p[0], y: p[1], h: hin ?? h0, state: 'parked', node: s.node };
      const dwell = (s.dtime ?? s.atime) - s.atime;
      let h = hout ?? hin ?? h0;
      let state = s.tNode && dwell > 1e-6 ? 'waiting' : 'moving';
      if (hin !== null && hout !== null) {
        const delta = turnDelta(hin, hout);
        const rot = Math.min(dwell, (Number(S.map.vehicle && S.map.vehicle.rotation_time) || 0) * Math.abs(delta) / 90);
        if (Math.abs(delta) >= 1 && rot > 1e-6) {
          const k = Math.min(1, (t - s.atime) / rot);
          h = hin + delta * k;
          if (k < 1) state = 'rotating';
        }
      }
      return { x: p[0], y: p[1], h, state, node: s.node };
    }
    const nx = st[lo + 1];
    const q = nodeXY(nx.node) || p;
    const T = nx.atime - s.dtime;
    const L = Math.hypot(q[0] - p[0], q[1] - p[1]);
    const k = T > 0 ? fracAlong((t - s.dtime) / T, L, !!s.tNode, !!nx.tNode) : 1;
    const h = Math.atan2(-(q[1] - p[1]), q[0] - p[0]) * 180 / Math.PI;
    return { x: p[0] + (q[0] - p[0]) * k, y: p[1] + (q[1] - p[1]) * k, h, state: 'moving', from: s.node, to: nx.node };
  }

  let lastPlacedSel = null;
  /** Move the markers to S.time (all of them, or just `only`). */
  function placeAgvs(only = null) {
    lastPlacedSel = S.selAgv;
    for (const a of only || agvEls.values()) {
      const at = agvAt(a.item, S.time);
      if (!at) { a.el.setAttribute('display', 'none'); continue; }
      a.el.setAttribute('transform', `translate(${r3(at.x)} ${r3(at.y)})${markerK !== 1 ? ` scale(${r3(markerK)})` : ''}`);
      a.rot.setAttribute('transform', `rotate(${r3(-at.h)})`);
      const cls = `agv agv--${at.state}${S.selAgv && S.selAgv !== a.item.agv_id ? ' dim' : ''}`;
      if (cls !== a.cls) { a.el.setAttribute('class', cls); a.cls = cls; }
    }
  }

  function statusText(rt, t) {
    const at = agvAt(rt, t);
    if (!at) return '';
    switch (at.state) {
      case 'pending': return `starts at ${fmtT(rt.start_time)} from node ${rt.steps[0].node}`;
      case 'parked': return `parked at node ${at.node} since ${fmtT(rt.arrival_time)}`;
      case 'waiting': return `waiting at node ${at.node}`;
      case 'rotating': return `rotating at node ${at.node}`;
      default:
        if (at.from !== undefined) return `moving ${at.from} → ${at.to}`;
        return String(at.node) === String(rt.steps[0].node) ? `leaving node ${at.node}` : `passing node ${at.node}`;
    }
  }

  function isNow(w, t) {
    const s = w.start === null || w.start === undefined ? -Infinity : w.start;
    const e = w.end === null || w.end === undefined ? Infinity : w.end;
    return s <= t && t <= e;
  }

  // ---- AGV list ----------------------------------------------------------------------------
  // Keyed rows: a redraw replaces only the rows whose content changed.
  const rowCache = new Map(); // agv → { html, el }
  let datalistKey = '';
  function agvRowHtml(id) {
    const { idle, holdsBy } = S.idx;
    const rt = S.routes.get(id); const iw = idle.get(id);
    const holds = holdsBy.get(id);
    let tags = (iw ? '<span class="tag tag--idle">idle</span>' : '') + (holds ? `<span class="tag tag--hold">${holds} hold${holds > 1 ? 's' : ''}</span>` : '');
    if (rt && rt.blocked) tags += `<span class="tag tag--blocked" title="blocked at step ${rt.blocked.step}${rt.blocked.by ? ` by ${esc(waitText(rt.blocked.by))}` : ''}">blocked</span>`;
    else if (rt && (rt.waiting_for || []).length) tags += `<span class="tag tag--wait">waits for ${esc(waitText(rt.waiting_for[0]))}</span>`;
    if (rt && rt.cancelled) tags += '<span class="tag">cancelled</span>';
    let sub; let actions;
    if (rt) {
      const st = rt.steps || [];
      const stops = st.filter((x) => x.tNode).length;
      const released = typeof rt.released_until === 'number' ? ` · released to step ${rt.released_until} of ${st.length - 1}` : '';
      sub = `${esc(st[0] ? st[0].node : '?')} → ${esc(st.length ? st[st.length - 1].node : '?')} · ${esc(fmtT(rt.start_time))} – ${esc(fmtT(rt.arrival_time))} · ${st.length} steps, ${stops} stops${released}`;
      actions = '<button class="btn btn--small" type="button" data-act="progress" title="Mark progress">Progress</button><button class="btn btn--small" type="button" data-act="delay" title="Report a delay or a breakdown">Delay</button><button class="btn btn--small btn--danger" type="button" data-act="release" title="Cancel the route and release its windows">Release</button>';
    } else {
      sub = iw ? `idle at node ${esc(iw.node)} since ${esc(fmtStart(iw.start))}` : '';
      actions = '<button class="btn btn--small btn--danger" type="button" data-act="remove" title="Remove the AGV and release what it holds">Remove</button>';
    }
    let inline = '';
    if (rt && S.progressOpen === id) {
      const opts = (rt.steps || []).map((x, i) => `<option value="${i}">node ${esc(x.node)} · ${esc(fmtT(x.atime))}</option>`).join('');
      inline = `<div class="inline"><select data-role="progress-node" aria-label="Node reached">${opts}</select><button class="btn btn--small btn--primary" type="button" data-act="progress-node">Reached node</button><button class="btn btn--small" type="button" data-act="progress-time">At slider time</button></div>`;
    }
    if (rt && S.delayOpen === id) {
      const until = Math.round((S.time + 10) * 100) / 100;
      inline += `<div class="inline"><label>until <input type="number" step="any" data-role="delay-until" value="${until}" aria-label="Cannot leave before (s)"></label><button class="btn btn--small btn--primary" type="button" data-act="delay-until" title="It stands at its last reported node and cannot leave before then">Delay</button><button class="btn btn--small btn--danger" type="button" data-act="breakdown" title="It holds its node with no end; routes behind it are blocked">Breakdown</button>${rt.blocked ? '<button class="btn btn--small" type="button" data-act="repaired" title="It can leave from the slider time on">Repaired</button>' : ''}</div>`;
    }
    return `<span class="swatch" style="background:${agvColour(id)}"></span><span class="agv-name">${esc(id)}${tags}</span><span class="agv-actions">${actions}</span><span class="agv-sub">${sub}</span>${rt ? '<span class="agv-status" data-status></span>' : ''}${inline}`;
  }

  function renderAgvList() {
    const box = $('#routes');
    const { agvs } = S.idx;
    $('#agv-count').textContent = agvs.length;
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
        const rt = S.routes.get(id);
        if (rt) setStatus(c, rt);
      }
      const cls = `agv-row${S.selAgv === id ? ' sel' : ''}`;
      if (c.el.className !== cls) c.el.className = cls;
      const next = prev ? prev.nextSibling : box.firstChild;
      if (next !== c.el) box.insertBefore(c.el, next);
      prev = c.el;
    }
  }

  function setStatus(c, rt) {
    const s = c.el.querySelector('[data-status]');
    if (!s) return;
    const txt = statusText(rt, S.time);
    if (c.status !== txt) { s.textContent = txt; c.status = txt; }
  }

  function updateStatuses() {
    for (const [id, c] of rowCache) {
      const rt = S.routes.get(id);
      if (rt) setStatus(c, rt);
    }
  }

  $('#routes').addEventListener('click', async (e) => {
    const row = e.target.closest('.agv-row');
    if (!row) return;
    const id = row.dataset.agv;
    const act = e.target.closest('[data-act]');
    if (!act) {
      if (e.target.closest('select')) return;
      S.selAgv = S.selAgv === id ? null : id;
      $('#f-agv').value = id; prefillFromAgv();
      redraw('select');
      return;
    }
    act.disabled = true;
    try {
      switch (act.dataset.act) {
        case 'release': {
          const r = await api('DELETE', mapPath(`/routes/${enc(id)}`));
          if (!r.ok) { toastProblem(`Release ${id}`, r); break; }
          S.routes.delete(id);
          S.windows.deleteAgv(id);
          if (S.selAgv === id) S.selAgv = null;
          toast(`Released the route of ${id}`);
          redraw('action');
          break;
        }
        case 'remove': {
          const r = await api('DELETE', mapPath(`/agvs/${enc(id)}`));
          if (!r.ok) { toastProblem(`Remove ${id}`, r); break; }
          S.routes.delete(id);
          S.windows.deleteAgv(id);
          toast(`Removed ${id}`);
          redraw('action');
          break;
        }
        case 'progress':
          S.progressOpen = S.progressOpen === id ? null : id;
          renderAgvList();
          if (S.progressOpen) {
            const sel = $('#routes').querySelector(`.agv-row[data-agv="${CSS.escape(id)}"] select`);
            const rt = S.routes.get(id);
            if (sel && rt) { // preselect the step the vehicle is at or last passed
              let i = 0;
              while (i + 1 < rt.steps.length && rt.steps[i + 1].atime <= S.time) i++;
              sel.value = String(i);
            }
          }
          break;
        case 'progress-node':
        case 'progress-time': {
          const rt = S.routes.get(id);
          let body;
          const confirmed = S.map && S.map.execution === 'confirmed';
          if (act.dataset.act === 'progress-node') {
            const i = Number(row.querySelector('[data-role="progress-node"]').value);
            // Confirmed maps need the time of the report: the slider's.
            body = confirmed ? { node: rt.steps[i].node, step: i, time: S.time } : { node: rt.steps[i].node, step: i };
          } else body = { time: S.time };
          const r = await api('POST', mapPath(`/agvs/${enc(id)}/progress`), body);
          if (!r.ok) { toastProblem(`Progress of ${id}`, r); break; }
          const n = r.data && typeof r.data.released === 'number' ? r.data.released : null;
          toast(`${id} reached ${body.node !== undefined ? `node ${body.node}` : fmtT(body.time)}${n !== null ? `: ${n} window${n === 1 ? '' : 's'} released` : ''}`);
          S.progressOpen = null;
          await refreshAgvs([id]);
          redraw('action');
          break;
        }
        case 'delay':
          S.delayOpen = S.delayOpen === id ? null : id;
          renderAgvList();
          break;
        case 'delay-until':
        case 'breakdown':
        case 'repaired': {
          let until = null;
          if (act.dataset.act === 'delay-until') until = Number(row.querySelector('[data-role="delay-until"]').value);
          else if (act.dataset.act === 'repaired') until = S.time;
          const r = await api('POST', mapPath(`/agvs/${enc(id)}/delay`), { until });
          if (!r.ok) { toastProblem(`Delay of ${id}`, r); break; }
          if (r.data && r.data.route) S.routes.set(id, r.data.route);
          const others = ((r.data && r.data.retimed) || []).filter((a) => a !== id);
          toast(until === null ? `${id} broke down at node ${r.data.node}` : `${id} cannot leave node ${r.data.node} before ${fmtT(until)}${others.length ? `: re-timed ${others.join(', ')}` : ''}`);
          S.delayOpen = null;
          await refreshRoutes(others); // its own route came with the answer
          await refreshAgvs([id, ...others]);
          redraw('action');
          break;
        }
        default: break;
      }
    } finally { act.disabled = false; }
  });

  // ---- node panel ----------------------------------------------------------------------------
  function selectNode(key, { scroll = false } = {}) {
    S.selNode = key;
    buildIndex();
    drawSelection();
    renderNodePanel();
    if (scroll && key !== null) {
      const i = S.idx.rows.indexOf(key);
      const box = $('#gantt');
      if (i >= 0) {
        const y = i * GANTT.rowH;
        if (y < gTop || y > gTop + gSize.h - GANTT.axisH - GANTT.rowH * 2) { box.scrollTop = Math.max(0, y - GANTT.rowH * 3); gTop = box.scrollTop; }
      }
    }
    renderGantt();
  }

  function renderNodePanel() {
    const box = $('#node-info');
    const key = S.selNode;
    if (key === null) { $('#node-title').textContent = 'Node'; box.innerHTML = '<p class="muted">Click a node on the map or a row of the chart to list its windows.</p>'; return; }
    $('#node-title').textContent = `Node ${key}`;
    const g = S.geo; const i = g ? g.byKey.get(key) : undefined;
    const list = S.windows.atNode(key);
    const facts = i === undefined ? '<span>not on the map</span>'
      : `<span>x <b>${esc(r3(g.xs[i]))}</b></span><span>y <b>${esc(r3(g.ys[i]))}</b></span><span><b>${list.length}</b> window${list.length === 1 ? '' : 's'}</span>`;
    const rows = list.map((w) => `<tr class="${isNow(w, S.time) ? 'now' : ''}"><td>${esc(w.kind)}</td><td class="holder"><span class="swatch" style="display:inline-block;vertical-align:-1px;width:9px;height:9px;background:${agvColour(w.agv_id)}"></span> ${esc(w.agv_id)}</td><td>${esc(fmtStart(w.start))}</td><td>${esc(fmtT(w.end))}</td><td>${w.atime !== null && w.atime !== undefined ? esc(fmtT(w.atime)) : ''}${w.kind === 'route' ? (w.tNode ? ' stop' : ' pass') : ''}</td><td>${w.kind === 'hold' ? `<button class="btn btn--small btn--danger" type="button" data-del-hold="${esc(w.id)}" title="Remove this hold">✕</button>` : ''}</td></tr>`).join('');
    box.innerHTML = `<div class="node-facts">${facts}</div>`
      + (list.length ? `<table class="win-table"><thead><tr><th>kind</th><th>holder</th><th>from</th><th>to</th><th>at</th><th></th></tr></thead><tbody>${rows}</tbody></table>` : '<p class="muted">No windows: nobody holds this node.</p>')
      + (i !== undefined ? `<form class="hold-form" data-hold-form><label class="field"><span>Hold for</span><input name="holder" placeholder="forklift-3" required></label><label class="field"><span>from (s)</span><input name="start" inputmode="decimal" value="${esc(r3(S.time))}" required></label><label class="field"><span>to (s)</span><input name="end" inputmode="decimal" placeholder="no end"></label><button class="btn btn--small" type="submit">Hold</button></form>` : '');
  }

  $('#node-info').addEventListener('click', async (e) => {
    const b = e.target.closest('[data-del-hold]');
    if (!b) return;
    b.disabled = true;
    const r = await api('DELETE', mapPath(`/reservations/${enc(b.dataset.delHold)}`));
    if (!r.ok) { toastProblem('Remove hold', r); b.disabled = false; return; }
    S.windows.delete(b.dataset.delHold);
    redraw('action');
  });
  $('#node-info').addEventListener('submit', async (e) => {
    const form = e.target.closest('[data-hold-form]');
    if (!form) return;
    e.preventDefault();
    const holder = form.holder.value.trim();
    const start = Number(form.start.value);
    const end = form.end.value.trim() === '' ? null : Number(form.end.value);
    if (!holder || !Number.isFinite(start) || (end !== null && !Number.isFinite(end))) { toast('A hold needs a holder, a start time and an end time (or none).', true); return; }
    const node = parseNode(S.selNode);
    const r = await api('POST', mapPath('/reservations'), { agv_id: holder, node, start, end });
    if (!r.ok) { toastProblem('Hold', r); return; }
    if (r.data && r.data.id) S.windows.set(r.data.id, r.data);
    toast(`${holder} holds node ${S.selNode} from ${fmtT(start)} to ${fmtT(end)}`);
    redraw('action');
  });

  // ---- Gantt chart -----------------------------------------------------------------------------
  const GANTT = { rowH: 18, axisH: 24, labelW: 62, padR: 16 };
  let ganttQueued = false;
  let ganttCursor = null;
  const gBox = $('#gantt');
  // The chart's size, kept by a ResizeObserver: reading it in a redraw would force a layout.
  const gSize = { w: gBox.clientWidth, h: gBox.clientHeight };
  new ResizeObserver(() => {
    const w = gBox.clientWidth; const h = gBox.clientHeight;
    if (w !== gSize.w || h !== gSize.h) { gSize.w = w; gSize.h = h; renderGantt(); }
  }).observe(gBox);
  let gTop = 0;
  gBox.addEventListener('scroll', () => {
    gTop = gBox.scrollTop;
    if (ganttQueued) return;
    ganttQueued = true;
    requestAnimationFrame(() => { ganttQueued = false; renderGantt(); });
  });
  // The chart's time window: the whole span, or what Ctrl+wheel zoomed to.
  let gView = null; // { a, b } or null (follow the span)
  const gA = () => (gView ? gView.a : S.t0);
  const gB = () => (gView ? gView.b : S.t1);
  const gx = (t) => GANTT.labelW + (t - gA()) / (gB() - gA()) * (gSize.w - GANTT.labelW - GANTT.padR);
  const gt = (x) => gA() + (x - GANTT.labelW) / (gSize.w - GANTT.labelW - GANTT.padR) * (gB() - gA());
  gBox.addEventListener('wheel', (e) => {
    const zoom = e.ctrlKey || e.metaKey;
    const pan = !zoom && (e.shiftKey || Math.abs(e.deltaX) > Math.abs(e.deltaY));
    if (!zoom && !pan) return; // plain wheel scrolls the rows
    e.preventDefault();
    const rect = gBox.getBoundingClientRect();
    const a = gA(); const b = gB(); const full = S.t1 - S.t0;
    let na; let nb;
    if (zoom) {
      const k = Math.exp(e.deltaY * 0.002);
      const at = gt(e.clientX - rect.left);
      const w = Math.min(full, Math.max(full / 5000, (b - a) * k));
      na = at - (at - a) * (w / (b - a)); nb = na + w;
    } else {
      const d = (e.shiftKey ? e.deltaY : e.deltaX) / (gSize.w - GANTT.labelW) * (b - a);
      na = a + d; nb = b + d;
    }
    if (na < S.t0) { nb += S.t0 - na; na = S.t0; }
    if (nb > S.t1) { na -= nb - S.t1; nb = S.t1; }
    gView = nb - na >= full * 0.999 ? null : { a: Math.max(S.t0, na), b: nb };
    $('#gantt-reset').hidden = !gView;
    renderGantt();
  }, { passive: false });
  $('#gantt-reset').addEventListener('click', () => { gView = null; $('#gantt-reset').hidden = true; renderGantt(); });

  function niceStep(span, n) {
    const raw = span / Math.max(1, n);
    const p = 10 ** Math.floor(Math.log10(raw));
    for (const m of [1, 2, 2.5, 5, 10]) if (raw <= m * p) return m * p;
    return 10 * p;
  }

  function renderGantt() {
    const svgEl = $('#gantt-svg');
    if (!S.idx) return;
    const { rows } = S.idx;
    const W = gSize.w; const H = gSize.h;
    const total = GANTT.axisH + rows.length * GANTT.rowH;
    $('#gantt-spacer').style.height = `${Math.max(total, H)}px`;
    const top = gTop;
    svgEl.style.top = `${top}px`;
    svgEl.setAttribute('height', H);
    svgEl.setAttribute('width', W);
    svgEl.setAttribute('viewBox', `0 0 ${W} ${H}`);
    const plotL = GANTT.labelW; const plotR = W - GANTT.padR;
    const out = ['<defs><pattern id="g-hatch" width="5" height="5" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect width="5" height="5" fill="rgba(255,255,255,.0)"/><line x1="0" y1="0" x2="0" y2="5" stroke="rgba(255,255,255,.75)" stroke-width="2"/></pattern></defs>'];
    // Ticks
    const span = gB() - gA();
    const step = niceStep(span, (plotR - plotL) / 90);
    const ticks = [];
    for (let t = Math.ceil(gA() / step) * step; t <= gB(); t += step) ticks.push(t);
    for (const t of ticks) out.push(`<line class="g-tick" x1="${gx(t).toFixed(1)}" x2="${gx(t).toFixed(1)}" y1="${GANTT.axisH}" y2="${H}"/>`);
    const first = Math.max(0, Math.floor(top / GANTT.rowH));
    const last = Math.min(rows.length, Math.ceil((top + H - GANTT.axisH) / GANTT.rowH) + 1);
    const sel = S.selAgv;
    let bars = 0;
    for (let r = first; r < last; r++) {
      const key = rows[r];
      const y = GANTT.axisH + r * GANTT.rowH - top;
      const isSel = key === S.selNode;
      out.push(`<rect class="g-row${isSel ? ' sel' : r % 2 ? ' alt' : ''}" x="0" y="${y}" width="${W}" height="${GANTT.rowH}" data-node="${esc(key)}"/>`);
      out.push(`<text class="g-label${isSel ? ' sel' : ''}" x="${plotL - 8}" y="${y + GANTT.rowH / 2}">${esc(key)}</text>`);
      for (const w of S.windows.atNode(key)) {
        const s = w.start === null || w.start === undefined ? null : w.start;
        const e = w.end === null || w.end === undefined ? null : w.end;
        const x0 = s === null ? plotL : Math.max(plotL, gx(s));
        const x1 = e === null ? plotR : Math.min(plotR, gx(e));
        if (x1 < plotL || x0 > plotR) continue;
        const col = agvColour(w.agv_id);
        const dim = sel && sel !== w.agv_id ? ' opacity="0.18"' : '';
        const cls = w.kind === 'route' && !w.tNode ? 'g-bar pass' : 'g-bar';
        const by = y + 3; const bh = GANTT.rowH - 6;
        const title = `<title>${esc(w.agv_id)} · ${esc(w.kind)} · node ${esc(w.node)}\n${esc(fmtStart(w.start))} – ${esc(fmtT(w.end))}${w.atime !== null && w.atime !== undefined ? `\nat the node ${esc(fmtT(w.atime))} – ${esc(fmtT(w.dtime))}${w.tNode ? ' (stopped)' : ' (passing)'}` : ''}</title>`;
        out.push(`<g${dim} data-node="${esc(key)}"><rect class="${cls}" data-win="${esc(w.id)}" x="${x0.toFixed(1)}" y="${by}" width="${Math.max(1.5, x1 - x0).toFixed(1)}" height="${bh}" rx="2" fill="${col}" stroke="${col}"/>`
          + (w.kind === 'hold' ? `<rect class="g-bar hold" x="${x0.toFixed(1)}" y="${by}" width="${Math.max(1.5, x1 - x0).toFixed(1)}" height="${bh}" rx="2"/>` : '')
          + (w.kind === 'idle' ? `<text x="${(x0 + 4).toFixed(1)}" y="${y + GANTT.rowH / 2}" font-size="10" fill="#fff" dominant-baseline="central" font-weight="700">idle ${esc(w.agv_id)}</text>` : '')
          + (e === null ? `<path class="g-open" d="M${plotR} ${by - 1}l7 ${bh / 2 + 1}l-7 ${bh / 2 + 1}z" fill="${col}"/>` : '')
          + (s === null ? `<path class="g-open" d="M${plotL} ${by - 1}l-7 ${bh / 2 + 1}l7 ${bh / 2 + 1}z" fill="${col}"/>` : '')
          + `${title}</g>`);
        bars++;
      }
    }
    if (!rows.length) out.push(`<text class="g-empty" x="${W / 2}" y="${GANTT.axisH + 40}">No windows held on this map: request a route to see its node windows here.</text>`);
    // Axis on top (drawn last so rows scroll under it)
    out.push(`<rect class="g-axis-bg" x="0" y="0" width="${W}" height="${GANTT.axisH}"/><line class="g-axis" x1="0" x2="${W}" y1="${GANTT.axisH - 0.5}" y2="${GANTT.axisH - 0.5}"/>`);
    out.push(`<text class="g-tick-label" x="${plotL - 8}" y="${GANTT.axisH / 2 + 4}" style="text-anchor:end">node</text>`);
    for (const t of ticks) if (gx(t) > plotL + 16) out.push(`<text class="g-tick-label" x="${gx(t).toFixed(1)}" y="${GANTT.axisH / 2 + 4}">${esc(fmtT(Math.round(t / step) * step).replace(/\.00 s$/, ' s'))}</text>`);
    out.push(`<g id="g-cursor"><line class="g-cursor" x1="0" x2="0" y1="${GANTT.axisH - 6}" y2="${H}"/><path class="g-cursor-head" d="M-5 ${GANTT.axisH - 8}h10l-5 6z"/></g>`);
    svgEl.innerHTML = out.join('');
    svgEl.dataset.bars = String(bars);
    ganttCursor = svgEl.querySelector('#g-cursor');
    placeCursor();
    const nW = S.windows.size;
    $('#gantt-summary').textContent = nW ? `${nW} window${nW === 1 ? '' : 's'} on ${S.windows.byNode.size} node${S.windows.byNode.size === 1 ? '' : 's'} · ${fmtT(gA())} – ${fmtT(gB())}${gView ? ' (zoomed)' : ''} · Ctrl+wheel zooms time` : '';
  }
  function placeCursor() {
    if (!ganttCursor) return;
    const x = gx(S.time);
    ganttCursor.setAttribute('transform', `translate(${x.toFixed(1)} 0)`);
    ganttCursor.setAttribute('display', x < GANTT.labelW - 0.5 || x > gSize.w - GANTT.padR + 0.5 ? 'none' : 'inline');
  }

  $('#gantt-svg').addEventListener('click', (e) => {
    const el = e.target.closest('[data-node]');
    if (el) { selectNode(el.dataset.node); return; }
    const rect = gBox.getBoundingClientRect();
    if (e.clientY - rect.top < GANTT.axisH && e.clientX - rect.left >= GANTT.labelW) setTime(gt(e.clientX - rect.left));
  });

  // ---- time slider and playback ------------------------------------------------------------
  const slider = $('#slider');
  function updateSlider() {
    slider.min = String(S.t0);
    slider.max = String(S.t1);
    slider.step = String((S.t1 - S.t0) / 2000);
    if (S.time < S.t0 || S.time > S.t1) S.time = Math.min(S.t1, Math.max(S.t0, S.time));
    slider.value = String(S.time);
    $('#time-out').textContent = fmtT(S.time);
  }
  let statusTick = 0;
  function setTime(t, fromSlider = false) {
    S.time = Math.min(S.t1, Math.max(S.t0, t));
    if (!fromSlider) slider.value = String(S.time);
    $('#time-out').textContent = fmtT(S.time);
    placeAgvs();
    placeCursor();
    const now = performance.now();
    if (!S.playing || now - statusTick > 150) {
      statusTick = now;
      updateStatuses();
      for (const el of document.querySelectorAll('#layer-holds .hold-mark')) {
        const w = S.windows.get(el.dataset.hold);
        if (w) el.classList.toggle('now', isNow(w, S.time));
      }
    }
  }
  slider.addEventListener('input', () => setTime(Number(slider.value), true));
  $('#speed').addEventListener('change', (e) => { S.speed = Number(e.target.value) || 1; });
  let lastFrame = 0;
  function frame(ts) {
    if (!S.playing) return;
    const dt = lastFrame ? (ts - lastFrame) / 1000 : 0;
    lastFrame = ts;
    const next = S.time + dt * S.speed;
    setTime(next);
    if (next >= S.t1) { setPlaying(false); return; }
    requestAnimationFrame(frame);
  }
  function setPlaying(on) {
    S.playing = on;
    $('#play').setAttribute('aria-label', on ? 'Pause' : 'Play');
    $('#play').classList.toggle('playing', on);
    $('#play-icon').setAttribute('d', on ? 'M4 2.5h3v11H4zM9 2.5h3v11H9z' : 'M4 2.5v11l9-5.5z');
    if (on) {
      if (S.time >= S.t1 - 1e-9) setTime(S.t0);
      lastFrame = 0;
      requestAnimationFrame(frame);
    } else updateStatuses();
  }
  $('#play').addEventListener('click', () => setPlaying(!S.playing));
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Escape' && S.pick) { setPick(null); return; }
    const tag = (e.target && e.target.tagName) || '';
    if (e.key === ' ' && !/INPUT|SELECT|TEXTAREA|BUTTON/.test(tag)) { e.preventDefault(); setPlaying(!S.playing); }
  });

  // ---- the route form ---------------------------------------------------------------------------
  function parseNode(text) {
    const t = String(text).trim();
    const g = S.geo;
    if (g && g.byKey.has(t)) return g.ids[g.byKey.get(t)];
    return /^-?\d+$/.test(t) ? Number(t) : t;
  }

  function setPick(which) {
    S.pick = which;
    for (const b of document.querySelectorAll('.pick')) b.classList.toggle('active', b.dataset.pick === which);
    svg.classList.toggle('picking', !!which);
    $('#pick-hint').hidden = !which;
    if (which) $('#pick-what').textContent = which;
  }
  for (const b of document.querySelectorAll('.pick')) b.addEventListener('click', () => setPick(S.pick === b.dataset.pick ? null : b.dataset.pick));

  function prefillFromAgv() {
    const id = $('#f-agv').value.trim();
    const rt = S.routes.get(id);
    const iw = S.idx && S.idx.idle.get(id);
    if (rt && rt.steps && rt.steps.length) {
      const g = rt.steps[rt.steps.length - 1];
      $('#f-start').value = String(g.node);
      $('#f-time').value = String(r3(g.atime));
    } else if (iw) {
      $('#f-start').value = String(iw.node);
    }
  }
  $('#f-agv').addEventListener('change', prefillFromAgv);

  function showResult(html, ok) {
    const el = $('#form-result');
    el.className = `result ${ok ? 'result--ok' : 'result--err'}`;
    el.innerHTML = html;
    el.hidden = false;
  }

  $('#route-form').addEventListener('submit', async (e) => {
    e.preventDefault();
    const f = e.target;
    const agv = f.agv_id.value.trim();
    const problems = [];
    for (const [name, label] of [['agv_id', 'AGV'], ['start', 'start node'], ['goal', 'goal node']]) {
      const bad = !f[name].value.trim();
      f[name].setAttribute('aria-invalid', bad ? 'true' : 'false');
      if (bad) problems.push(`give the ${label}`);
    }
    const body = { agv_id: agv, start: parseNode(f.start.value), goal: parseNode(f.goal.value),
      algorithm: f.algorithm.value, heuristic: f.heuristic.value, dry_run: f.dry_run.checked };
    const tText = f.start_time.value.trim();
    if (tText) {
      const t = Number(tText);
      if (!Number.isFinite(t)) { problems.push('the start time must be a number of seconds'); f.start_time.setAttribute('aria-invalid', 'true'); } else { body.start_time = t; f.start_time.setAttribute('aria-invalid', 'false'); }
    }
    if (S.map && S.map.kind === 'grid') {
      if (f.start_heading.value) body.start_heading = f.start_heading.value;
    } else {
      const h = $('#f-heading-deg').value.trim();
      if (h) { const n = Number(h); if (Number.isFinite(n)) body.start_heading = n; else body.start_heading = h; }
    }
    if (problems.length) {
      showResult(`<h3>Not sent</h3><p>Please ${esc(problems.join(', '))}.</p>`, false);
      return;
    }
    const btn = $('#f-submit');
    btn.disabled = true;
    btn.textContent = 'Planning…';
    const r = await api('POST', mapPath('/routes'), body);
    btn.disabled = false;
    btn.textContent = 'Plan route';
    if (!r.ok) {
      const p = problemText(r);
      showResult(`<h3>${esc(p.title)}</h3>${p.detail ? `<p>${esc(p.detail)}</p>` : ''}${p.errors.length ? `<ul>${p.errors.map((x) => `<li>${esc(x)}</li>`).join('')}</ul>` : ''}`, false);
      return;
    }
    const rt = r.data;
    const st = rt.steps || [];
    const stops = st.filter((s) => s.tNode).length;
    const stats = rt.stats || {};
    const head = body.dry_run ? `Dry run for ${rt.agv_id} — nothing committed` : `Route committed for ${rt.agv_id}`;
    const stepsTxt = st.map((s) => `${s.node}${s.tNode ? '•' : ''}@${fmtT(s.atime).replace(' s', '')}`).join(' → ');
    showResult(`<h3>${esc(head)}</h3><p>${esc(st[0] ? st[0].node : '')} → ${esc(st.length ? st[st.length - 1].node : '')}: leaves ${esc(fmtT(rt.start_time))}, arrives ${esc(fmtT(rt.arrival_time))} (${esc((rt.arrival_time - rt.start_time).toFixed(2))} s, ${st.length} steps, ${stops} stops)</p>`
      + `<p class="muted">${esc(stats.algorithm || body.algorithm)} / ${esc(stats.heuristic || body.heuristic)}${stats.expanded !== undefined ? ` · ${esc(stats.expanded)} expanded, ${esc(stats.generated)} generated` : ''}${stats.planning_ms !== undefined ? ` · ${esc(Number(stats.planning_ms).toFixed(2))} ms` : ''}</p>`
      + `<p class="steps" title="node@arrival time, • = stops there">${esc(stepsTxt)}</p>`, true);
    if (body.dry_run) { S.preview = rt; redraw('preview'); return; }
    S.preview = null;
    if (body.start_heading !== undefined) askedHeadings.set(`${rt.agv_id}|${rt.start_time}`, body.start_heading);
    S.routes.set(rt.agv_id, rt);
    S.selAgv = null;
    const first = S.routes.size === 1;
    await refreshAgvs([rt.agv_id]);
    redraw('action');
    if (first || S.time < rt.start_time || S.time > rt.arrival_time) setTime(rt.start_time);
  });

  // ---- live updates (Server-Sent Events) ---------------------------------------------------------
  function setLive(state, text) {
    $('#live').className = `live live--${state}`;
    $('#live-text').textContent = text;
  }
  function closeEvents() {
    if (S.es) { S.es.close(); S.es = null; }
    setLive('off', 'offline');
  }
  /** Open the stream; `resume` (an event id) asks for what was missed since (the browser
   *  does that by itself on its own reconnects, with Last-Event-ID). */
  function openEvents(resume = null) {
    if (S.es) S.es.close();
    const key = getKey();
    const q = [];
    if (key) q.push(`access_token=${enc(key)}`);
    if (resume !== null) q.push(`last_event_id=${enc(resume)}`);
    const url = mapPath('/events') + (q.length ? `?${q.join('&')}` : '');
    const es = new EventSource(url);
    S.es = es;
    setLive('wait', 'connecting');
    es.onopen = () => {
      if (S.es !== es) return;
      setLive('on', 'live');
      // Back after a drop without an event id to resume from (the browser sends
      // Last-Event-ID by itself once it has seen one): refetch, changes may have been missed.
      if (S.esRetry > 0 && resume === null && S.lastEventId === null) { pending.full = true; flushSoon(); }
      S.esRetry = 0;
    };
    es.onerror = () => {
      if (S.es !== es) return;
      if (es.readyState === EventSource.CLOSED) {
        // The browser gave up (an HTTP error such as 401): check access, then start over.
        setLive('off', 'offline');
        es.close();
        S.esRetry += 1;
        const delay = Math.min(15000, 1000 * 2 ** Math.min(4, S.esRetry));
        const seq = S.loadSeq;
        setTimeout(async () => {
          if (seq !== S.loadSeq || S.es !== es) return;
          const r = await api('GET', mapPath());
          if (seq !== S.loadSeq || S.es !== es) return;
          if (r.ok) openEvents(S.lastEventId);
          else if (r.status === 404) { // the map is gone: show another one
            toast(`Map ${S.mapId} is no longer there.`, true);
            await loadMapList();
            loadMap(wantedMap() === S.mapId ? (S.maps[0] && S.maps[0].id) || null : wantedMap());
          } else setLive('off', `offline (${r.status || 'no answer'})`);
        }, delay);
      } else {
        setLive('wait', 'reconnecting');
        S.esRetry += 1;
      }
    };
    const handler = (ev) => onEvent(ev);
    for (const t of EVENT_TYPES) es.addEventListener(t, handler);
    es.onmessage = handler;
  }

  const pending = { agvs: new Set(), full: false, running: false, t: 0 };

  function onEvent(ev) {
    const received = performance.now();
    let data = null;
    try { data = ev.data ? JSON.parse(ev.data) : null; } catch { data = ev.data; }
    let type = ev.type;
    if (type === 'message' && data && typeof data === 'object' && typeof data.type === 'string' && 'data' in data) {
      type = data.type; data = data.data;
    }
    const E = window.__events;
    E.count += 1;
    E.lastId = ev.lastEventId || E.lastId;
    if (/^\d+$/.test(ev.lastEventId || '')) S.lastEventId = Number(ev.lastEventId);
    E.log.push({ id: ev.lastEventId, type });
    if (E.log.length > 100) E.log.shift();
    logEvent(ev.lastEventId, type, data);
    const agv = data && typeof data === 'object' ? data.agv_id : undefined;
    switch (type) {
      case 'route.committed':
        if (data && data.steps) S.routes.set(agv, data);
        if (agv !== undefined) pending.agvs.add(agv);
        break;
      case 'route.released':
        S.routes.delete(agv);
        if (agv !== undefined) pending.agvs.add(agv);
        break;
      case 'agv.idle':
        S.routes.delete(agv);
        if (agv !== undefined) pending.agvs.add(agv);
        break;
      case 'agv.removed':
        S.routes.delete(agv);
        S.windows.deleteAgv(agv);
        break;
      case 'progress':
        if (agv !== undefined) pending.agvs.add(agv);
        break;
      case 'route.retimed':
      case 'route.blocked':
        if (data && data.steps) S.routes.set(agv, data);
        if (agv !== undefined) pending.agvs.add(agv);
        break;
      case 'route.advanced': {
        const rt = S.routes.get(agv);
        // A new object, so that the keyed route layer sees the change.
        if (rt) S.routes.set(agv, { ...rt, released_until: data.released_until, waiting_for: data.waiting_for || [] });
        break;
      }
      case 'hold.active':
        if (data && data.id !== undefined) S.windows.set(data.id, { ...data, state: 'active', waiting_for: [] }); else pending.full = true;
        break;
      case 'hold.added':
        if (data && data.id !== undefined) S.windows.set(data.id, data); else pending.full = true;
        break;
      case 'hold.removed':
        if (data && data.id !== undefined) S.windows.delete(data.id); else pending.full = true;
        break;
      default: // reset, or a kind of event this page does not know: refetch everything
        pending.full = true;
    }
    if (!pending.t) pending.t = received;
    flushSoon();
  }

  function flushSoon() {
    if (pending.running) return;
    pending.running = true;
    setTimeout(flush, 0);
  }
  async function flush() {
    try {
      while (pending.full || pending.agvs.size || pending.t) {
        const t = pending.t; pending.t = 0;
        const seq = S.loadSeq;
        if (pending.full) {
          pending.full = false; pending.agvs.clear();
          await loadState(seq);
        } else if (pending.agvs.size) {
          const agvs = [...pending.agvs]; pending.agvs.clear();
          await refreshAgvs(agvs);
        }
        if (seq !== S.loadSeq) break;
        redraw('event');
        if (t) {
          requestAnimationFrame(() => setTimeout(() => { window.__lastEventToPaintMs = performance.now() - t; }, 0));
        }
      }
    } finally { pending.running = false; }
  }

  /** Re-read some AGVs' routes (after a delay: their release and waits changed too). */
  async function refreshRoutes(agvs) {
    const answers = await Promise.all(agvs.map((a) => api('GET', mapPath(`/routes/${enc(a)}`))));
    answers.forEach((r, i) => { if (r.ok && r.data) S.routes.set(agvs[i], r.data); });
  }

  /** Replace what the page knows of some AGVs' windows with the server's. */
  async function refreshAgvs(agvs) {
    const answers = await Promise.all(agvs.map((a) => api('GET', mapPath(`/reservations?agv_id=${enc(a)}`))));
    answers.forEach((r, i) => {
      if (!r.ok) return;
      const a = agvs[i];
      S.windows.deleteAgv(a);
      for (const w of (r.data && r.data.items) || []) S.windows.set(w.id, w);
    });
  }

  function logEvent(id, type, data) {
    const ol = $('#events');
    const d = data && typeof data === 'object' ? data : {};
    let what = '';
    if (type.startsWith('route.')) {
      const st = d.steps || [];
      what = `${d.agv_id ?? ''}${st.length ? `: ${st[0].node} → ${st[st.length - 1].node}` : ''}`;
    } else if (type === 'progress') what = `${d.agv_id ?? ''} at ${d.node !== undefined && d.node !== null ? `node ${d.node}` : fmtT(d.time)}${d.released !== undefined ? `, ${d.released} released` : ''}`;
    else if (type.startsWith('hold.')) what = `${d.agv_id ?? ''} at node ${d.node ?? '?'}`;
    else if (type.startsWith('agv.')) what = `${d.agv_id ?? ''}${d.node !== undefined ? ` at node ${d.node}` : ''}`;
    else if (type === 'reset') what = 'missed too much: reloading';
    const li = document.createElement('li');
    li.className = 'fresh';
    li.dataset.type = type;
    li.innerHTML = `<span class="ev-id">#${esc(id || '')}</span><span class="ev-type">${esc(type)}</span><span class="ev-what" title="${esc(what)}">${esc(what)}</span>`;
    ol.prepend(li);
    while (ol.children.length > 60) ol.lastElementChild.remove();
  }

  // ---- start ---------------------------------------------------------------------------------
  $('#map-select').addEventListener('change', (e) => loadMap(e.target.value));
  $('#map-select').addEventListener('focus', () => { loadMapList(); });
  $('#key-button').addEventListener('click', async () => {
    sessionStorage.removeItem(KEY_STORE);
    const k = await askKey('Enter the API key to use for this tab (or cancel to forget it).');
    if (!k) $('#key-button').hidden = true;
    if (S.mapId) loadMap(S.mapId);
  });
  window.addEventListener('hashchange', () => {
    const want = wantedMap();
    if (want && want !== S.mapId) loadMap(want);
  });

  async function start() {
    if (getKey()) $('#key-button').hidden = false;
    window.__ready = false;
    if (await loadMapList()) await loadMap(wantedMap());
    window.__ready = true;
  }
  start();
})();
