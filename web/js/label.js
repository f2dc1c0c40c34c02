// The labelling page: a queue of trajectories, playback with a scrubber, keyboard labels saved at once.

import { frameUrl, get, overlayUrl, put, query } from "./api.js";
import { element, runLabel, toast } from "./ui.js";

const PLAY_INTERVAL_MS = 250;

/** The labelling queue and player; the keys work whenever this page is shown. */
export class LabelPage {
  constructor() {
    this.queue = [];
    this.runs = new Map();
    this.current = -1;
    this.step = 0;
    this.timer = null;
    this.runSelect = document.getElementById("label-run");
    this.unlabelled = document.getElementById("label-unlabelled");
    this.blind = document.getElementById("label-blind");
    this.list = document.getElementById("label-queue");
    this.frame = document.getElementById("player-frame");
    this.scrubber = document.getElementById("player-scrubber");
    this.overlay = document.getElementById("player-overlay");
    this.blind.checked = localStorage.getItem("alan.blind") === "1";
    for (const control of [this.runSelect, this.unlabelled]) control.addEventListener("change", () => this.loadQueue());
    this.blind.addEventListener("change", () => {
      localStorage.setItem("alan.blind", this.blind.checked ? "1" : "0");
      for (const option of this.runSelect.options) {
        const run = this.runs.get(Number(option.value));
        if (run) option.textContent = runLabel(run, this.blind.checked);
      }
      this.renderQueue();
      this.renderTitle();
    });
    this.scrubber.addEventListener("input", () => this.seek(Number(this.scrubber.value)));
    this.overlay.addEventListener("change", () => this.seek(this.step));
    document.getElementById("player-play").addEventListener("click", () => this.togglePlay());
    document.getElementById("label-success").addEventListener("click", () => this.label(true));
    document.getElementById("label-failure").addEventListener("click", () => this.label(false));
    document.addEventListener("keydown", (event) => this.onKey(event));
  }

  async show() {
    const runs = await get("/runs");
    this.runs = new Map(runs.map((run) => [run.id, run]));
    const chosen = this.runSelect.value;
    this.runSelect.replaceChildren(
      new Option("all runs", ""),
      ...runs.map((run) => new Option(runLabel(run, this.blind.checked), String(run.id))),
    );
    this.runSelect.value = chosen;
    await Promise.all([this.loadQueue(), this.loadCounts()]);
  }

  onEvent(event) {
    const active = document.getElementById("page-label").classList.contains("active");
    if (active && event.type === "progress" && event.data.kind === "trajectory" && this.current < 0) this.loadQueue();
  }

  async loadQueue() {
    const params = { run_id: this.runSelect.value, limit: 500 };
    if (this.unlabelled.checked) params.labelled = false;
    const page = await get(`/trajectories${query(params)}`);
    this.queue = Array.isArray(page) ? page : page.items;
    this.renderQueue();
    if (this.queue.length) this.open(0);
    else {
      this.current = -1;
      this.renderTitle();
    }
  }

  async loadCounts() {
    const stats = await get("/labels/agreement");
    const rows = (stats.labellers || []).map((entry) =>
      element(
        "tr",
        {},
        element("td", {}, entry.labeller),
        element("td", { class: "count" }, String(entry.labels)),
        element("td", {}, String(entry.successes)),
        element("td", {}, entry.oracle_agreement == null ? "–" : `${Math.round(entry.oracle_agreement * 100)} %`),
      ),
    );
    document.querySelector("#label-counts tbody").replaceChildren(...rows);
  }

  describe(trajectory) {
    const run = this.runs.get(trajectory.run_id);
    const runText = run ? runLabel(run, this.blind.checked) : `run #${trajectory.run_id}`;
    return `trajectory ${trajectory.id} · ${runText} · #${trajectory.index}`;
  }

  renderQueue() {
    const items = this.queue.map((trajectory, position) => {
      const mine = trajectory.my_label;
      const classes = [position === this.current ? "current" : "", mine ? `labelled-${mine.success}` : ""];
      return element(
        "li",
        { class: classes.join(" "), "data-trajectory": trajectory.id, onclick: () => this.open(position) },
        this.describe(trajectory),
      );
    });
    this.list.replaceChildren(...items);
  }

  renderTitle() {
    const title = document.getElementById("player-title");
    const current = document.getElementById("label-current");
    const trajectory = this.queue[this.current];
    if (!trajectory) {
      title.textContent = "No trajectory to label";
      current.textContent = "";
      return;
    }
    title.textContent = this.describe(trajectory);
    const mine = trajectory.my_label;
    current.textContent = mine ? `your label: ${mine.success ? "success" : "no success"}` : "not labelled by you";
  }

  open(position) {
    if (position < 0 || position >= this.queue.length) return;
    this.pause();
    this.current = position;
    const trajectory = this.queue[position];
    this.scrubber.max = String(trajectory.length);
    this.renderQueue();
    this.renderTitle();
    this.seek(0);
    this.list.children[position].scrollIntoView({ block: "nearest" });
  }

  seek(step) {
    const trajectory = this.queue[this.current];
    if (!trajectory) return;
    this.step = Math.max(0, Math.min(trajectory.length, step));
    this.scrubber.value = String(this.step);
    document.getElementById("player-step").textContent = `${this.step} / ${trajectory.length}`;
    this.frame.src = this.overlay.checked ? overlayUrl(trajectory.id, this.step) : frameUrl(trajectory.id, this.step);
  }

  togglePlay() {
    if (this.timer) {
      this.pause();
      return;
    }
    const trajectory = this.queue[this.current];
    if (!trajectory) return;
    if (this.step >= trajectory.length) this.seek(0);
    document.getElementById("player-play").textContent = "⏸";
    this.timer = setInterval(() => {
      if (this.step >= trajectory.length) this.pause();
      else this.seek(this.step + 1);
    }, PLAY_INTERVAL_MS);
  }

  pause() {
    clearInterval(this.timer);
    this.timer = null;
    document.getElementById("player-play").textContent = "▶";
  }

  async label(success) {
    const trajectory = this.queue[this.current];
    if (!trajectory) return;
    try {
      const saved = await put(`/trajectories/${trajectory.id}/label`, { success });
      trajectory.my_label = saved;
      toast(`Saved: trajectory ${trajectory.id} ${success ? "success" : "no success"}`);
      this.renderQueue();
      this.renderTitle();
      this.loadCounts();
      this.open(this.current + 1);
    } catch (caught) {
      toast(`Not saved: ${caught.message}`);
    }
  }

  onKey(event) {
    if (!document.getElementById("page-label").classList.contains("active")) return;
    if (event.target.matches("input[type=text], input:not([type]), textarea, select")) return;
    const actions = {
      s: () => this.label(true),
      f: () => this.label(false),
      ArrowLeft: () => this.seek(this.step - 1),
      ArrowRight: () => this.seek(this.step + 1),
      j: () => this.open(this.current + 1),
      ArrowDown: () => this.open(this.current + 1),
      k: () => this.open(this.current - 1),
      ArrowUp: () => this.open(this.current - 1),
      " ": () => this.togglePlay(),
    };
    const action = actions[event.key.length === 1 ? event.key.toLowerCase() : event.key];
    if (!action) return;
    event.preventDefault();
    action();
  }
}
