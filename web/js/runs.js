// The runs page: the new-run form, the runs table with live progress, time and ETA, start / stop / resume,
// compare, and the LeRobot export of the selected runs (a job with progress, then a download).

import { download, get, post } from "./api.js";
import { bindKitchenTarget, catalog, duration, element, entryOptions, runTimes, toast } from "./ui.js";

/** Fraction done of a run, from its stored progress or from a progress event. */
export function progressOf(source) {
  const fraction = source.fraction ?? source.progress;
  return Math.max(0, Math.min(1, Number(fraction) || 0));
}

/** The runs page; also the source of the run list the other pages use. */
export class RunsPage {
  constructor() {
    this.runs = [];
    this.selected = new Set();
    this.refreshTimer = null;
    this.form = document.getElementById("new-run");
    this.body = document.querySelector("#runs-table tbody");
    bindKitchenTarget(document.getElementById("run-kitchen"), document.getElementById("run-target"));
    const methods = document.getElementById("run-methods");
    for (const method of catalog.methods) {
      const box = element("input", { type: "checkbox", name: "methods", value: method.name });
      if (method.name === "alan") box.checked = true;
      methods.append(element("label", { class: "inline", title: method.description }, box, ` ${method.name}`));
    }
    // The catalogue lists the quickest preset first, so a new run defaults to it.
    document.getElementById("run-preset").replaceChildren(...entryOptions(catalog.presets));
    this.form.addEventListener("submit", (event) => {
      event.preventDefault();
      this.create();
    });
    // An error describes the form as it was sent; any change makes it stale.
    this.form.addEventListener("input", () => {
      document.getElementById("new-run-error").textContent = "";
    });
    this.clock = setInterval(() => this.tick(), 1000);
    document.getElementById("compare").addEventListener("click", () => {
      location.hash = `#explore?runs=${[...this.selected].join(",")}`;
    });
    this.exportJob = null;
    document.getElementById("export").addEventListener("click", () => this.exportSelected());
  }

  /** Starts an "export_lerobot" job over the selected runs; its progress and download appear below the title. */
  async exportSelected() {
    const runs = [...this.selected];
    if (!runs.length) {
      toast("Select the runs to export first.");
      return;
    }
    const video = document.getElementById("export-format").value === "video";
    const link = document.getElementById("export-download");
    link.hidden = true;
    document.getElementById("export-status").hidden = false;
    document.getElementById("export-progress").value = 0;
    try {
      const job = await post("/exports", { runs, video });
      this.exportJob = job.id;
      this.exportMessage(`exporting runs ${runs.join(", ")} (job ${job.id})`);
      await this.checkExport();
    } catch (caught) {
      this.exportMessage(`export refused: ${caught.message}`);
    }
  }

  exportMessage(text) {
    document.getElementById("export-message").textContent = text;
  }

  /** Reads the export job's state; once it has finished, fetches the archive and offers it as a link. */
  async checkExport() {
    const id = this.exportJob;
    if (id === null) return;
    const job = await get(`/jobs/${id}`);
    if (job.status === "failed" || job.status === "stopped" || job.status === "interrupted") {
      this.exportJob = null;
      this.exportMessage(`export ${job.status}: ${job.error || ""}`);
    } else if (job.status === "finished") {
      this.exportJob = null;
      const { blob, filename } = await download(`/exports/${id}/archive`);
      const link = document.getElementById("export-download");
      if (link.href) URL.revokeObjectURL(link.href);
      link.href = URL.createObjectURL(blob);
      link.download = filename;
      link.textContent = `download ${filename}`;
      link.hidden = false;
      document.getElementById("export-progress").value = 1;
      const result = job.result;
      this.exportMessage(`${result.episodes} episodes, ${result.frames} frames, ${(result.archive_bytes / 2 ** 20).toFixed(1)} MiB`);
    }
  }

  show() {
    this.refresh();
  }

  async create() {
    const error = document.getElementById("new-run-error");
    error.textContent = "";
    const data = new FormData(this.form);
    const seeds = String(data.get("seeds"))
      .split(",")
      .map((s) => s.trim())
      .filter(Boolean)
      .map(Number);
    const body = {
      kitchen: data.get("kitchen"),
      target: data.get("target"),
      methods: data.getAll("methods"),
      preset: data.get("preset"),
      seeds,
      start: data.get("start") === "on",
    };
    if (data.get("trajectories")) body.trajectories = Number(data.get("trajectories"));
    if (!body.methods.length) {
      error.textContent = "Choose at least one method.";
      return;
    }
    try {
      const created = await post("/runs", body);
      const count = Array.isArray(created) ? created.length : 1;
      toast(`Created ${count} run${count === 1 ? "" : "s"}`);
      await this.refresh();
    } catch (caught) {
      error.textContent = caught.message;
    }
  }

