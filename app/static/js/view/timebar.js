// @ts-check
/* view/timebar — the time slider, its readout, and playback (play/pause, speed, the space
 * bar): the clock runs on animation frames at the chosen speed and stops at the span's end. */

import { fmtT } from '../format.js';
import { notify, setPlaying, setSpeed, setTime, state } from '../store.js';
import { $, input } from './dom.js';

/** @type {HTMLInputElement} */ let slider;

/** The slider's span and position, after a redraw changed the span. */
export function updateSlider() {
  slider.min = String(state.t0);
  slider.max = String(state.t1);
  slider.step = String((state.t1 - state.t0) / 2000);
  showTime();
}

/** The slider's position and the readout, for state.time. */
export function showTime() {
  // Not while it is being dragged to that very value (it would snap to its step).
  if (Number(slider.value) !== state.time) slider.value = String(state.time);
  $('#time-out').textContent = fmtT(state.time);
}

let lastFrame = 0;
/** @param {number} ts */
function frame(ts) {
  if (!state.playing) return;
  const dt = lastFrame ? (ts - lastFrame) / 1000 : 0;
  lastFrame = ts;
  const next = state.time + dt * state.speed;
  setTime(next);
  notify('time');
  if (next >= state.t1) { play(false); return; }
  requestAnimationFrame(frame);
}

/** Start or stop the clock. Playing from the span's end starts over.  @param {boolean} on */
export function play(on) {
  setPlaying(on);
  const button = $('#play');
  button.setAttribute('aria-label', on ? 'Pause' : 'Play');
  button.classList.toggle('playing', on);
  $('#play-icon').setAttribute('d', on ? 'M4 2.5h3v11H4zM9 2.5h3v11H9z' : 'M4 2.5v11l9-5.5z');
  if (on) {
    if (state.time >= state.t1 - 1e-9) { setTime(state.t0); notify('time'); }
    lastFrame = 0;
    requestAnimationFrame(frame);
  }
  notify('playing');
}

export function initTimebar() {
  slider = input('#slider');
  slider.addEventListener('input', () => { setTime(Number(slider.value)); notify('time'); });
  $('#speed').addEventListener('change', (e) => { setSpeed(Number(/** @type {HTMLSelectElement} */ (e.target).value)); });
  $('#play').addEventListener('click', () => play(!state.playing));
}
