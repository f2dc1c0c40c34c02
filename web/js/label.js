// The labelling page: a queue of trajectories, re-rendered playback with a thumbnail timeline, the first and
// last frames, the change heat map, keyboard labels with a note saved at once.

import { frameUrl, get, heatUrl, put, query, renderUrl } from "./api.js";
import { FramePlayer } from "./player.js";
import { blindAliases, element, runLabel, toast } from "./ui.js";

const RUN_KEY = "alan.labelRun";

/** The labelling queue and player; the keys work whenever this page is shown. */
export class LabelPage {
  constructor() {
    this.queue = [];
    this.runs = new Map();
    this.aliases = new Map();
    this.current = -1;
    this.runSelect = document.getElementById("label-run");
    this.unlabelled = document.getElementById("label-unlabelled");
    this.blind = document.getElementById("label-blind");
    this.list = document.getElementById("label-queue");
    this.overlay = document.getElementById("player-overlay");
    this.policy = document.getElementById("player-policy");
    this.note = document.getElementById("label-note");
    this.timeline = document.getElementById("player-timeline");
    this.player = new FramePlayer({
      image: document.getElementById("player-frame"),
      scrubber: document.getElementById("player-scrubber"),
      stepLabel: document.getElementById("player-step"),
      button: document.getElementById("player-play"),
      onStep: (t) => this.markTimeline(t),
    });
    this.blind.checked = localStorage.getItem("alan.blind") === "1";
    this.runSelect.addEventListener("change", () => {
      localStorage.setItem(RUN_KEY, this.runSelect.value);
      this.loadQueue();
    });
    this.unlabelled.addEventListener("change", () => this.loadQueue());
    this.blind.addEventListener("change", () => {
      localStorage.setItem("alan.blind", this.blind.checked ? "1" : "0");
      this.fillRuns();
      this.renderQueue();
      this.renderTitle();
    });
    for (const control of [this.overlay, this.policy]) control.addEventListener("change", () => this.player.reload(this.urlOf()));
    document.getElementById("label-success").addEventListener("click", () => this.label(true));
    document.getElementById("label-failure").addEventListener("click", () => this.label(false));
    document.addEventListener("keydown", (event) => this.onKey(event));
  }

  async show() {
    const runs = await get("/runs");
    this.runs = new Map(runs.map((run) => [run.id, run]));
    this.aliases = blindAliases(runs);
    const wanted = new URLSearchParams(location.hash.split("?")[1] || "");
    this.fillRuns(wanted.get("run") ?? localStorage.getItem(RUN_KEY) ?? "");
    this.wantedTrajectory = wanted.get("trajectory") ? Number(wanted.get("trajectory")) : null;
    if (this.wantedTrajectory !== null) this.unlabelled.checked = false;
    await Promise.all([this.loadQueue(), this.loadCounts()]);
  }

  /** The run <select>, named blind or not, keeping (or setting) the chosen run. */
  fillRuns(chosen = this.runSelect.value) {
    const runs = [...this.runs.values()];
    if (this.blind.checked) runs.sort((a, b) => this.aliases.get(a.id).localeCompare(this.aliases.get(b.id)));
    this.runSelect.replaceChildren(
      new Option("all runs", ""),
      ...runs.map((run) => new Option(runLabel(run, this.blind.checked, this.aliases.get(run.id)), String(run.id))),
    );
    this.runSelect.value = this.runs.has(Number(chosen)) ? String(chosen) : "";
  }

  onEvent(event) {
    const active = document.getElementById("page-label").classList.contains("active");
    if (!active || event.type !== "progress" || event.data.kind !== "trajectory") return;
    if (this.current < 0) this.loadQueue();
    else this.loadLeft();
  }

  async loadQueue() {
    const params = { run_id: this.runSelect.value, limit: 500 };
    if (this.unlabelled.checked) params.labelled = false;
    const page = await get(`/trajectories${query(params)}`);
    this.queue = page.items;
    this.renderQueue();
    this.loadLeft();
    const wanted = this.queue.findIndex((trajectory) => trajectory.id === this.wantedTrajectory);
    this.wantedTrajectory = null;
    if (this.queue.length) this.open(Math.max(0, wanted));
    else {
      this.current = -1;
      this.renderTitle();
    }
  }

