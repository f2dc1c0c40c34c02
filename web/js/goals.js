// The goals page: upload or capture a goal image, launch goal reaching and follow it, Table I, and each
// trial beside its goal, played back and scored by hand.

import { frameUrl, get, goalImageUrl, post, put, query, renderUrl } from "./api.js";
import { FramePlayer } from "./player.js";
import { bindKitchenTarget, element, methodNames, runLabel, toast } from "./ui.js";

const ENDED = new Set(["finished", "failed", "stopped", "interrupted"]);

/** Where a trial came from, from its stored goal info: the exploration trajectory its retrieval replayed (with that
 * trajectory's phase where recorded: a seed's random phase is the same for every method), the retrieval's rank and
 * the step matched to the goal. */
export function sourceText(info) {
  const goal = info?.goal;
  if (!goal || goal.source_index === undefined) return "";
  const phase = { random: ", of the random phase (every method of its seed shares it)", explore: ", explored" }[goal.source_phase] ?? "";
  const distance = typeof goal.knn_distance === "number" ? ` · kNN distance ${goal.knn_distance.toFixed(3)}` : "";
  return `replays trajectory ${goal.source_index}${phase} · retrieval ${goal.rank + 1} · matched at step ${goal.matched_step}${distance}`;
}

/** A trial's verdicts as shown: the oracle's where the goal has one, the operator's where given, else "unscored". */
export function verdictText(trial) {
  const parts = [];
  if (trial.oracle_success !== null) parts.push(`oracle ${trial.oracle_success ? "✓" : "✗"}`);
  if (trial.human_success !== null) parts.push(`human ${trial.human_success ? "✓" : "✗"}`);
  return parts.length ? parts.join(" · ") : "unscored";
}

/** A reach job's progress event in words. */
export function reachStep(data) {
  if (data.kind === "features") return `training goal features φ: ${data.done} / ${data.total}`;
  if (data.kind === "retrieved") return `retrieved ${data.matches.length} matches`;
  if (data.kind === "trial") return `trial ${data.done} / ${data.total}${data.success === null ? "" : data.success ? " ✓" : " ✗"}`;
  if (data.kind === "finished") return `${data.done} trials done`;
  return data.message || data.kind || "";
}

/** Goal images, goal-reaching launches and their results. */
export class GoalsPage {
  constructor() {
    this.goals = [];
    this.runs = new Map();
    this.trials = [];
    this.selectedGoal = null;
    this.openTrial = null;
    this.jobs = new Map();
    this.kitchen = document.getElementById("goal-kitchen");
    this.target = document.getElementById("goal-target");
    this.error = document.getElementById("goal-error");
    bindKitchenTarget(this.kitchen, this.target);
    const upload = document.getElementById("goal-upload");
    upload.addEventListener("submit", (event) => {
      event.preventDefault();
      this.upload(event.target);
    });
    upload.addEventListener("change", () => {
      this.error.textContent = "";
    });
    document.getElementById("goal-capture").addEventListener("submit", (event) => {
      event.preventDefault();
      this.capture();
    });
    document.getElementById("reach-start").addEventListener("click", () => this.reach());
    document.getElementById("reach-success").addEventListener("click", () => this.score(this.openTrial, true));
    document.getElementById("reach-failure").addEventListener("click", () => this.score(this.openTrial, false));
    this.player = new FramePlayer({
      image: document.getElementById("reach-frame-large"),
      scrubber: document.getElementById("reach-scrubber"),
      stepLabel: document.getElementById("reach-step"),
      button: document.getElementById("reach-play"),
      onStep: (t) => {
        const last = this.player.length;
        document.getElementById("reach-frame-caption").textContent = t === last ? `final frame (t = ${t})` : `t = ${t}`;
      },
    });
    this.pendingTrials = null;
  }

  async show() {
    const runs = await get("/runs");
    this.runs = new Map(runs.map((run) => [run.id, run]));
    const chosen = new Set([...document.getElementById("reach-runs").selectedOptions].map((o) => o.value));
    document.getElementById("reach-runs").replaceChildren(
      ...runs.map((run) => {
        const option = new Option(runLabel(run), String(run.id));
        option.selected = chosen.has(option.value);
        return option;
      }),
    );
    const live = (await Promise.all(["queued", "running"].map((status) => get(`/jobs${query({ kind: "reach", status })}`)))).flat();
    for (const job of live) this.track(job.id, job.run_id, job.params.goal_id, job.status);
    await Promise.all([this.loadGoals(), this.loadTable()]);
  }

