// @ts-check
/* probe — what the browser test reads from the page: the redraw times (in all, per reason,
 * per phase), the events received, the time from an event to its paint, and whether the
 * page has loaded. Set on `window`, as the test reads them there. */

/**
 * @typedef {object} Probe
 * @property {{ count: number, log: object[], byReason: Record<string, number>, phases?: Record<string, number> }} __redraws
 * @property {number | null} __lastRedrawMs
 * @property {number} [__lastEventRedrawMs]
 * @property {number} [__lastEventToPaintMs]
 * @property {{ count: number, lastId: string | null, log: { id: string, type: string }[] }} __events
 * @property {boolean} __ready
 */

export const probe = /** @type {Probe} */ (/** @type {unknown} */ (window));
probe.__redraws = { count: 0, log: [], byReason: {} };
probe.__lastRedrawMs = null;
probe.__events = { count: 0, lastId: null, log: [] };
probe.__ready = false;
