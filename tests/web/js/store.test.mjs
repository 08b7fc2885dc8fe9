// The web view's state (app/static/js/store.js): loading a map, the events of its stream
// and what each asks the page to re-read, the derived indexes, selection and time.
import assert from 'node:assert/strict';
import { beforeEach, describe, test } from 'node:test';

import {
  applyEvent, beginMapLoad, dropAgv, notify, reindex, replaceWindowsOf, selectNode, setMap,
  setPreview, setRoute, setSnapshot, setTime, state, subscribe, toggleDelay, toggleProgress,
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
});
