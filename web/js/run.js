// A run's page (#run?id=N): its config, live progress, metrics, trajectories, goal trials and checkpoints.

import { frameUrl, get, post, query } from "./api.js";
import { metricSeries, TrainingChart } from "./charts.js";
import { duration, element, runLabel, runTimes, toast } from "./ui.js";

/** The page of one run; it follows the event stream while it is shown. */
export class RunPage {
  constructor() {
    this.run = null;
    this.runId = null;
    this.metrics = new TrainingChart(document.getElementById("run-metrics"), "alan.runMetrics");
    this.pending = null;
    setInterval(() => this.tick(), 1000);
  }

  active() {
    return document.getElementById("page-run").classList.contains("active");
  }

  async show() {
    this.runId = Number(new URLSearchParams(location.hash.split("?")[1] || "").get("id"));
    await this.load();
  }

  async load() {
    if (!this.runId) return;
    try {
      this.run = await get(`/runs/${this.runId}`);
    } catch (caught) {
      document.getElementById("run-title").textContent = `Run #${this.runId}: ${caught.message}`;
      return;
    }
    this.renderHeader();
    document.getElementById("run-config").textContent = JSON.stringify(this.run.config, null, 2);
    this.renderRobots();
    await Promise.all([this.loadMetrics(), this.loadTrajectories(), this.loadTrials(), this.loadCheckpoints()]);
  }

  onEvent(event) {
    const data = event.data || {};
    if (!this.active() || !this.run || data.run_id !== this.run.id) return;
    if (event.type === "progress" && data.fraction != null && data.kind === "trajectory") {
      this.run.progress = data.fraction;
      document.getElementById("run-progress").value = data.fraction;
    }
    if (event.type === "job" || data.kind === "trajectory") {
      clearTimeout(this.pending);
      this.pending = setTimeout(() => this.load(), 500);
    }
  }

  renderHeader() {
    const run = this.run;
    document.getElementById("run-title").textContent = runLabel(run);
    const status = document.getElementById("run-status");
    status.textContent = run.status;
    status.className = `status-${run.status}`;
    status.title = run.error || "";
    document.getElementById("run-progress").value = run.progress;
    document.getElementById("run-counts").textContent =
      `${run.trajectory_count} / ${run.total_trajectories} trajectories · oracle successes ${run.success_count} · ` +
      `human successes ${run.human_success_count} (${run.labelled_count} labelled) · preset ${run.preset}` +
      (run.operator ? ` · created by ${run.operator}` : "");
    const actions = [];
    if (["queued", "created"].includes(run.status)) actions.push(["start", "start"]);
    if (run.status === "running") actions.push(["stop", "stop"]);
    if (["stopped", "interrupted", "failed"].includes(run.status)) actions.push(["resume", "resume"]);
    document.getElementById("run-actions").replaceChildren(
      ...actions.map(([action, text]) => element("button", { type: "button", class: "small", onclick: () => this.act(action) }, text)),
    );
    this.tick();
  }

  renderRobots() {
    // A fleet run's robots (alan explore --robots N): what each stored, and the newest weights it acted with.
    const robots = this.run.robot_counts || [];
    document.getElementById("run-robots-card").hidden = robots.length === 0;
    document.querySelector("#run-robots tbody").replaceChildren(...robots.map((robot) => element("tr", { "data-robot": robot.robot },
      element("td", {}, String(robot.robot)),
      element("td", { class: "trajectories" }, String(robot.trajectories)),
      element("td", {}, robot.weights_version === null ? "–" : String(robot.weights_version)))));
  }

  tick() {
    if (!this.run || !this.active()) return;
    const times = runTimes(this.run);
    document.getElementById("run-elapsed").textContent = duration(times.elapsed);
    document.getElementById("run-eta").textContent = this.run.status === "running" ? duration(times.eta) : "–";
  }

  async act(action) {
    try {
      await post(`/runs/${this.run.id}/${action}`);
      toast(`Run #${this.run.id}: ${action}`);
    } catch (caught) {
      toast(`Run #${this.run.id}: ${caught.message}`);
    }
    await this.load();
  }

  async loadMetrics() {
    const [points, runs] = await Promise.all([get(`/metrics/runs/${this.run.id}`), get("/runs")]);
    this.metrics.render([this.run], new Map([[this.run.id, metricSeries(points)]]), runs);
  }

  async loadTrajectories() {
    const page = await get(`/trajectories${query({ run_id: this.run.id, limit: 1000 })}`);
    document.getElementById("run-trajectory-count").textContent = `${page.total}`;
    const cards = page.items.map((trajectory) => {
      const mine = trajectory.my_label ? ` · you ${trajectory.my_label.success ? "✓" : "✗"}` : "";
      return element(
        "figure",
        { "data-trajectory": trajectory.id, class: "clickable", title: `trajectory ${trajectory.id}`,
          onclick: () => { location.hash = `#label?run=${this.run.id}&trajectory=${trajectory.id}`; } },
        element("div", { class: "pair" },
          element("img", { src: frameUrl(trajectory.id, 0), alt: `trajectory ${trajectory.id} first frame`, loading: "lazy" }),
          element("img", { src: frameUrl(trajectory.id, trajectory.length), alt: `trajectory ${trajectory.id} last frame`, loading: "lazy" })),
        element("figcaption", {},
          `#${trajectory.index} ${trajectory.phase} · oracle ${trajectory.success ? "✓" : "✗"} · ${trajectory.labels} label${trajectory.labels === 1 ? "" : "s"}${mine}`),
      );
    });
    document.getElementById("run-trajectory-grid").replaceChildren(...cards);
  }

  async loadTrials() {
    const trials = await get(`/reach${query({ run_id: this.run.id })}`);
    const verdict = (t) => [t.oracle_success === null ? null : `oracle ${t.oracle_success ? "✓" : "✗"}`,
      t.human_success === null ? null : `human ${t.human_success ? "✓" : "✗"}`].filter(Boolean).join(" · ") || "unscored";
    const rows = trials.map((trial) => element("tr", { "data-trial": trial.id },
      element("td", {}, element("a", { href: "#goals" }, `#${trial.goal_id}`)),
      element("td", {}, String(trial.trial + 1)),
      element("td", {}, verdict(trial)),
      element("td", {}, trial.distance === null ? "–" : trial.distance.toFixed(3)),
      element("td", {}, trial.trajectory_id === null ? "–" : String(trial.trajectory_id))));
    document.querySelector("#run-trials tbody").replaceChildren(...rows);
    document.getElementById("run-no-trials").hidden = trials.length > 0;
  }

  async loadCheckpoints() {
    const checkpoints = await get(`/runs/${this.run.id}/checkpoints`);
    const rows = checkpoints.map((checkpoint) => element("tr", {},
      element("td", {}, String(checkpoint.step)),
      element("td", {}, new Date(checkpoint.created_at).toLocaleString()),
      element("td", {}, element("code", {}, checkpoint.path))));
    document.querySelector("#run-checkpoints tbody").replaceChildren(...rows);
    document.getElementById("run-no-checkpoints").hidden = checkpoints.length > 0;
  }
}