  onEvent(event) {
    const data = event.data || {};
    const reachJob = (event.type === "job" && data.kind === "reach") || (event.type === "progress" && data.job_kind === "reach");
    if (!reachJob) return;
    const job = this.track(data.job_id, data.run_id, null, event.type === "job" ? data.status : "running");
    if (event.type === "progress") {
      if (data.fraction != null) job.fraction = data.fraction;
      job.text = reachStep(data);
      if (data.kind === "trial" && job.goalId === this.selectedGoal) this.scheduleTrials();
    } else if (ENDED.has(data.status)) {
      job.fraction = data.status === "finished" ? 1 : job.fraction;
      job.text = data.status === "finished" ? "finished" : `${data.status}${data.error ? `: ${data.error}` : ""}`;
      this.loadTable();
      if (job.goalId === null || job.goalId === this.selectedGoal) this.scheduleTrials();
    }
    this.renderJobs();
  }

  /** The progress entry of a reach job, created on first sight. */
  track(jobId, runId, goalId, status) {
    if (!this.jobs.has(jobId)) this.jobs.set(jobId, { jobId, runId, goalId, fraction: 0, text: status, status });
    const job = this.jobs.get(jobId);
    job.status = status;
    if (goalId !== null && goalId !== undefined) job.goalId = goalId;
    return job;
  }

  renderJobs() {
    const rows = [...this.jobs.values()].map((job) => {
      const bar = element("progress", { max: "1" });
      bar.value = job.fraction;
      const run = this.runs.get(job.runId);
      const who = `${run ? runLabel(run) : `run #${job.runId}`}${job.goalId ? ` → goal #${job.goalId}` : ""}`;
      return element("div", { class: `reach-job status-${job.status}`, "data-job": job.jobId },
        element("span", {}, who), bar, element("span", { class: "reach-step" }, job.text || ""));
    });
    document.getElementById("reach-progress").replaceChildren(...rows);
  }

  scheduleTrials() {
    clearTimeout(this.pendingTrials);
    this.pendingTrials = setTimeout(() => this.loadTrials(), 300);
  }

  async loadGoals() {
    this.goals = await get("/goals");
    const figures = this.goals.map((goal) =>
      element(
        "figure",
        { class: goal.id === this.selectedGoal ? "selected" : "", "data-goal": goal.id, onclick: () => this.selectGoal(goal.id) },
        element("img", { src: goalImageUrl(goal.id), alt: `goal ${goal.id}` }),
        element("figcaption", {}, `#${goal.id} ${goal.kitchen}/${goal.target} (${goal.source})`),
      ),
    );
    document.getElementById("goal-list").replaceChildren(...figures);
  }

  async selectGoal(goalId) {
    this.selectedGoal = goalId;
    this.openTrial = null;
    const goal = this.goals.find((g) => g.id === goalId);
    const judged = goal.source === "uploaded" ? "an uploaded goal: score its trials by hand" : "the simulator checks its trials";
    document.getElementById("goal-selected").textContent = `Goal #${goal.id}: ${goal.kitchen}/${goal.target} (${judged})`;
    document.getElementById("reach-view").hidden = true;
    await this.loadGoals();
    await Promise.all([this.loadTrials(), this.showGoalChange(goalId)]);
  }

  /** What φ = change compares for the goal: its change cells against a trial's start, tinted over the image. */
  async showGoalChange(goalId) {
    const figure = document.getElementById("goal-change");
    const caption = figure.querySelector("figcaption");
    figure.hidden = false;
    caption.textContent = "measuring the goal's change cells…";
    try {
      const change = await get(`/goals/${goalId}/change`);
      if (this.selectedGoal !== goalId) return;
      figure.querySelector("img").src = change.image;
      const few = change.cells < 10 ? ": few, so kNN under φ = change can hardly tell this goal from any frame that disturbed them" : "";
      caption.textContent = `φ = change compares ${change.cells} of ${change.of} cells against a trial's start${few}`;
    } catch (error) {
      if (this.selectedGoal === goalId) caption.textContent = `no change cells: ${error.message}`;
    }
  }

  async upload(form) {
    this.error.textContent = "";
    try {
      const goal = await post("/goals", new FormData(form));
      toast(`Goal #${goal.id} uploaded`);
      await this.loadGoals();
      await this.selectGoal(goal.id);
    } catch (caught) {
      this.error.textContent = caught.message;
    }
  }

  async capture() {
    this.error.textContent = "";
    try {
      const goal = await post("/goals/capture", { kitchen: this.kitchen.value, target: this.target.value });
      toast(`Goal #${goal.id} captured`);
      await this.loadGoals();
      await this.selectGoal(goal.id);
    } catch (caught) {
      this.error.textContent = caught.message;
    }
  }

  async reach() {
    const runIds = [...document.getElementById("reach-runs").selectedOptions].map((o) => Number(o.value));
    if (!this.selectedGoal || !runIds.length) {
      toast("Select a goal and at least one run.");
      return;
    }
    try {
      const [top, executions] = document.getElementById("reach-protocol").value.split("x").map(Number);
      const features = document.getElementById("reach-features").value;
      const started = await post("/reach", { goal_id: this.selectedGoal, run_ids: runIds, top_trajectories: top, executions, features });
      started.job_ids.forEach((jobId, position) => {
        const job = this.track(jobId, runIds[position], this.selectedGoal, "queued");
        job.text = "queued";
      });
      this.renderJobs();
      toast(`Goal reaching started for ${runIds.length} run(s)`);
    } catch (caught) {
      toast(`Not started: ${caught.message}`);
    }
  }

