// Playback of a trajectory's frames: every frame preloaded, a scrubber, an SVG play/pause button.

import { icon } from "./ui.js";

const PLAY_INTERVAL_MS = 200;

/** Plays frames 0..length into one <img>; ``urlOf(t)`` names frame t. ``onStep(t)`` hears every seek. */
export class FramePlayer {
  constructor({ image, scrubber, stepLabel, button, onStep = () => {} }) {
    Object.assign(this, { image, scrubber, stepLabel, button, onStep });
    this.length = 0;
    this.step = 0;
    this.timer = null;
    this.urlOf = null;
    this.cache = [];
    this.button.replaceChildren(icon("play", "play"));
    this.button.addEventListener("click", () => this.toggle());
    this.scrubber.addEventListener("input", () => this.seek(Number(this.scrubber.value)));
  }

  /** A new trajectory: preloads its frames (so playback never waits on the network) and shows frame ``start``. */
  load(length, urlOf, start = 0) {
    this.pause();
    this.length = length;
    this.urlOf = urlOf;
    this.cache = Array.from({ length: length + 1 }, (_, t) => {
      const preload = new Image();
      preload.src = urlOf(t);
      return preload;
    });
    this.scrubber.max = String(length);
    this.seek(start);
  }

  /** Frame URLs changed (another view of the same trajectory): reload them, keep the step. */
  reload(urlOf) {
    this.load(this.length, urlOf, this.step);
  }

  seek(step) {
    if (!this.urlOf) return;
    this.step = Math.max(0, Math.min(this.length, step));
    this.scrubber.value = String(this.step);
    this.stepLabel.textContent = `${this.step} / ${this.length}`;
    this.image.src = this.urlOf(this.step);
    this.onStep(this.step);
  }

  toggle() {
    if (this.timer) {
      this.pause();
      return;
    }
    if (!this.urlOf) return;
    if (this.step >= this.length) this.seek(0);
    this.button.replaceChildren(icon("pause", "pause"));
    this.button.classList.add("playing");
    this.timer = setInterval(() => {
      if (this.step >= this.length) this.pause();
      else this.seek(this.step + 1);
    }, PLAY_INTERVAL_MS);
  }

  pause() {
    clearInterval(this.timer);
    this.timer = null;
    this.button.replaceChildren(icon("play", "play"));
    this.button.classList.remove("playing");
  }
}
