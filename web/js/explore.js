// The exploration page: cumulative coincidental successes (Fig. 7), change norm, the simulator's account,
// predicted against realised change, training curves.

import { get, query } from "./api.js";
import { BAND_TEXT, bandTraces, bootstrapBand, METHOD_COLOURS, metricSeries, plot, runColour, TrainingChart } from "./charts.js";
import { element, methodNames, runLabel } from "./ui.js";

/** The exploration charts for the runs chosen in the selector (or passed as #explore?runs=1,2). */
export class ExplorePage {
  constructor() {
    this.runs = [];
    this.select = document.getElementById("explore-runs");
    this.source = document.getElementById("explore-source");
    this.select.addEventListener("change", () => this.refresh());
    this.source.addEventListener("change", () => this.refresh());
    this.perSeed = document.getElementById("explore-per-seed");
    this.perSeed.addEventListener("change", () => this.refresh());
    this.training = new TrainingChart(document.getElementById("chart-training"), "alan.trainingMetrics");
    document.getElementById("explore-refresh").addEventListener("click", () => this.refresh());
    this.pending = null;
  }

  chosenIds() {
    return [...this.select.selectedOptions].map((option) => Number(option.value));
  }

  async show() {
    this.runs = await get("/runs");
    const fromHash = new URLSearchParams(location.hash.split("?")[1] || "").get("runs");
    const wanted = fromHash ? new Set(fromHash.split(",").filter(Boolean).map(Number)) : new Set(this.chosenIds());
    this.select.replaceChildren(
      ...this.runs.map((run) => {
        const option = new Option(runLabel(run), String(run.id));
        option.selected = wanted.size === 0 || wanted.has(run.id);
        return option;
      }),
    );
    await this.refresh();
  }

  onEvent(event) {
    const active = document.getElementById("page-explore").classList.contains("active");
    if (!active || event.type !== "progress" || event.data.kind !== "trajectory") return;
    clearTimeout(this.pending);
    this.pending = setTimeout(() => this.refresh(), 1000);
  }

  async refresh() {
    const ids = this.chosenIds();
    if (!ids.length) return;
    const runs = this.runs.filter((run) => ids.includes(run.id));
    const curves = await get(`/metrics/successes${query({ run_id: ids, source: this.source.value })}`);
    this.plotSuccesses(runs, curves);
    this.showPaired(await get(`/metrics/paired${query({ run_id: ids, source: this.source.value })}`));
    const metrics = new Map(await Promise.all(runs.map(async (run) => [run.id, metricSeries(await get(`/metrics/runs/${run.id}`))])));
    this.plotInteraction(runs, metrics);
    this.plotPrediction(runs, metrics);
    await this.plotChange(runs);
    this.plotTraining(runs, metrics);
  }

  /** One panel per object; per method the seeds' mean with a 90 % bootstrap band, and on demand each seed. */
  plotSuccesses(runs, curves) {
    const byRun = new Map(curves.runs.map((entry) => [entry.run_id, entry.cumulative]));
    const traces = [];
    const objects = [...new Set(runs.map((run) => `${run.kitchen}/${run.target}`))];
    const layout = { grid: { rows: 1, columns: objects.length, pattern: "independent" }, annotations: [] };
    const shown = new Set();
    objects.forEach((object, column) => {
      const axis = column === 0 ? "" : String(column + 1);
      const onAxes = (trace) => ({ ...trace, xaxis: `x${axis}`, yaxis: `y${axis}` });
      for (const method of methodNames()) {
        const members = runs.filter((run) => `${run.kitchen}/${run.target}` === object && run.method === method && byRun.get(run.id)?.length);
        if (!members.length) continue;
        const series = members.map((run) => byRun.get(run.id));
        const seeds = `${series.length} seed${series.length === 1 ? "" : "s"}`;
        const name = series.length > 1 ? `${method}: mean of ${seeds}, 90 % bootstrap band` : `${method} (${seeds}, no band)`;
        for (const trace of bandTraces(name, METHOD_COLOURS[method], bootstrapBand(series), method, !shown.has(method))) {
          traces.push(onAxes(trace));
        }
        if (this.perSeed.checked) {
          members.forEach((run, position) => traces.push(onAxes({
            x: series[position].map((_, i) => i + 1), y: series[position], name: `${runLabel(run)}`, type: "scatter", mode: "lines",
            line: { color: runColour(run, this.runs), width: 1, dash: "dot" }, legendgroup: method, showlegend: false })));
        }
        shown.add(method);
      }
      layout[`xaxis${axis}`] = { title: { text: "trajectories" } };
      layout[`yaxis${axis}`] = { title: { text: column === 0 ? "cumulative successes" : "" }, rangemode: "tozero" };
      layout.annotations.push({ text: object, xref: `x${axis} domain`, yref: `y${axis} domain`, x: 0.5, y: 1.12, showarrow: false });
    });
    document.getElementById("band-note").textContent = `Lines: the mean over seeds; shaded: ${BAND_TEXT} (the spread of the mean, not min–max).`;
    plot("chart-successes", traces, layout);
  }