  /** The paper's Table I: per method and object, the oracle's success rate and the operators'. */
  async loadTable() {
    const [oracle, human] = await Promise.all(["oracle", "human"].map((source) => get(`/metrics/reach${query({ source })}`)));
    const cells = [...oracle.cells.map((c) => ({ ...c, source: "oracle" })), ...human.cells.map((c) => ({ ...c, source: "human" }))];
    const objects = [...new Set(cells.map((cell) => cell.target))];
    const methods = methodNames().filter((method) => cells.some((cell) => cell.method === method));
    const head = element("tr", {}, element("th", {}, "method"), ...objects.map((o) => element("th", {}, o)));
    const rate = (cell) => `${cell.source} ${Math.round(cell.success_rate * 100)} % (${cell.successes}/${cell.trials})`;
    const rows = methods.map((method) =>
      element(
        "tr",
        { "data-method": method },
        element("td", {}, method),
        ...objects.map((object) => {
          const found = cells.filter((c) => c.method === method && c.target === object);
          return element("td", { "data-target": object }, found.length ? found.map(rate).join(" · ") : "–");
        }),
      ),
    );
    document.querySelector("#reach-table thead").replaceChildren(head);
    document.querySelector("#reach-table tbody").replaceChildren(...rows);
  }

  /** One card per trial: its last frame, its verdicts and two buttons to score it; clicking opens it large. */
  async loadTrials() {
    if (!this.selectedGoal) return;
    const trials = (await get(`/reach${query({ goal_id: this.selectedGoal })}`)).filter((t) => t.trajectory_id);
    const details = await Promise.all(trials.map((trial) => get(`/trajectories/${trial.trajectory_id}`)));
    this.trials = trials.map((trial, position) => ({ ...trial, trajectory: details[position] }));
    const figures = this.trials.map((trial) => {
      const run = this.runs.get(trial.run_id);
      const score = (success) => (event) => {
        event.stopPropagation();
        this.score(trial, success);
      };
      return element(
        "figure",
        { title: [`trial ${trial.trial + 1}`, sourceText(trial.trajectory.info)].filter(Boolean).join(": "), "data-trial": trial.id, class: trial.id === this.openTrial?.id ? "selected" : "",
          onclick: () => this.open(trial) },
        element("img", { src: frameUrl(trial.trajectory_id, trial.trajectory.length), alt: `trial ${trial.trial} last frame` }),
        element("figcaption", {}, `${run ? run.method : `run #${trial.run_id}`} · trial ${trial.trial + 1}`),
        element("figcaption", { class: "verdict" }, verdictText(trial)),
        element("div", { class: "score" },
          element("button", { type: "button", class: "small good", onclick: score(true), title: "success" }, "✓ yes"),
          element("button", { type: "button", class: "small bad", onclick: score(false), title: "no success" }, "✗ no")),
      );
    });
    document.getElementById("reach-trials").replaceChildren(...figures);
    const unscored = this.trials.filter((t) => t.oracle_success === null && t.human_success === null).length;
    document.getElementById("reach-unscored").textContent = this.trials.length
      ? `${this.trials.length} trials, ${unscored} unscored` : "none yet";
    if (this.openTrial) {
      const again = this.trials.find((t) => t.id === this.openTrial.id);
      if (again) this.renderVerdict(again);
    }
  }

  /** The trial large, beside its goal, at its final frame; the player steps through it. */
  open(trial) {
    this.openTrial = trial;
    const run = this.runs.get(trial.run_id);
    document.getElementById("reach-view").hidden = false;
    document.getElementById("reach-view-title").textContent =
      `Trial ${trial.trial + 1} of ${run ? runLabel(run) : `run #${trial.run_id}`} (trajectory ${trial.trajectory_id})`;
    document.getElementById("reach-source").textContent = sourceText(trial.trajectory.info);
    document.getElementById("reach-goal-large").src = goalImageUrl(trial.goal_id);
    this.player.load(trial.trajectory.length, (t) => renderUrl(trial.trajectory_id, t), trial.trajectory.length);
    for (const figure of document.querySelectorAll("#reach-trials figure")) {
      figure.classList.toggle("selected", Number(figure.dataset.trial) === trial.id);
    }
    this.renderVerdict(trial);
  }

  renderVerdict(trial) {
    this.openTrial = trial;
    document.getElementById("reach-verdict").textContent = verdictText(trial);
  }

  async score(trial, success) {
    if (!trial) return;
    try {
      await put(`/reach/trials/${trial.id}/label`, { success });
      toast(`Trial ${trial.trial + 1}: ${success ? "success" : "no success"}`);
      await Promise.all([this.loadTrials(), this.loadTable()]);
    } catch (caught) {
      toast(`Not saved: ${caught.message}`);
    }
  }
}
