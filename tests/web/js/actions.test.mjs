// The controller (app/static/js/actions.js) against a fake service: `fetch` answers from a
// table of "METHOD path" → [status, body] and logs every request. Each action's request,
// what it takes into the store, what it re-reads, what it reports (report.js) and what it
// notifies, in order. Also api.js's key prompt (key.js) and sync.js's report of a snapshot
// it cannot read: the layers under the views, with no view at all.
import assert from 'node:assert/strict';
import { beforeEach, describe, test } from 'node:test';

// The page's globals that api.js and key.js use, before they are imported.
const session = new Map();
globalThis.sessionStorage = /** @type {any} */ ({
  getItem: (k) => (session.has(k) ? session.get(k) : null),
  setItem: (k, v) => { session.set(k, String(v)); },
  removeItem: (k) => { session.delete(k); },
});

/** @type {{ method: string, path: string, body: any, auth: string | undefined }[]} */
let requests = [];
/** "METHOD path" → [status, body], or a list of them: one per call, the last one repeated. */
let answers = new Map();
globalThis.fetch = /** @type {any} */ (async (path, init = {}) => {
  const method = init.method || 'GET';
  requests.push({ method, path, body: init.body === undefined ? undefined : JSON.parse(init.body), auth: init.headers?.Authorization });
  let a = answers.get(`${method} ${path}`);
  if (Array.isArray(a) && Array.isArray(a[0])) a = a.length > 1 ? a.shift() : a[0];
  const [status, body] = a || [404, { title: 'Not Found', detail: `no fake answer for ${method} ${path}` }];
  return new Response(status === 204 ? null : JSON.stringify(body), { status });
});

const actions = await import('../../../app/static/js/actions.js');
const { api } = await import('../../../app/static/js/api.js');
const { getKey, setKeyPrompt } = await import('../../../app/static/js/key.js');
const { onReport } = await import('../../../app/static/js/report.js');
const { loadState } = await import('../../../app/static/js/sync.js');
const {
  beginMapLoad, reindex, selectAgv, setClosure, setMap, setSnapshot, setTime, state, subscribe,
  toggleDelay, toggleProgress,
} = await import('../../../app/static/js/store.js');

const GRID = {
  id: 'g', kind: 'grid', node_count: 4, arc_count: 3, rows: 2, cols: 2, spacing: 1,
  vehicle: { speed: 1, rotation_time: 0, clearance: 0.5 },
  nodes: [{ id: 1, x: 0, y: 1 }, { id: 2, x: 1, y: 1 }, { id: 3, x: 0, y: 0 }, { id: 4, x: 1, y: 0 }],
  arcs: [{ from: 1, to: 2, length: 1, two_way: true }, { from: 1, to: 3, length: 1, two_way: true },
    { from: 2, to: 4, length: 1, two_way: true }],
  blocked_nodes: [],
};
const M = 'v1/maps/g';

/** A route of `agv` through `nodes`, a second a step from `t0`. */
function route(agv, nodes, t0 = 0) {
  const steps = nodes.map((node, i) => ({ node, atime: t0 + i, dtime: i === nodes.length - 1 ? null : t0 + i, tNode: i === 0 || i === nodes.length - 1 }));
  return { agv_id: agv, start_time: t0, arrival_time: t0 + nodes.length - 1, steps, released_until: null, waiting_for: [] };
}
const windowsOf = (rt) => rt.steps.map((s, i) => ({ id: `${rt.agv_id}-${i}`, kind: 'route', node: s.node, agv_id: rt.agv_id, start: s.atime - 0.5, end: s.atime + 0.5 }));
const problem = (status, title, detail) => [status, { type: 'about:blank', title, status, detail }];

/** What the page was told, in order: reports ("report: …", "error: …") and notifications. */
let told = [];
onReport((text, error) => { told.push(`${error ? 'error' : 'report'}: ${text}`); });
subscribe((reason) => { told.push(`notify ${reason}`); });

const sent = () => requests.map((r) => `${r.method} ${r.path}`);