  /** The chosen runs paired by seed, a row per preset, object and pair of methods (GET /metrics/paired). */
  showPaired(paired) {
    const body = document.querySelector("#paired-table tbody");
    const p = (value) => (value < 0.001 ? value.toExponential(1) : value.toFixed(3));
    const rows = paired.comparisons.map((item) => {
      const differences = item.seeds.map((entry) => {
        const difference = entry.successes - entry.against_successes;
        return `s${entry.seed}: ${difference > 0 ? "+" : ""}${difference} (${entry.successes}–${entry.against_successes} of ${entry.explored})`;
      });
      return element("tr", { "data-pair": `${item.preset}/${item.target}/${item.method}/${item.against}` },
        element("td", {}, `${item.kitchen}/${item.target} (${item.preset})`), element("td", {}, item.method), element("td", {}, item.against),
        element("td", {}, String(item.seeds.length)), element("td", {}, differences.join(", ")),
        element("td", {}, item.mean_difference.toFixed(2)), element("td", {}, p(item.p_method_above)),
        element("td", {}, p(item.p_against_above)));
    });
    if (!rows.length) {
      rows.push(element("tr", {}, element("td", { colspan: "8", class: "muted" },
        "No two methods of one object share a seed among the chosen runs.")));
    }
    body.replaceChildren(...rows);
  }

  async plotChange(runs) {
    const traces = await Promise.all(
      runs.map(async (run) => {
        const page = await get(`/trajectories${query({ run_id: run.id, limit: 1000 })}`);
        const items = Array.isArray(page) ? page : page.items;
        return {
          x: items.map((t) => t.index),
          y: items.map((t) => t.change_total),
          name: runLabel(run),
          mode: "lines+markers",
          type: "scatter",
          line: { color: runColour(run, this.runs) },
        };
      }),
    );
    plot("chart-change", traces, { xaxis: { title: { text: "trajectory" } }, yaxis: { title: { text: "change norm" } } });
  }

  /** Per trajectory, from the simulator (no method sees these): the target's largest displacement,
   * the steps the arm touched it, the longest run of steps with the fingers shut while touching it, the
   * longest with them also held apart by it (grasped, not pressed onto it), how far the reset fell short of its start
   * (more than a few centimetres: the arm could not get to the object), and how many of the kitchen's other
   * objects moved (an explorer drawn to another object's change). */
  plotInteraction(runs, metrics) {
    const panels = [
      ["explore/target_motion", "target displacement (rad or m)"],
      ["explore/contact_steps", "steps in contact"],
      ["explore/grasp_hold", "closed in contact (steps)"],
      ["explore/grasp_pinch", "grasped (steps)"],
      ["explore/reset_miss", "reset miss (m)"],
      ["explore/others_moved", "other objects moved"],
    ];
    const traces = [];
    const layout = { grid: { rows: 1, columns: panels.length, pattern: "independent" }, annotations: [] };
    panels.forEach(([name, title], column) => {
      const axis = column === 0 ? "" : String(column + 1);
      for (const run of runs) {
        const series = metrics.get(run.id).get(name);
        if (!series) continue;
        traces.push({ ...series, name: runLabel(run), legendgroup: String(run.id), showlegend: column === 0,
          mode: "markers", type: "scatter", marker: { color: runColour(run, this.runs), size: 5 },
          xaxis: `x${axis}`, yaxis: `y${axis}` });
      }
      layout[`xaxis${axis}`] = { title: { text: "trajectories stored" } };
      layout[`yaxis${axis}`] = { rangemode: "tozero" };
      layout.annotations.push({ text: title, xref: `x${axis} domain`, yref: `y${axis} domain`, x: 0.5, y: 1.12, showarrow: false });
    });
    plot("chart-interaction", traces, layout);
  }

  /** Left: the model's predicted Σc of each planned trajectory against the realised one, and their
   * correlation over the last 25 as training goes on. Right: the spread of each objective term across
   * CEM's candidates, per plan, averaged over the trajectory. */
  plotPrediction(runs, metrics) {
    const traces = [];
    for (const run of runs) {
      const series = metrics.get(run.id);
      const predicted = series.get("explore/predicted_change_sum");
      const realised = series.get("explore/change_sum");
      if (predicted && realised) {
        const byStep = new Map(realised.x.map((step, i) => [step, realised.y[i]]));
        const steps = predicted.x.filter((step) => byStep.has(step));
        traces.push({ x: steps.map((step) => predicted.y[predicted.x.indexOf(step)]), y: steps.map((step) => byStep.get(step)),
          text: steps.map((step) => `trajectory ${step}`), name: `${runLabel(run)} Σc`, mode: "markers", type: "scatter",
          marker: { color: runColour(run, this.runs), size: 5 } });
      }
      const correlation = series.get("explore/change_prediction_corr");
      if (correlation) {
        traces.push({ ...correlation, name: `${runLabel(run)} r`, mode: "lines", type: "scatter", xaxis: "x2", yaxis: "y2",
          line: { color: runColour(run, this.runs) } });
      }
      for (const [name, values] of series) {
        if (!name.startsWith("plan/spread_")) continue;
        traces.push({ ...values, name: `${runLabel(run)} ${name.slice("plan/spread_".length)}`, mode: "lines", type: "scatter",
          xaxis: "x3", yaxis: "y3", line: { dash: name.endsWith("disagreement") ? "dot" : "solid", color: runColour(run, this.runs) } });
      }
    }
    plot("chart-prediction", traces, {
      grid: { rows: 1, columns: 3, pattern: "independent" },
      xaxis: { title: { text: "predicted Σc" } }, yaxis: { title: { text: "realised Σc" } },
      xaxis2: { title: { text: "trajectories stored" } }, yaxis2: { title: { text: "correlation (last 25)" }, range: [-1, 1] },
      xaxis3: { title: { text: "trajectories stored" } }, yaxis3: { title: { text: "term spread" }, type: "log" },
    });
  }

  /** The training curves, one panel per namespace with its metric picker. */
  plotTraining(runs, metrics) {
    this.training.render(runs, metrics, this.runs);
  }
}