  async refresh() {
    this.runs = await get("/runs");
    this.render();
    return this.runs;
  }

  /** Coalesces refreshes that a burst of events asks for. */
  scheduleRefresh() {
    if (this.refreshTimer) return;
    this.refreshTimer = setTimeout(() => {
      this.refreshTimer = null;
      this.refresh();
    }, 500);
  }

  onEvent(event) {
    const data = event.data || {};
    if (this.exportJob !== null && data.job_id === this.exportJob) {
      if (event.type === "progress" && data.kind === "export") {
        document.getElementById("export-progress").value = progressOf(data);
        this.exportMessage(`exported ${data.done} / ${data.total} trajectories`);
      } else if (event.type === "job") {
        this.checkExport().catch((caught) => this.exportMessage(`export: ${caught.message}`));
      }
      return;
    }
    if (data.run_id === undefined) return;
    const bar = this.body.querySelector(`tr[data-run="${data.run_id}"] progress`);
    if (bar && event.type === "progress" && data.fraction != null) bar.value = progressOf(data);
    if (event.type !== "progress" || data.kind === "trajectory") this.scheduleRefresh();
  }

  async act(run, action) {
    try {
      await post(`/runs/${run.id}/${action}`);
      toast(`Run #${run.id}: ${action}`);
    } catch (caught) {
      toast(`Run #${run.id}: ${caught.message}`);
    }
    await this.refresh();
  }

  /** Elapsed time and ETA of the running rows, once a second. */
  tick() {
    for (const run of this.runs) {
      if (run.status !== "running") continue;
      const row = this.body.querySelector(`tr[data-run="${run.id}"]`);
      if (!row) continue;
      const times = runTimes({ ...run, progress: row.querySelector("progress").value });
      row.querySelector("td.elapsed").textContent = duration(times.elapsed);
      row.querySelector("td.eta").textContent = duration(times.eta);
    }
  }

  render() {
    document.getElementById("runs-empty").hidden = this.runs.length > 0;
    const rows = this.runs.map((run) => {
      const box = element("input", { type: "checkbox", "aria-label": `select run ${run.id}`, onclick: (event) => event.stopPropagation() });
      box.checked = this.selected.has(run.id);
      box.addEventListener("change", () => {
        if (box.checked) this.selected.add(run.id);
        else this.selected.delete(run.id);
        row.classList.toggle("selected", box.checked);
      });
      const bar = element("progress", { max: "1" });
      bar.value = progressOf(run);
      const actions = element("td");
      const canStart = ["queued", "created"].includes(run.status);
      const canResume = ["stopped", "interrupted", "failed"].includes(run.status);
      if (canStart) actions.append(element("button", { class: "small", onclick: () => this.act(run, "start") }, "start"));
      if (run.status === "running") actions.append(element("button", { class: "small", onclick: () => this.act(run, "stop") }, "stop"));
      if (canResume) actions.append(element("button", { class: "small", onclick: () => this.act(run, "resume") }, "resume"));
      actions.addEventListener("click", (event) => event.stopPropagation());
      const total = run.total_trajectories || "";
      const times = runTimes(run);
      const row = element(
        "tr",
        { "data-run": run.id, class: `clickable${box.checked ? " selected" : ""}`, onclick: () => { location.hash = `#run?id=${run.id}`; } },
        element("td", {}, box),
        element("td", {}, String(run.id)),
        element("td", {}, `${run.kitchen}/${run.target}`),
        element("td", {}, run.method),
        element("td", {}, String(run.seed)),
        element("td", {}, run.preset),
        element("td", { class: "operator" }, run.operator || "–"),
        element("td", { class: `status-${run.status}`, title: run.error || "" }, run.status),
        element("td", {}, bar),
        element("td", { class: "elapsed" }, duration(times.elapsed)),
        element("td", { class: "eta" }, duration(times.eta)),
        element("td", { class: "trajectories" }, `${run.trajectory_count}${total ? ` / ${total}` : ""}`),
        element("td", { class: "successes" }, String(run.success_count)),
        element("td", { class: "human-successes", title: `${run.labelled_count} of ${run.trajectory_count} labelled` },
          `${run.human_success_count} of ${run.labelled_count} labelled`),
        element("td", { class: "robots", title: run.robots ? "sampled by a fleet" : "sampled by the run's own loop" },
          run.robots ? String(run.robots) : "–"),
        actions,
      );
      return row;
    });
    this.body.replaceChildren(...rows);
  }
}