describe('actions', () => {
  beforeEach(() => {
    requests = []; answers = new Map(); told = []; session.clear();
    setKeyPrompt(async () => null);
    beginMapLoad('g');
    setMap(GRID);
    setTime(0);
  });

  describe('routes', () => {
    test('a committed route joins the map with the AGV it moved; their windows are re-read', async () => {
      const a = route('A', [1, 2, 4], 5);
      const p = route('P', [2, 1, 3], 5);
      answers.set(`POST ${M}/routes`, [201, { ...a, made_way: [{ ...p, reason: 'make_way', for_agv: 'A' }] }]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: windowsOf(a) }]);
      answers.set(`GET ${M}/reservations?agv_id=P`, [200, { items: windowsOf(p) }]);
      selectAgv('A');
      const body = { agv_id: 'A', goal: 4, start: 1, start_heading: 'E', dry_run: false };
      const r = await actions.planRoute(body);
      assert.equal(r.ok, true);
      assert.deepEqual(sent(), [`POST ${M}/routes`, `GET ${M}/reservations?agv_id=A`, `GET ${M}/reservations?agv_id=P`]);
      assert.deepEqual(requests[0].body, body);
      assert.deepEqual([...state.routes.keys()].sort(), ['A', 'P']);
      assert.equal(state.routes.get('A').made_way, undefined);
      assert.equal(state.windows.ofAgv('P').length, 3);
      assert.equal(state.selAgv, null);
      // The first route on the map: the slider jumps to its start.
      assert.deepEqual(told, ['notify action', 'report: Route committed for A — moved 1 AGV out of the way: P', 'notify time']);
      reindex();
      assert.equal(state.time, 5);
    });

    test('a dry run is the preview: nothing joins the map, nothing is re-read', async () => {
      const a = route('A', [1, 2]);
      answers.set(`POST ${M}/routes`, [200, a]);
      const r = await actions.planRoute({ agv_id: 'A', goal: 2, dry_run: true });
      assert.equal(r.ok, true);
      assert.equal(state.preview.agv_id, 'A');
      assert.equal(state.routes.size, 0);
      assert.deepEqual(sent(), [`POST ${M}/routes`]);
      assert.deepEqual(told, ['notify preview']);
    });

    test('a refused route request is returned for the form to show, not reported', async () => {
      answers.set(`POST ${M}/routes`, [422, { type: 'https://agv-planner/problems/no-route', title: 'No route', detail: 'goal closed' }]);
      const r = await actions.planRoute({ agv_id: 'A', goal: 2, dry_run: false });
      assert.equal(r.ok, false);
      assert.equal(r.status, 422);
      assert.equal(r.problem.detail, 'goal closed');
      assert.deepEqual(told, []);
    });

    test('release: the route and its windows go, the selection too', async () => {
      const a = route('A', [1, 2]);
      setSnapshot([a], windowsOf(a));
      selectAgv('A');
      answers.set(`DELETE ${M}/routes/A`, [204, null]);
      assert.equal(await actions.releaseRoute('A'), true);
      assert.equal(state.routes.size, 0);
      assert.equal(state.windows.size, 0);
      assert.equal(state.selAgv, null);
      assert.deepEqual(told, ['report: Released the route of A', 'notify action']);
    });

    test('a refused release changes nothing and says why', async () => {
      const a = route('A', [1, 2]);
      setSnapshot([a], windowsOf(a));
      answers.set(`DELETE ${M}/routes/A`, problem(409, 'Conflict', 'it is on its way'));
      assert.equal(await actions.releaseRoute('A'), false);
      assert.equal(state.routes.size, 1);
      assert.deepEqual(told, ['error: Release A: 409 Conflict — it is on its way']);
    });

    test('remove an idle AGV; its id is escaped in the path', async () => {
      setSnapshot([], [{ id: 'i1', kind: 'idle', node: 1, agv_id: 'A/1', start: 0, end: null }]);
      answers.set(`DELETE ${M}/agvs/A%2F1`, [204, null]);
      assert.equal(await actions.removeAgv('A/1'), true);
      assert.equal(state.windows.size, 0);
      assert.deepEqual(told, ['report: Removed A/1', 'notify action']);
    });
  });

  describe('reports from the floor', () => {
    test('progress to a step: on a confirmed map with the slider time; its windows re-read', async () => {
      setMap({ ...GRID, execution: 'confirmed' });
      const a = route('A', [1, 2, 4]);
      setSnapshot([a], windowsOf(a));
      reindex();
      setTime(1.5);
      toggleProgress('A');
      answers.set(`POST ${M}/agvs/A/progress`, [200, { released: 1 }]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: windowsOf(a).slice(1) }]);
      assert.equal(await actions.reportProgress('A', 1), true);
      assert.deepEqual(requests[0].body, { node: 2, step: 1, time: 1.5 });
      assert.equal(state.progressOpen, null);
      assert.equal(state.windows.ofAgv('A').length, 2);
      assert.deepEqual(told, ['report: A reached node 2: 1 window released', 'notify action']);
    });

    test('progress at the slider time; an AGV without a route sends nothing', async () => {
      const a = route('A', [1, 2, 4]);
      setSnapshot([a], windowsOf(a));
      reindex();
      setTime(2);
      answers.set(`POST ${M}/agvs/A/progress`, [200, {}]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: [] }]);
      assert.equal(await actions.reportProgress('A', null), true);
      assert.deepEqual(requests[0].body, { time: 2 });
      assert.equal(told[0], 'report: A reached 2.00 s');
      requests = [];
      assert.equal(await actions.reportProgress('B', 0), false);
      assert.deepEqual(requests, []);
    });

    test('a breakdown: its route from the answer, the routes re-timed behind it re-read', async () => {
      const a = route('A', [1, 2]); const b = route('B', [3, 1, 2], 1);
      setSnapshot([a, b], [...windowsOf(a), ...windowsOf(b)]);
      toggleDelay('A');
      const blocked = { ...a, blocked: { step: 0 } };
      const retimedB = { ...b, arrival_time: 99 };
      answers.set(`POST ${M}/agvs/A/delay`, [200, { node: 1, route: blocked, retimed: ['A', 'B'] }]);
      answers.set(`GET ${M}/routes/B`, [200, retimedB]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: windowsOf(a) }]);
      answers.set(`GET ${M}/reservations?agv_id=B`, [200, { items: windowsOf(b) }]);
      assert.equal(await actions.reportDelay('A', null), true);
      assert.deepEqual(requests[0].body, { until: null });
      assert.deepEqual(sent().slice(1), [`GET ${M}/routes/B`, `GET ${M}/reservations?agv_id=A`, `GET ${M}/reservations?agv_id=B`]);
      assert.deepEqual(state.routes.get('A').blocked, { step: 0 });
      assert.equal(state.routes.get('B').arrival_time, 99);
      assert.equal(state.delayOpen, null);
      assert.deepEqual(told, ['report: A broke down at node 1', 'notify action']);
    });

    test('a delay until a time says whom it re-timed', async () => {
      const a = route('A', [1, 2]);
      setSnapshot([a], windowsOf(a));
      answers.set(`POST ${M}/agvs/A/delay`, [200, { node: 1, route: a, retimed: ['A', 'B'] }]);
      answers.set(`GET ${M}/routes/B`, [200, route('B', [3, 1])]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: [] }]);
      answers.set(`GET ${M}/reservations?agv_id=B`, [200, { items: [] }]);
      await actions.reportDelay('A', 12);
      assert.deepEqual(requests[0].body, { until: 12 });
      assert.equal(told[0], 'report: A cannot leave node 1 before 12.00 s: re-timed B');
    });

    test('movable flips what the page knows of the AGV from the answer', async () => {
      answers.set(`PATCH ${M}/agvs/P`, [200, { agv_id: 'P', state: 'idle', node: 2, movable: true }]);
      assert.equal(await actions.toggleMovable('P'), true);
      assert.deepEqual(requests[0].body, { movable: true });
      assert.equal(state.movable.has('P'), true);
      answers.set(`PATCH ${M}/agvs/P`, problem(404, 'Not Found', 'no AGV P'));
      assert.equal(await actions.toggleMovable('P'), false);
      assert.deepEqual(requests[1].body, { movable: false });
      assert.equal(state.movable.has('P'), true);
      assert.deepEqual(told, ['report: P is movable: the service may move it out of the way', 'notify action', 'error: Movable P: 404 Not Found — no AGV P']);
    });
  });

  describe('holds and closures', () => {
    test('a hold: the node as the map names it (a number here), the window from the answer', async () => {
      const w = { id: 'h1', kind: 'hold', node: 2, agv_id: 'forklift', start: 3, end: null, state: 'active' };
      answers.set(`POST ${M}/reservations`, [201, w]);
      assert.equal(await actions.addHold('2', 'forklift', 3, null), true);
      assert.deepEqual(requests[0].body, { agv_id: 'forklift', node: 2, start: 3, end: null });
      assert.deepEqual(state.windows.atNode('2').map((x) => x.id), ['h1']);
      assert.deepEqual(told, ['report: forklift holds node 2 from 3.00 s to no end', 'notify action']);
    });

    test('removing a hold; a refusal keeps it', async () => {
      setSnapshot([], [{ id: 'h1', kind: 'hold', node: 2, agv_id: 'f', start: 0, end: null }]);
      answers.set(`DELETE ${M}/reservations/h1`, [[409, { title: 'Conflict' }], [204, null]]);
      assert.equal(await actions.removeHold('h1'), false);
      assert.equal(state.windows.size, 1);
      assert.equal(await actions.removeHold('h1'), true);
      assert.equal(state.windows.size, 0);
      assert.deepEqual(told, ['error: Remove hold: 409 Conflict', 'notify action']);
    });

    test('closing a node: its windows and the routes it met are re-read; pending says whom it waits for', async () => {
      const c = { id: 'c1', nodes: [2], lanes: [], start: 0, end: null, reason: '', state: 'pending', affected: ['A'], waiting_for: [{ agv_id: 'A' }], replanned: [] };
      answers.set(`POST ${M}/closures`, [201, c]);
      answers.set(`GET ${M}/reservations?agv_id=c1`, [200, { items: [{ id: 'r1', kind: 'closure', node: 2, agv_id: 'c1', start: 0, end: null }] }]);
      answers.set(`GET ${M}/reservations?agv_id=A`, [200, { items: [] }]);
      answers.set(`GET ${M}/routes/A`, [200, route('A', [1, 3])]);
      const body = { nodes: [2], lanes: [], end: null, reason: '', replan: false };
      assert.equal(await actions.addClosure(body), true);
      assert.deepEqual(requests[0].body, body);
      assert.deepEqual(sent().slice(1).sort(), [`GET ${M}/reservations?agv_id=A`, `GET ${M}/reservations?agv_id=c1`, `GET ${M}/routes/A`]);
      assert.equal(state.closures.get('c1').state, 'pending');
      assert.equal(state.windows.atNode('2').length, 1);
      assert.ok(state.routes.has('A'));
      assert.deepEqual(told, ['report: Closed node 2 (c1, pending: waits for A to leave)', 'notify action']);
    });

    test('a refused closure is reported with what it would close', async () => {
      answers.set(`POST ${M}/closures`, problem(422, 'Unprocessable Entity', 'node 999 is not on the map'));
      assert.equal(await actions.addClosure({ nodes: [999], lanes: [] }), false);
      assert.deepEqual(told, ['error: Close node 999: 422 Unprocessable Entity — node 999 is not on the map']);
    });

    test('reopening: gone with its windows; one gone already (404) is gone here too', async () => {
      setClosure({ id: 'c1', nodes: [], lanes: [[1, 2]] });
      setSnapshot([], [{ id: 'r1', kind: 'closure', node: 1, agv_id: 'c1', start: 0, end: null }]);
      answers.set(`DELETE ${M}/closures/c1`, problem(404, 'Not Found'));
      assert.equal(await actions.reopenClosure('c1'), true);
      assert.equal(state.closures.size, 0);
      assert.equal(state.windows.size, 0);
      answers.set(`DELETE ${M}/closures/c2`, problem(403, 'Forbidden'));
      assert.equal(await actions.reopenClosure('c2'), false);
      assert.deepEqual(told, ['report: Reopened lane 1–2 (c1)', 'notify action', 'error: Reopen c2: 403 Forbidden']);
    });
  });
});

