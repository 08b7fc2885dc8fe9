// The web view's state (app/static/js/store.js): loading a map, the events of its stream
// and what each asks the page to re-read, the derived indexes, selection and time.
import assert from 'node:assert/strict';
import { beforeEach, describe, test } from 'node:test';

import {
  applyEvent, beginMapLoad, dropAgv, dropClosure, notify, reindex, replaceWindowsOf, selectNode,
  setAgv, setClosing, setClosure, setCommitted, setMap, setPreview, setRoute, setSnapshot, setTime,
  state, subscribe, toggleDelay, toggleProgress,
} from '../../../app/static/js/store.js';

/** A 2 × 3 grid as `GET v1/maps/{id}?include=geometry` answers it (node 5 blocked). */
const GRID = {
  id: 'g', kind: 'grid', node_count: 5, arc_count: 8, rows: 2, cols: 3, spacing: 1,
  vehicle: { speed: 1, acceleration: null, deceleration: null, rotation_time: 0, clearance: 0.5 },
  nodes: [{ id: 1, x: 0, y: 1 }, { id: 2, x: 1, y: 1 }, { id: 3, x: 2, y: 1 }, { id: 4, x: 0, y: 0 }, { id: 6, x: 2, y: 0 }],
  arcs: [{ from: 1, to: 2, length: 1, two_way: true }, { from: 2, to: 3, length: 1, two_way: true },
    { from: 1, to: 4, length: 1, two_way: true }, { from: 3, to: 6, length: 1, two_way: false }],
  blocked_nodes: [5],
};

/** A route of AGV `agv` through `nodes`, a second a step from `t0`. */
function route(agv, nodes, t0 = 0) {
  const steps = nodes.map((node, i) => ({ node, atime: t0 + i, dtime: i === nodes.length - 1 ? null : t0 + i,
    tNode: i === 0 || i === nodes.length - 1 }));
  return { agv_id: agv, start_time: t0, arrival_time: t0 + nodes.length - 1, steps, released_until: null, waiting_for: [] };
}

/** Its windows: one per step. */
const windowsOf = (rt) => rt.steps.map((s, i) => ({ id: `${rt.agv_id}-${i}`, kind: 'route', node: s.node,
  agv_id: rt.agv_id, start: s.atime - 0.5, end: s.atime + 0.5, atime: s.atime, dtime: s.dtime, tNode: s.tNode }));

const idle = (agv, node, start = 0) => ({ id: `idle-${agv}`, kind: 'idle', node, agv_id: agv, start, end: null });
const hold = (id, holder, node, start, end) => ({ id, kind: 'hold', node, agv_id: holder, start, end, state: 'active' });
/** A closure resource, and the window it holds at a closed node (its id as the holder). */
const closure = (id, nodes, lanes = [], state = 'active', extra = {}) => ({ id, nodes, lanes, start: 12, end: null,
  reason: 'spill', state, affected: [], waiting_for: [], replanned: [], ...extra });
const closedAt = (cid, node, start = 12, end = null) => ({ id: `r-${cid}-${node}`, kind: 'closure', node, agv_id: cid, start, end });

