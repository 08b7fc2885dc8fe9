// @ts-check
/* report — what the modules under the views have to tell the user: an action done, a
 * refusal, a map gone. They report here and main.js hands it to the toast, so api, sync,
 * live and the controller (actions.js) import no view. */

import { refusalText } from './format.js';

/** @typedef {import('./types.js').ApiResult} ApiResult */
/** @typedef {(text: string, error: boolean) => void} Sink */

/** Until main.js wires the toast in (and in `node --test`), reports go nowhere. */
let sink = /** @type {Sink} */ (() => {});

/** Where reports go.  @param {Sink} fn */
export function onReport(fn) { sink = fn; }

/** @param {string} text @param {boolean} [error] */
export function report(text, error = false) { sink(text, error); }

/** A refused request, in words: what was asked, and the service's problem.
 *  @param {string} what @param {ApiResult} r */
export function reportRefusal(what, r) { sink(refusalText(what, r), true); }
