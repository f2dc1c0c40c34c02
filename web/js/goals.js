// The goals page: upload or capture a goal image, launch goal reaching, Table I and each trial's frames.

import { frameUrl, get, goalImageUrl, post, query } from "./api.js";
import { bindKitchenTarget, element, methodNames, runLabel, toast } from "./ui.js";

/** Goal images, goal-reaching launches and their results. */
export class GoalsPage {
  constructor() {
    this.goals = [];
    this.selectedGoal = null;
    this.kitchen = document.getElementById("goal-kitchen");
    this.target = document.getElementById("goal-target");
    this.error = document.getElementById("goal-error");
    bindKitchenTarget(this.kitchen, this.target);
    document.getElementById("goal-upload").addEventListener("submit", (event) => {
      event.preventDefault();
      this.upload(event.target);
    });
    document.getElementById("goal-capture").addEventListener("submit", (event) => {
      event.preventDefault();
      this.capture();
    });
    document.getElementById("reach-start").addEventListener("click", () => this.reach());
  }

  async show() {
    const runs = await get("/runs");
    document.getElementById("reach-runs").replaceChildren(...runs.map((run) => new Option(runLabel(run), String(run.id))));
    await Promise.all([this.loadGoals(), this.loadTable()]);
  }

  onEvent(event) {
    const active = document.getElementById("page-goals").classList.contains("active");
    if (active && event.type === "job" && event.data.kind === "reach") {
      this.loadTable();
      if (this.selectedGoal) this.loadTrials();
    }
  }

  async loadGoals() {
    this.goals = await get("/goals");
    const figures = this.goals.map((goal) => {
      const figure = element(
        "figure",
        { class: goal.id === this.selectedGoal ? "selected" : "", "data-goal": goal.id, onclick: () => this.selectGoal(goal.id) },
        element("img", { src: goalImageUrl(goal.id), alt: `goal ${goal.id}` }),
        element("figcaption", {}, `#${goal.id} ${goal.kitchen}/${goal.target} (${goal.source})`),
      );
      return figure;
    });
    document.getElementById("goal-list").replaceChildren(...figures);
  }

  async selectGoal(goalId) {
    this.selectedGoal = goalId;
    const goal = this.goals.find((g) => g.id === goalId);
    document.getElementById("goal-selected").textContent = `Goal #${goal.id}: ${goal.kitchen}/${goal.target}`;
    await this.loadGoals();
    await this.loadTrials();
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
      await post("/reach", { goal_id: this.selectedGoal, run_ids: runIds });
      toast(`Goal reaching started for ${runIds.length} run(s)`);
    } catch (caught) {
      toast(`Not started: ${caught.message}`);
    }
  }

  /** The paper's Table I: success rate of each method on each object. */
  async loadTable() {
    const table = await get("/metrics/reach");
    const objects = [...new Set(table.cells.map((cell) => cell.target))];
    const methods = methodNames().filter((method) => table.cells.some((cell) => cell.method === method));
    const head = element("tr", {}, element("th", {}, "method"), ...objects.map((o) => element("th", {}, o)));
    const rows = methods.map((method) =>
      element(
        "tr",
        {},
        element("td", {}, method),
        ...objects.map((object) => {
          const cell = table.cells.find((c) => c.method === method && c.target === object);
          return element("td", {}, cell ? `${Math.round(cell.success_rate * 100)} % (${cell.trials})` : "–");
        }),
      ),
    );
    document.querySelector("#reach-table thead").replaceChildren(head);
    document.querySelector("#reach-table tbody").replaceChildren(...rows);
  }

  /** One thumbnail per trial (its last frame); clicking one shows all of that trial's frames. */
  async loadTrials() {
    const trials = (await get(`/reach${query({ goal_id: this.selectedGoal })}`)).filter((t) => t.trajectory_id);
    const details = await Promise.all(trials.map((trial) => get(`/trajectories/${trial.trajectory_id}`)));
    const figures = trials.map((trial, position) => {
      const trajectory = details[position];
      const verdict = trial.oracle_success ? "✓" : "✗";
      return element(
        "figure",
        { title: `trial ${trial.trial}`, "data-trial": trial.id, onclick: () => this.showFrames(trajectory) },
        element("img", { src: frameUrl(trajectory.id, trajectory.length), alt: `trial ${trial.trial} last frame` }),
        element("figcaption", {}, `run #${trial.run_id} · trial ${trial.trial} · ${verdict}`),
      );
    });
    document.getElementById("reach-trials").replaceChildren(...figures);
    document.getElementById("reach-frames").replaceChildren();
  }

  showFrames(trajectory) {
    const frames = [];
    for (let t = 0; t <= trajectory.length; t += 1) {
      frames.push(element("figure", {}, element("img", { src: frameUrl(trajectory.id, t), alt: `step ${t}` }),
        element("figcaption", {}, `t = ${t}`)));
    }
    document.getElementById("reach-frames").replaceChildren(...frames);
  }
}
