// The goals page: upload or capture a goal image, launch goal reaching, Table I and each trial's frames.

import { frameUrl, get, goalImageUrl, post, query } from "./api.js";
import { METHODS, bindKitchenTarget, element, runLabel, toast } from "./ui.js";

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
    const methods = METHODS.filter((method) => table.cells.some((cell) => cell.method === method));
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

  async loadTrials() {
    const trials = await get(`/reach${query({ goal_id: this.selectedGoal })}`);
    const figures = trials.map((trial) =>
      element(
        "figure",
        { title: `trial ${trial.trial}` },
        element("img", { src: frameUrl(trial.trajectory_id, trial.length), alt: `trial ${trial.trial} final frame` }),
        element("figcaption", {}, `run #${trial.run_id} · trial ${trial.trial} · ${trial.oracle_success ? "✓" : "✗"}`),
      ),
    );
    document.getElementById("reach-trials").replaceChildren(...figures);
  }
}