  /** How many trajectories (of the chosen run) the operator has not labelled yet. */
  async loadLeft() {
    const [left, all] = await Promise.all([
      get(`/trajectories${query({ run_id: this.runSelect.value, labelled: false, limit: 1 })}`),
      get(`/trajectories${query({ run_id: this.runSelect.value, limit: 1 })}`),
    ]);
    document.getElementById("label-left").textContent =
      left.total ? `${left.total} of ${all.total} left to label` : `All ${all.total} labelled`;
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
    if (this.blind.checked) return `${run ? runLabel(run, true, this.aliases.get(run.id)) : "run ?"} · #${trajectory.index}`;
    const runText = run ? runLabel(run) : `run #${trajectory.run_id}`;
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

  /** Frame t of the open trajectory as the player shows it: re-rendered (with the heat map) or the policy's. */
  urlOf() {
    const trajectory = this.queue[this.current];
    if (this.policy.checked) return (t) => frameUrl(trajectory.id, t);
    return this.overlay.checked ? (t) => heatUrl(trajectory.id, t) : (t) => renderUrl(trajectory.id, t);
  }

  open(position) {
    if (position < 0 || position >= this.queue.length) return;
    this.current = position;
    const trajectory = this.queue[position];
    this.renderQueue();
    this.renderTitle();
    this.note.value = trajectory.my_label?.note || "";
    document.getElementById("player-frame").classList.toggle("policy", this.policy.checked);
    this.player.load(trajectory.length, this.urlOf(), 0);
    document.getElementById("player-first").src = renderUrl(trajectory.id, 0);
    document.getElementById("player-last").src = renderUrl(trajectory.id, trajectory.length);
    document.getElementById("player-last-caption").textContent = `last (t = ${trajectory.length})`;
    this.timeline.replaceChildren(
      ...Array.from({ length: trajectory.length + 1 }, (_, t) =>
        element("img", { src: frameUrl(trajectory.id, t), alt: `t = ${t}`, title: `t = ${t}`, "data-step": t,
          onclick: () => this.player.seek(t) })),
    );
    this.markTimeline(0);
    this.list.children[position].scrollIntoView({ block: "nearest" });
  }

  markTimeline(t) {
    for (const thumb of this.timeline.children) thumb.classList.toggle("current", Number(thumb.dataset.step) === t);
  }

  async label(success) {
    const trajectory = this.queue[this.current];
    if (!trajectory) return;
    try {
      const saved = await put(`/trajectories/${trajectory.id}/label`, { success, note: this.note.value.trim() });
      trajectory.my_label = saved;
      toast(`Saved: trajectory ${trajectory.id} ${success ? "success" : "no success"}${saved.note ? " with a note" : ""}`);
      this.renderQueue();
      this.renderTitle();
      this.loadCounts();
      this.loadLeft();
      this.open(this.current + 1);
    } catch (caught) {
      toast(`Not saved: ${caught.message}`);
    }
  }

  onKey(event) {
    if (!document.getElementById("page-label").classList.contains("active")) return;
    if (event.target.matches("input[type=text], input[type=password], input:not([type]), textarea, select")) return;
    const actions = {
      s: () => this.label(true),
      f: () => this.label(false),
      ArrowLeft: () => this.player.seek(this.player.step - 1),
      ArrowRight: () => this.player.seek(this.player.step + 1),
      j: () => this.open(this.current + 1),
      ArrowDown: () => this.open(this.current + 1),
      k: () => this.open(this.current - 1),
      ArrowUp: () => this.open(this.current - 1),
      " ": () => this.player.toggle(),
    };
    const action = actions[event.key.length === 1 ? event.key.toLowerCase() : event.key];
    if (!action) return;
    event.preventDefault();
    action();
  }
}
