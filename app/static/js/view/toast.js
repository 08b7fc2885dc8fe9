// @ts-check
/* view/toast — a short message at the bottom of the page: a few seconds, longer for errors.
 * What the controller and the sync report (report.js) comes here: main.js wires it. */

import { $ } from './dom.js';

/** @type {ReturnType<typeof setTimeout> | undefined} */
let toastTimer;

/** @param {string} msg @param {boolean} [err] */
export function toast(msg, err = false) {
  const el = $('#toast');
  el.textContent = msg;
  el.className = `toast${err ? ' toast--err' : ''}`;
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.hidden = true; }, err ? 6000 : 3000);
}