describe('under the controller', () => {
  beforeEach(() => { requests = []; answers = new Map(); told = []; session.clear(); beginMapLoad('g'); });

  test('api.js asks the wired prompt for a key on a 401, keeps it and tries again with it', async () => {
    /** @type {string[]} */ const asked = [];
    setKeyPrompt(async (why) => { asked.push(why); return 'k1'; });
    answers.set(`GET ${M}/routes`, [[401, { title: 'Unauthorized' }], [200, { items: [] }]]);
    const r = await api('GET', `${M}/routes`);
    assert.equal(r.ok, true);
    assert.deepEqual(requests.map((x) => x.auth), [undefined, 'Bearer k1']);
    assert.equal(getKey(), 'k1');
    assert.deepEqual(asked, ['This service needs an API key for its /v1 endpoints. Enter a key to continue.']);
  });

  test('a refused key is forgotten; a cancelled prompt gives the refusal back', async () => {
    session.set('agv-planner.api-key', 'old');
    setKeyPrompt(async () => null);
    answers.set(`GET ${M}/routes`, [403, { title: 'Forbidden', detail: 'unknown key' }]);
    const r = await api('GET', `${M}/routes`);
    assert.equal(r.ok, false);
    assert.equal(r.status, 403);
    assert.equal(getKey(), '');
    assert.deepEqual(requests.map((x) => x.auth), ['Bearer old']);
  });

  test('sync.js reports a snapshot it cannot read, and changes nothing', async () => {
    answers.set(`GET ${M}/routes`, [200, { items: [route('A', [1, 2])] }]);
    answers.set(`GET ${M}/reservations`, [200, { items: [] }]);
    answers.set(`GET ${M}/closures`, problem(500, 'Internal Server Error'));
    answers.set(`GET ${M}/agvs`, [200, { items: [] }]);
    assert.equal(await loadState(), false);
    assert.equal(state.routes.size, 0);
    assert.deepEqual(told, ['error: Could not load the map state: 500 Internal Server Error']);
  });
});
