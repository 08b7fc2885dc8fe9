// What the web view draws a map from (app/static/js/geometry.js): the map resource's
// nodes and arcs with their lengths, nothing recomputed from a grid's rows and columns.
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import {
  arcLength, buildGeometry, cellXY, nearestNode, nodeXY, parseNode, pickAt, segmentDistance,
} from '../../../app/static/js/geometry.js';

const GRID = {
  id: 'g', kind: 'grid', node_count: 5, arc_count: 7, rows: 2, cols: 3, spacing: 2,
  vehicle: { speed: 1 },
  nodes: [{ id: 1, x: 0, y: 2 }, { id: 2, x: 2, y: 2 }, { id: 3, x: 4, y: 2 }, { id: 4, x: 0, y: 0 }, { id: 6, x: 4, y: 0 }],
  arcs: [{ from: 1, to: 2, length: 2, two_way: true }, { from: 2, to: 3, length: 2, two_way: true },
    { from: 1, to: 4, length: 2, two_way: true }, { from: 6, to: 3, length: 2.5, two_way: false }],
  blocked_nodes: [5],
};

describe('buildGeometry', () => {
  const g = buildGeometry(GRID);

  test('nodes where the resource puts them, by id', () => {
    assert.deepEqual(g.ids, [1, 2, 3, 4, 6]);
    assert.deepEqual(nodeXY(g, 6), [4, -0]);
    assert.deepEqual(nodeXY(g, '2'), [2, -2]); // drawn with y down
    assert.equal(nodeXY(g, 5), null); // blocked: not a node
  });

  test('one lane per pair of nodes, with the ways it may be driven', () => {
    const lanes = g.lanes.map((l) => `${g.ids[l.a]}-${g.ids[l.b]}:${l.fwd ? 'f' : ''}${l.back ? 'b' : ''}`);
    assert.deepEqual(lanes.sort(), ['1-2:fb', '1-4:fb', '2-3:fb', '3-6:b']);
  });

  test("arcs' lengths both ways on a two-way lane, one way on a one-way lane", () => {
    assert.equal(arcLength(g, 1, 2), 2);
    assert.equal(arcLength(g, 2, 1), 2);
    assert.equal(arcLength(g, 6, 3), 2.5);
    assert.equal(arcLength(g, 3, 6), undefined);
    assert.equal(arcLength(g, 1, 3), undefined);
  });

  test('a grid: the spacing is the drawing unit, the box holds every cell', () => {
    assert.equal(g.U, 2);
    assert.deepEqual(g.grid, { rows: 2, cols: 3, spacing: 2, blocked: [5] });
    assert.deepEqual(cellXY(g.grid, 5), [2, 0]); // the blocked cell, drawn as such
    assert.deepEqual(g.bbox, { x: -1.4, y: -4, w: 6.8, h: 5.4 });
  });

  test('a graph: the typical lane length is the unit', () => {
    const graph = buildGeometry({ id: 'x', kind: 'graph', node_count: 3, arc_count: 2, vehicle: { speed: 1 },
      nodes: [{ id: 'a', x: 0, y: 0 }, { id: 'b', x: 3, y: 4 }, { id: 'c', x: 3, y: 14 }],
      arcs: [{ from: 'a', to: 'b', length: 5, two_way: true }, { from: 'b', to: 'c', length: 12, two_way: true },
        { from: 'a', to: 'c', length: 20, two_way: false }] });
    assert.equal(graph.U, 10); // the median of 5, 10 and ~14.3 (straight lines)
    assert.equal(graph.grid, null);
    assert.equal(arcLength(graph, 'b', 'c'), 12); // the map's, not the straight 10
  });

  test('no nodes in the resource (asked without geometry): nothing to draw', () => {
    assert.equal(buildGeometry({ ...GRID, nodes: null, arcs: null }), null);
  });

  test('clicks find the nearest node within 0.6 of a lane', () => {
    assert.equal(g.ids[nearestNode(g, 3.9, -0.3)], 6);
    assert.equal(nearestNode(g, 2, 0), null); // the blocked cell: 2 from any node
    assert.equal(nearestNode(null, 0, 0), null);
  });

  test('typed node ids: the map\'s own, else numbers for digits', () => {
    assert.equal(parseNode(g, ' 3 '), 3);
    assert.equal(parseNode(g, '99'), 99);
    assert.equal(parseNode(g, 'dock'), 'dock');
    const named = buildGeometry({ ...GRID, nodes: [{ id: '007', x: 0, y: 0 }], arcs: [] });
    assert.equal(parseNode(named, '007'), '007');
  });
});

describe('picking a lane by a click', () => {
  test('segmentDistance: to the nearest point of the segment, ends included', () => {
    assert.equal(segmentDistance(1, 1, 0, 0, 2, 0), 1); // above the middle
    assert.equal(segmentDistance(-3, 4, 0, 0, 2, 0), 5); // beyond the start: to the end point
    assert.equal(segmentDistance(5, 4, 0, 0, 2, 0), 5); // beyond the end
    assert.equal(segmentDistance(1, 0, 0, 0, 2, 0), 0); // on it
    assert.ok(Math.abs(segmentDistance(0, 2, 0, 0, 2, 2) - Math.SQRT2) < 1e-12); // a diagonal
    assert.equal(segmentDistance(3, 4, 0, 0, 0, 0), 5); // a segment of no length: a point
  });

  // GRID: nodes 1 (0,2), 2 (2,2), 3 (4,2), 4 (0,0), 6 (4,0), drawn at (x, -y); U = 2.
  const g = buildGeometry(GRID);
  const laneIds = (hit) => [g.ids[hit.lane.a], g.ids[hit.lane.b]];

  test('near a node: the node; along a lane: the lane', () => {
    assert.deepEqual(pickAt(g, 2.3, -2.2), { node: 1 }); // node 2 (index 1), 0.36 away (0.28 U = 0.56)
    assert.deepEqual(laneIds(pickAt(g, 1, -2.3)), [1, 2]); // the middle of 1–2, a little off it
    assert.deepEqual(laneIds(pickAt(g, 3.2, -1.6)), [2, 3]);
    assert.deepEqual(laneIds(pickAt(g, 0.2, -0.9)), [1, 4]); // the vertical lane
    assert.deepEqual(laneIds(pickAt(g, 4.1, -1)), [3, 6]); // a one-way lane too
  });

  test('too far from every node and lane: nothing', () => {
    assert.equal(pickAt(g, 2, -1), null); // the middle of a cell: 1 from lane 1–2 (0.25 U = 0.5)
    assert.equal(pickAt(g, 2, 0), null); // the blocked cell
    assert.equal(pickAt(null, 0, 0), null);
  });

  test('a node wins over the lanes that meet there', () => {
    assert.deepEqual(pickAt(g, 0.3, -1.8), { node: 0 }); // node 1, beside lanes 1–2 and 1–4
  });
});
