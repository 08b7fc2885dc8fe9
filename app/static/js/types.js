// @ts-check
/* types — the shapes the page works with, as JSDoc typedefs for `// @ts-check` (no code).
 * Resources are the REST contract's (v1); see openapi/openapi.json for every field. */

/** @typedef {string | number} NodeId */

/**
 * One step of a route: the vehicle is at `node` from `atime` to `dtime` (null at the goal);
 * `tNode` when it stops there.
 * @typedef {{ node: NodeId, atime: number, dtime?: number | null, tNode?: boolean,
 *   heading_in?: string | number | null, heading_out?: string | number | null }} Step
 */

/**
 * Whom or what a route waits for (a route's `waiting_for`, `blocked.by`, a hold's
 * `waiting_for`).
 * @typedef {{ agv_id?: string, hold_id?: string | number, closure_id?: string | number,
 *   node?: NodeId, lane?: NodeId[] }} Wait
 */

/**
 * A route resource. `reason`: why it was planned — a route request, a re-plan, or
 * `make_way`: an idle AGV moved out of the way of `for_agv`'s request (maps with
 * `idle_agvs: make_way`).
 * @typedef {{ agv_id: string, start_time: number, arrival_time: number, steps: Step[],
 *   start_heading?: string | number | null, released_until?: number | null,
 *   waiting_for?: Wait[], blocked?: { step: number, by?: Wait | null } | null,
 *   cancelled?: boolean, stats?: Record<string, any>,
 *   reason?: 'request' | 'replan' | 'make_way' | string, for_agv?: string | null }} Route
 */

/**
 * A route request's answer (`POST …/routes`): the route, and the make-way routes committed
 * with it (each also announced by its own `route.committed` event).
 * @typedef {Route & { made_way?: Route[] }} RouteCommitted
 */

/**
 * An AGV resource (`GET …/agvs`): idle at `node`, or routed and bound to its goal `node`.
 * `movable`: the service may move it out of another's way while it stands idle.
 * @typedef {{ agv_id: string, state: 'idle' | 'routed' | string, node: NodeId,
 *   since?: number | null, movable?: boolean }} Agv
 */

/**
 * A reserved time window at a node: of a route, a hold, an idle AGV, or a closure (then
 * `agv_id` is the closure's id). `start`/`end` null mean open.
 * @typedef {{ id: string, kind: 'route' | 'hold' | 'idle' | 'closure' | string, node: NodeId,
 *   agv_id: string, start?: number | null, end?: number | null, atime?: number | null,
 *   dtime?: number | null, tNode?: boolean, state?: string, waiting_for?: Wait[] }} TimeWindow
 */

/**
 * A closure (`v1/maps/{id}/closures`): nodes and lanes closed from `start` to `end` (null:
 * open-ended); `pending` while AGVs still in them (`waiting_for`) have to leave, `active`
 * then. `affected`: the AGVs whose routes met it; `replanned`: those planned anew.
 * @typedef {{ id: string, nodes: NodeId[], lanes: NodeId[][], start?: number | null,
 *   end?: number | null, reason?: string, state?: 'active' | 'pending' | string,
 *   affected?: string[], waiting_for?: Wait[], replanned?: string[] }} Closure
 */

/**
 * The vehicle profile of a map. Missing acceleration/deceleration mean instant.
 * @typedef {{ speed: number, acceleration?: number | null, deceleration?: number | null,
 *   rotation_time?: number, clearance?: number, length?: number }} Vehicle
 */

/**
 * A map resource as `GET v1/maps/{id}?include=geometry` answers it.
 * @typedef {{ id: string, kind: 'grid' | 'graph', node_count: number, arc_count: number,
 *   rows?: number | null, cols?: number | null, spacing?: number | null, vehicle: Vehicle,
 *   execution?: string, idle_agvs?: 'hold' | 'make_way' | string, no_parking?: NodeId[],
 *   make_way_depth?: number, make_way_timeout?: number,
 *   nodes?: { id: NodeId, x: number, y: number }[] | null,
 *   arcs?: { from: NodeId, to: NodeId, length: number, two_way: boolean }[] | null,
 *   blocked_nodes?: number[] | null }} MapResource
 */

/**
 * A lane between nodes `a` < `b` (indexes), drivable a→b (`fwd`) and/or b→a (`back`).
 * @typedef {{ a: number, b: number, fwd: boolean, back: boolean }} Lane
 */

/**
 * What the page draws a map from (built by geometry.js from the map resource). Node
 * coordinates are map units with y up; the SVG draws at (x, -y).
 * @typedef {{ ids: NodeId[], xs: number[], ys: number[], byKey: Map<string, number>,
 *   lanes: Lane[], arcLengths: Map<string, number>, U: number,
 *   grid: null | { rows: number, cols: number, spacing: number, blocked: number[] },
 *   bbox: Box }} Geometry
 */

/** A rectangle in SVG units (a viewBox).  @typedef {{ x: number, y: number, w: number, h: number }} Box */

/**
 * What every view reads on a redraw, derived from the routes and windows.
 * @typedef {{ idle: Map<string, TimeWindow>, holds: TimeWindow[], holdsBy: Map<string, number>,
 *   rows: string[], agvs: string[] }} Index
 */

/**
 * The answer of an API call: the body, or the problem (RFC 9457) of a refusal; status 0
 * when the request did not reach the service.
 * @typedef {{ ok: boolean, status: number, data?: any, problem?: any }} ApiResult
 */

/**
 * The page's state (store.js owns it, and is the only module that changes it).
 * @typedef {object} State
 * @property {MapResource[]} maps the maps the service holds (without geometry)
 * @property {string | null} mapId the map shown
 * @property {MapResource | null} map its resource, with geometry
 * @property {Geometry | null} geo what it is drawn from; null when it has no nodes
 * @property {Map<string, Route>} routes agv_id → route
 * @property {Set<string>} movable the AGVs the service may move out of the way (`movable`)
 * @property {import('./windows.js').WindowStore} windows reservation id → window, indexed
 * @property {import('./closures.js').ClosureStore} closures closure id → closure, indexed by node and lane
 * @property {Index | null} idx derived from routes and windows by reindex()
 * @property {number} time the time shown (the slider's)
 * @property {number} t0 the start of the slider's span
 * @property {number} t1 its end
 * @property {boolean} playing
 * @property {number} speed playback speed, map seconds per second
 * @property {string | null} selNode node key (String(id)) of the node panel
 * @property {string | null} selAgv the highlighted AGV
 * @property {string | null} progressOpen the AGV row whose "progress" controls are open
 * @property {string | null} delayOpen the AGV row whose "delay" controls are open
 * @property {Route | null} preview a dry-run route
 * @property {'start' | 'goal' | null} pick which form field a click on the map fills
 * @property {boolean} closing "Close" mode: a click on a node or lane closes it
 * @property {number | null} lastEventId of this map's stream
 * @property {number} loadSeq counts map loads: an answer for an older load is dropped
 * @property {Box | null} view the map's viewBox (pan and zoom)
 * @property {Map<string, string | number>} askedHeadings "agv|start_time" → the heading
 *   this page asked for (older route resources do not carry their start heading)
 */

export {};