// The store is one per page (a module's state): every test starts from a fresh map.
describe('store', () => {
  beforeEach(() => {
    beginMapLoad('g');
    setMap(GRID);
  });

  describe('loading a map', () => {
    test('a new map forgets the last one: routes, windows, selection, event id', () => {
      const a = route('AGV1', [1, 2, 3]);
      setSnapshot([a], windowsOf(a));
      selectNode('2');
      toggleProgress('AGV1');
      const before = state.loadSeq;
      const seq = beginMapLoad('other');
      assert.equal(seq, before + 1);
      assert.equal(state.loadSeq, seq);
      assert.equal(state.mapId, 'other');
      assert.equal(state.routes.size, 0);
      assert.equal(state.windows.size, 0);
      assert.equal(state.selNode, null);
      assert.equal(state.progressOpen, null);
      assert.equal(state.lastEventId, null);
    });

    test('its geometry comes from the resource', () => {
      assert.equal(state.geo.ids.length, 5);
      assert.deepEqual(state.geo.grid, { rows: 2, cols: 3, spacing: 1, blocked: [5] });
    });

    test('a snapshot replaces routes and windows', () => {
      const a = route('AGV1', [1, 2, 3]);
      setSnapshot([a], windowsOf(a));
      const b = route('AGV2', [4, 1]);
      setSnapshot([b], windowsOf(b));
      assert.deepEqual([...state.routes.keys()], ['AGV2']);
      assert.deepEqual(state.windows.ofAgv('AGV1'), []);
      assert.equal(state.windows.ofAgv('AGV2').length, 2);
    });
  });

  describe('events', () => {
    beforeEach(() => {
      const a = route('AGV1', [1, 2, 3]);
      setSnapshot([a], [...windowsOf(a), hold('h1', 'crew', 6, 0, 5)]);
    });

    test('route.committed: the route now, its windows re-read', () => {
      const b = route('AGV2', [4, 1, 2], 3);
      assert.deepEqual(applyEvent('route.committed', b), { agvs: ['AGV2'], full: false });
      assert.equal(state.routes.get('AGV2'), b);
    });

    test('route.retimed and route.blocked replace the route', () => {
      const later = { ...route('AGV1', [1, 2, 3], 5), blocked: { step: 1, by: { agv_id: 'X', node: 2 } } };
      assert.deepEqual(applyEvent('route.retimed', later), { agvs: ['AGV1'], full: false });
      assert.equal(state.routes.get('AGV1'), later);
      const blocked = { ...later, released_until: 0 };
      assert.deepEqual(applyEvent('route.blocked', blocked), { agvs: ['AGV1'], full: false });
      assert.equal(state.routes.get('AGV1').released_until, 0);
    });

    test('route.released and agv.idle: the route goes, its windows stay until re-read', () => {
      assert.deepEqual(applyEvent('route.released', { agv_id: 'AGV1' }), { agvs: ['AGV1'], full: false });
      assert.equal(state.routes.has('AGV1'), false);
      assert.equal(state.windows.ofAgv('AGV1').length, 3);
      setRoute(route('AGV1', [1, 2]));
      assert.deepEqual(applyEvent('agv.idle', { agv_id: 'AGV1', node: 2 }), { agvs: ['AGV1'], full: false });
      assert.equal(state.routes.has('AGV1'), false);
    });

    test('agv.removed: route and windows go, nothing to re-read', () => {
      assert.deepEqual(applyEvent('agv.removed', { agv_id: 'AGV1' }), { agvs: [], full: false });
      assert.equal(state.routes.has('AGV1'), false);
      assert.deepEqual(state.windows.ofAgv('AGV1'), []);
      assert.equal(state.windows.size, 1); // the crew's hold
    });

    test('progress: the windows behind were released, re-read them', () => {
      const before = state.routes.get('AGV1');
      assert.deepEqual(applyEvent('progress', { agv_id: 'AGV1', node: 2, released: 1 }), { agvs: ['AGV1'], full: false });
      assert.equal(state.routes.get('AGV1'), before);
    });

    test('route.advanced: a new route object with the release and the waits', () => {
      const before = state.routes.get('AGV1');
      const waits = [{ agv_id: 'AGV2', node: 3 }];
      assert.deepEqual(applyEvent('route.advanced', { agv_id: 'AGV1', released_until: 1, waiting_for: waits }),
        { agvs: [], full: false });
      const after = state.routes.get('AGV1');
      assert.notEqual(after, before); // the keyed route layer rebuilds it
      assert.equal(after.released_until, 1);
      assert.deepEqual(after.waiting_for, waits);
      assert.equal(after.steps, before.steps);
      applyEvent('route.advanced', { agv_id: 'AGV1', released_until: 2 });
      assert.deepEqual(state.routes.get('AGV1').waiting_for, []);
      // Of a route the page does not know: nothing.
      applyEvent('route.advanced', { agv_id: 'NOBODY', released_until: 2 });
      assert.equal(state.routes.has('NOBODY'), false);
    });

    test('hold.added, hold.active and hold.removed change the windows in place', () => {
      const pending = { ...hold('h2', 'forklift-3', 2, 30, 40), state: 'pending', waiting_for: [{ agv_id: 'AGV1' }] };
      assert.deepEqual(applyEvent('hold.added', pending), { agvs: [], full: false });
      assert.equal(state.windows.get('h2').state, 'pending');
      assert.deepEqual(applyEvent('hold.active', { ...pending, waiting_for: undefined }), { agvs: [], full: false });
      assert.equal(state.windows.get('h2').state, 'active');
      assert.deepEqual(state.windows.get('h2').waiting_for, []);
      assert.equal(state.windows.atNode('2').filter((w) => w.id === 'h2').length, 1); // replaced, not added
      assert.deepEqual(applyEvent('hold.removed', { id: 'h2' }), { agvs: [], full: false });
      assert.equal(state.windows.get('h2'), undefined);
    });

    test('hold events without an id, reset, and kinds the page does not know: re-read everything', () => {
      for (const type of ['hold.added', 'hold.active', 'hold.removed']) {
        assert.deepEqual(applyEvent(type, { agv_id: 'crew' }), { agvs: [], full: true }, type);
      }
      assert.deepEqual(applyEvent('reset', null), { agvs: [], full: true });
      assert.deepEqual(applyEvent('lane.painted', { id: 1 }), { agvs: [], full: true });
      assert.equal(state.windows.size, 4); // nothing applied
    });
  });

  describe('derived indexes', () => {
    test('AGVs listed with routes and idle ones, in natural order; holds by holder', () => {
      const a = route('AGV10', [1, 2]); const b = route('AGV2', [3, 6]);
      setSnapshot([a, b], [...windowsOf(a), ...windowsOf(b), idle('AGV1', 4),
        hold('h1', 'crew', 4, 0, 5), hold('h2', 'crew', 6, 10, null)]);
      const idx = reindex();
      assert.equal(state.idx, idx);
      assert.deepEqual(idx.agvs, ['AGV1', 'AGV2', 'AGV10']);
      assert.deepEqual([...idx.idle.keys()], ['AGV1']);
      assert.deepEqual(idx.holds.map((w) => w.id).sort(), ['h1', 'h2']);
      assert.equal(idx.holdsBy.get('crew'), 2);
    });

    test('Gantt rows: the nodes with windows and the selected node, in map order', () => {
      const a = route('AGV1', [3, 2]);
      setSnapshot([a], [...windowsOf(a), hold('h1', 'crew', 6, 0, 5)]);
      assert.deepEqual(reindex().rows, ['2', '3', '6']);
      selectNode('1');
      assert.deepEqual(reindex().rows, ['1', '2', '3', '6']);
      selectNode('99'); // not on the map: last
      assert.deepEqual(reindex().rows, ['2', '3', '6', '99']);
      selectNode(null);
      dropAgv('AGV1');
      assert.deepEqual(reindex().rows, ['6']);
    });

    test("the slider's span: every finite bound and route time, with a margin", () => {
      const a = route('AGV1', [1, 2, 3], 10); // 10 .. 12, windows 9.5 .. 12.5
      setSnapshot([a], [...windowsOf(a), hold('h1', 'crew', 6, null, null)]);
      reindex();
      // From 9.5 to 12.5: a span of 3, 2 % before and 6 % after.
      assert.ok(Math.abs(state.t0 - (9.5 - 0.06)) < 1e-9, String(state.t0));
      assert.ok(Math.abs(state.t1 - (12.5 + 0.18)) < 1e-9, String(state.t1));
      // A dry run counts too.
      setPreview(route('AGV9', [4, 1], 20));
      reindex();
      assert.ok(state.t1 > 21);
      setPreview(null);
    });

    test('nothing held: a span of 0 to 10; too short a span: at least 1 s', () => {
      setSnapshot([], []);
      reindex();
      assert.ok(Math.abs(state.t0 - -0.2) < 1e-9 && Math.abs(state.t1 - 10.6) < 1e-9, `${state.t0} ${state.t1}`);
      setSnapshot([], [hold('h1', 'crew', 1, 5, 5)]);
      reindex();
      assert.ok(Math.abs(state.t1 - state.t0 - 1.08) < 1e-9);
    });

    test('the time stays inside the span', () => {
      const a = route('AGV1', [1, 2, 3], 10);
      setSnapshot([a], windowsOf(a));
      reindex();
      setTime(100);
      assert.equal(state.time, state.t1);
      setTime(-5);
      assert.equal(state.time, state.t0);
      setTime(11);
      assert.equal(state.time, 11);
      // A span that shrinks takes the time with it.
      setTime(state.t1);
      setSnapshot([route('AGV1', [1, 2], 0)], []);
      reindex();
      assert.equal(state.time, state.t1);
    });
  });

  describe('closures', () => {
    test('loaded with the snapshot, replaced by the next one; a snapshot without them keeps them', () => {
      setSnapshot([], [closedAt('c-1', 2)], [closure('c-1', [2]), closure('c-2', [], [[1, 2]], 'pending')]);
      assert.deepEqual([...state.closures.values()].map((c) => c.id), ['c-1', 'c-2']);
      assert.deepEqual(state.closures.atLane(2, 1).map((c) => c.id), ['c-2']);
      setSnapshot([], [], [closure('c-3', [4])]);
      assert.deepEqual([...state.closures.values()].map((c) => c.id), ['c-3']);
      setSnapshot([], []); // the closures could not be read: the page keeps what it knew
      assert.equal(state.closures.size, 1);
    });

    test('a new map forgets them, and the close mode stays as the operator set it', () => {
      setClosure(closure('c-1', [2]));
      setClosing(true);
      beginMapLoad('other');
      assert.equal(state.closures.size, 0);
      assert.equal(state.closing, true);
      setClosing(false);
      assert.equal(state.closing, false);
    });

    test('closure.added: the closure now, its windows (held under its id) re-read', () => {
      const c = closure('c-1', [2], [[1, 4]], 'pending', { affected: ['AGV1'], waiting_for: [{ node: 2, agv_id: 'AGV1' }] });
      assert.deepEqual(applyEvent('closure.added', c), { agvs: ['c-1'], full: false });
      assert.equal(state.closures.get('c-1').state, 'pending');
      assert.deepEqual(state.closures.atNode(2).map((x) => x.id), ['c-1']);
      assert.deepEqual(state.closures.atLane(4, 1).map((x) => x.id), ['c-1']);
    });

    test('closure.active: the same closure, active, still indexed once', () => {
      applyEvent('closure.added', closure('c-1', [2], [], 'pending'));
      assert.deepEqual(applyEvent('closure.active', { ...closure('c-1', [2]), state: undefined }), { agvs: ['c-1'], full: false });
      assert.equal(state.closures.size, 1);
      assert.equal(state.closures.get('c-1').state, 'active');
      assert.equal(state.closures.atNode(2).length, 1);
    });

    test('closure.removed: the closure goes with its windows, nothing to re-read', () => {
      const a = route('AGV1', [1, 2, 3]);
      setSnapshot([a], [...windowsOf(a), closedAt('c-1', 6), closedAt('c-1', 4)], [closure('c-1', [6, 4])]);
      assert.deepEqual(applyEvent('closure.removed', { id: 'c-1' }), { agvs: [], full: false });
      assert.equal(state.closures.size, 0);
      assert.deepEqual(state.windows.ofAgv('c-1'), []);
      assert.equal(state.windows.size, 3); // the route's stay
      assert.deepEqual(state.closures.atNode(6), []);
      // Of a closure the page does not know: nothing breaks.
      assert.deepEqual(applyEvent('closure.removed', { id: 'c-9' }), { agvs: [], full: false });
    });

    test('closure events without an id: re-read everything', () => {
      for (const type of ['closure.added', 'closure.active', 'closure.removed']) {
        assert.deepEqual(applyEvent(type, { nodes: [2] }), { agvs: [], full: true }, type);
      }
      assert.equal(state.closures.size, 0);
    });

    test('windows of kind closure: on their node, in the span, neither holds nor AGVs', () => {
      const a = route('AGV1', [1, 2], 0);
      setSnapshot([a], [...windowsOf(a), closedAt('c-1', 6, 30, 50)], [closure('c-1', [6])]);
      const idx = reindex();
      assert.deepEqual(idx.rows, ['1', '2', '6']); // a Gantt row for the closed node
      assert.deepEqual(state.windows.atNode('6').map((w) => w.kind), ['closure']);
      assert.deepEqual(idx.holds, []);
      assert.equal(idx.holdsBy.has('c-1'), false);
      assert.deepEqual(idx.agvs, ['AGV1']);
      assert.ok(state.t1 > 50, String(state.t1)); // the slider reaches its end
      dropClosure('c-1');
      assert.deepEqual(reindex().rows, ['1', '2']);
    });
  });

  describe('the rest of the state', () => {
    test("an AGV row's controls open and close", () => {
      toggleProgress('AGV1');
      assert.equal(state.progressOpen, 'AGV1');
      toggleProgress('AGV1');
      assert.equal(state.progressOpen, null);
      toggleDelay('AGV1');
      toggleDelay('AGV2');
      assert.equal(state.delayOpen, 'AGV2');
      toggleDelay(null);
      assert.equal(state.delayOpen, null);
    });

    test("re-read windows replace an AGV's, and only its", () => {
      const a = route('AGV1', [1, 2, 3]); const b = route('AGV2', [4, 1]);
      setSnapshot([a, b], [...windowsOf(a), ...windowsOf(b)]);
      replaceWindowsOf('AGV1', [windowsOf(a)[2]]);
      assert.deepEqual(state.windows.ofAgv('AGV1').map((w) => w.node), [3]);
      assert.equal(state.windows.ofAgv('AGV2').length, 2);
      assert.deepEqual(state.windows.atNode('1').map((w) => w.agv_id), ['AGV2']);
    });

    test('subscribers hear every notification until they unsubscribe', () => {
      const heard = [];
      const stop = subscribe((reason) => heard.push(reason));
      notify('event');
      notify('time');
      stop();
      notify('action');
      assert.deepEqual(heard, ['event', 'time']);
    });
  });

  describe('idle AGVs make way', () => {
    const agv = (id, movable, st = 'idle', node = 1) => ({ agv_id: id, map_id: 'g', state: st, node, heading: null,
      since: 0, reservation_id: `idle-${id}`, movable });
    /** P's make-way route, out of the way of A's request. */
    const makeWay = (agv2, nodes, forAgv) => ({ ...route(agv2, nodes), reason: 'make_way', for_agv: forAgv });

    test('movable comes with the snapshot of the AGVs; a snapshot without them keeps it; a new map forgets it', () => {
      setSnapshot([], [idle('P', 3), idle('Q', 6)], [], [agv('P', true, 'idle', 3), agv('Q', false, 'idle', 6)]);
      assert.deepEqual([...state.movable], ['P']);
      setSnapshot([], [idle('P', 3)]);
      assert.deepEqual([...state.movable], ['P']);
      setSnapshot([], [], [], []);
      assert.equal(state.movable.size, 0);
      setAgv(agv('P', true));
      beginMapLoad('other');
      assert.equal(state.movable.size, 0);
    });

    test("an AGV resource (PATCH's answer) sets or clears it, for that AGV only", () => {
      setAgv(agv('P', true));
      setAgv(agv('Q', true, 'routed'));
      setAgv(agv('P', false));
      assert.deepEqual([...state.movable], ['Q']);
    });

    test('agv.idle carries the AGV: its movable with it; agv.removed forgets it', () => {
      setRoute(route('P', [1, 2]));
      assert.deepEqual(applyEvent('agv.idle', agv('P', true, 'idle', 2)), { agvs: ['P'], full: false });
      assert.equal(state.routes.has('P'), false);
      assert.equal(state.movable.has('P'), true);
      applyEvent('agv.idle', agv('P', false, 'idle', 2));
      assert.equal(state.movable.has('P'), false);
      applyEvent('agv.idle', agv('P', true, 'idle', 2));
      applyEvent('agv.removed', { agv_id: 'P' });
      assert.equal(state.movable.has('P'), false);
    });

    test("a make-way route's event: the route with its reason and for whom, its windows re-read", () => {
      const p = makeWay('P', [3, 2, 1], 'A');
      assert.deepEqual(applyEvent('route.committed', p), { agvs: ['P'], full: false });
      assert.equal(state.routes.get('P').reason, 'make_way');
      assert.equal(state.routes.get('P').for_agv, 'A');
    });

    test("a request's answer: its route and the make-way routes, as their events would; their windows to re-read", () => {
      setSnapshot([], [idle('P', 3), idle('Q', 6)], [], [agv('P', true, 'idle', 3), agv('Q', true, 'idle', 6)]);
      const q = makeWay('Q', [6, 3, 2], 'A');
      const p = makeWay('P', [3, 4], 'A');
      const a = { ...route('A', [1, 2, 3]), reason: 'request', for_agv: null, made_way: [q, p] };
      assert.deepEqual(setCommitted(a), ['A', 'Q', 'P']);
      assert.deepEqual([...state.routes.keys()].sort(), ['A', 'P', 'Q']);
      assert.equal(state.routes.get('Q'), q);
      assert.equal('made_way' in state.routes.get('A'), false); // as GET …/routes/A answers it
      assert.deepEqual(state.routes.get('A').steps, a.steps);
      // The events that follow replace them, with the same fields.
      applyEvent('route.committed', { ...p });
      assert.equal(state.routes.get('P').for_agv, 'A');
      // Nobody moved: the route alone.
      assert.deepEqual(setCommitted({ ...route('B', [4, 1]), made_way: [] }), ['B']);
      assert.deepEqual(setCommitted(route('C', [2, 3])), ['C']);
    });

    test('a make-way AGV is listed like any routed one, and stays movable', () => {
      setSnapshot([], [idle('P', 3)], [], [agv('P', true, 'idle', 3)]);
      setCommitted({ ...route('A', [1, 2, 3]), made_way: [makeWay('P', [3, 4], 'A')] });
      replaceWindowsOf('P', windowsOf(state.routes.get('P'))); // its idle window gone
      const idx = reindex();
      assert.deepEqual(idx.agvs, ['A', 'P']);
      assert.equal(idx.idle.has('P'), false);
      assert.equal(state.movable.has('P'), true);
    });
  });
});
