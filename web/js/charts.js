// What every chart shares: one colour per method (runs in shades of it), plotly, the bootstrap band over
// seeds, and the training chart's small multiples per metric namespace.

import { element } from "./ui.js";

export const METHOD_COLOURS = { alan: "#c0392b", ec: "#2471a3", awr: "#27ae60", lexa: "#8e44ad", random: "#7f8c8d" };
const LAYOUT = { margin: { l: 55, r: 10, t: 30, b: 40 }, legend: { orientation: "h", y: -0.22 }, height: 340 };

export const BOOTSTRAP_RESAMPLES = 1000;
export const BAND_TEXT = `90 % bootstrap band: seeds resampled with replacement ${BOOTSTRAP_RESAMPLES} times`;

function hexToHsl(hex) {
  const [r, g, b] = [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16) / 255);
  const max = Math.max(r, g, b);
  const min = Math.min(r, g, b);
  const l = (max + min) / 2;
  if (max === min) return [0, 0, l * 100];
  const d = max - min;
  const s = l > 0.5 ? d / (2 - max - min) : d / (max + min);
  const h = max === r ? (g - b) / d + (g < b ? 6 : 0) : max === g ? (b - r) / d + 2 : (r - g) / d + 4;
  return [h * 60, s * 100, l * 100];
}

/** The method's colour; with ``runs``, the shade of it that this run has among that method's runs
 * (the same in every chart, since it depends only on the runs' ids). */
export function runColour(run, runs = [run]) {
  const base = METHOD_COLOURS[run.method] || "#555555";
  const siblings = runs.filter((other) => other.method === run.method).map((other) => other.id).sort((a, b) => a - b);
  if (siblings.length < 2) return base;
  const [h, s, l] = hexToHsl(base);
  const position = siblings.indexOf(run.id) / (siblings.length - 1) - 0.5;
  return `hsl(${h.toFixed(0)}, ${s.toFixed(0)}%, ${Math.max(20, Math.min(75, l + position * 30)).toFixed(0)}%)`;
}

export function plot(target, traces, layout) {
  const node = typeof target === "string" ? document.getElementById(target) : target;
  if (!window.Plotly) {
    node.textContent = "plotly.js did not load.";
    return;
  }
  window.Plotly.react(node, traces, { ...LAYOUT, ...layout }, { displaylogo: false, responsive: true });
}

/** A small seeded generator (mulberry32), so the band does not move between refreshes. */
function generator(seed) {
  let state = seed >>> 0;
  return () => {
    state = (state + 0x6d2b79f5) >>> 0;
    let t = state;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

/** Per step, over the steps every seed reached: the seeds' mean and the 5th and 95th percentiles of the
 * mean over ``resamples`` bootstrap resamples of the seeds (with replacement). */
export function bootstrapBand(series, resamples = BOOTSTRAP_RESAMPLES, seed = 1) {
  const length = Math.min(...series.map((s) => s.length));
  const random = generator(seed);
  const draws = Array.from({ length: resamples }, () => series.map(() => Math.floor(random() * series.length)));
  const mean = [];
  const lower = [];
  const upper = [];
  for (let i = 0; i < length; i += 1) {
    const values = series.map((s) => s[i]);
    mean.push(values.reduce((a, b) => a + b, 0) / values.length);
    const means = draws.map((draw) => draw.reduce((sum, k) => sum + values[k], 0) / draw.length).sort((a, b) => a - b);
    lower.push(means[Math.floor(0.05 * (resamples - 1))]);
    upper.push(means[Math.ceil(0.95 * (resamples - 1))]);
  }
  return { mean, lower, upper };
}

/** A mean line and its band as two plotly traces; the band's hover says what it is. */
export function bandTraces(name, colour, band, legendgroup, showlegend) {
  const x = band.mean.map((_, i) => i + 1);
  return [
    { x: [...x, ...x.slice().reverse()], y: [...band.upper, ...band.lower.slice().reverse()], fill: "toself",
      fillcolor: `${colour}33`, line: { width: 0 }, hoverinfo: "text", text: `${name}: ${BAND_TEXT}`, hoveron: "fills",
      showlegend: false, legendgroup, type: "scatter", name: `${name} band` },
    { x, y: band.mean, name, line: { color: colour, width: 2.5 }, legendgroup, showlegend, type: "scatter", mode: "lines",
      customdata: x.map((_, i) => [band.lower[i], band.upper[i]]),
      hovertemplate: "mean %{y:.2f} (90 % bootstrap band %{customdata[0]:.2f}–%{customdata[1]:.2f})<extra>%{fullData.name}</extra>" },
  ];
}

/** Metric points [{name, step, value}] -> Map name -> {x: steps, y: values}. */
export function metricSeries(points) {
  const byName = new Map();
  for (const point of points) {
    if (!byName.has(point.name)) byName.set(point.name, { x: [], y: [] });
    byName.get(point.name).x.push(point.step);
    byName.get(point.name).y.push(point.value);
  }
  return byName;
}

export const NAMESPACES = [
  { prefix: "loss/", title: "losses", axis: "training step", defaults: ["loss/world_model", "loss/change", "loss/kl", "loss/change_ensemble"] },
  { prefix: "explore/", title: "exploration (per trajectory)", axis: "trajectories stored",
    defaults: ["explore/predicted_change_sum", "explore/change_sum", "explore/change_prediction_corr", "explore/grasp_hold",
      "explore/grasp_pinch", "explore/target_motion", "explore/contact_steps", "explore/reset_miss", "explore/others_moved"] },
  { prefix: "plan/", title: "planner", axis: "trajectories stored", defaults: ["plan/spread_change", "plan/spread_change_disagreement", "plan/spread_latent_disagreement"] },
  { prefix: "time/", title: "time", axis: "step", defaults: ["time/trajectory_s", "time/update_s", "time/plan_ms_per_action"] },
];
const DASHES = ["solid", "dot", "dash", "dashdot", "longdash", "longdashdot"];

/** Log scale fits a panel whose values are all positive and span more than two decades. */
export function wantsLog(traces) {
  const values = traces.flatMap((trace) => trace.y).filter((v) => v !== null && Number.isFinite(v));
  if (!values.length || values.some((v) => v <= 0)) return false;
  return Math.max(...values) / Math.min(...values) > 100;
}

/** The training chart: one panel per namespace (loss/, explore/, plan/, time/), each with a picker of its
 * metrics; one colour per run (as in every chart), one dash per metric; log scale where it fits. */
export class TrainingChart {
  constructor(container, storageKey) {
    this.container = container;
    this.storageKey = storageKey;
    this.chosen = new Map(JSON.parse(localStorage.getItem(storageKey) || "[]"));
    this.runs = [];
    this.metrics = new Map();
  }

  /** ``allRuns``: every run the lab lists, which fixes each run's shade of its method's colour. */
  render(runs, metrics, allRuns = runs) {
    this.runs = runs;
    this.allRuns = allRuns;
    this.metrics = metrics;
    const names = [...new Set([...metrics.values()].flatMap((series) => [...series.keys()]))].sort();
    const panels = NAMESPACES.map((ns) => ({ ...ns, names: names.filter((name) => name.startsWith(ns.prefix)) }));
    const known = NAMESPACES.map((ns) => ns.prefix);
    const rest = names.filter((name) => !known.some((prefix) => name.startsWith(prefix)));
    if (rest.length) panels.push({ prefix: "", title: "other", defaults: rest.slice(0, 4), names: rest });
    const existing = new Map([...this.container.children].map((child) => [child.dataset.namespace, child]));
    const nodes = panels.filter((panel) => panel.names.length).map((panel) => {
      const node = existing.get(panel.prefix) || this.panel(panel);
      this.fillPicker(node, panel);
      this.draw(node, panel);
      return node;
    });
    this.container.replaceChildren(...nodes);
  }

  selected(panel) {
    const stored = this.chosen.get(panel.prefix);
    const wanted = stored || panel.defaults;
    const present = panel.names.filter((name) => wanted.includes(name));
    return present.length || stored ? present : panel.names.slice(0, 3);
  }

  panel(panel) {
    return element("div", { class: "panel", "data-namespace": panel.prefix },
      element("details", { class: "picker" }, element("summary", {}), element("div", { class: "picker-list" })),
      element("div", { class: "chart small" }));
  }

  fillPicker(node, panel) {
    const chosen = this.selected(panel);
    node.querySelector("summary").textContent = `${panel.title}: ${chosen.length} of ${panel.names.length} metrics`;
    const boxes = panel.names.map((name) => {
      const box = element("input", { type: "checkbox", value: name });
      box.checked = chosen.includes(name);
      box.addEventListener("change", () => {
        const now = [...node.querySelectorAll(".picker-list input:checked")].map((input) => input.value);
        this.chosen.set(panel.prefix, now);
        localStorage.setItem(this.storageKey, JSON.stringify([...this.chosen]));
        this.fillPicker(node, panel);
        this.draw(node, panel);
      });
      return element("label", { class: "inline" }, box, ` ${name.slice(panel.prefix.length)}`);
    });
    node.querySelector(".picker-list").replaceChildren(...boxes);
  }

  draw(node, panel) {
    const chosen = this.selected(panel);
    const traces = [];
    for (const run of this.runs) {
      chosen.forEach((name, position) => {
        const series = this.metrics.get(run.id)?.get(name);
        if (!series) return;
        traces.push({ ...series, name: `${name.slice(panel.prefix.length)} · #${run.id} ${run.method}`, type: "scatter",
          mode: series.x.length > 40 ? "lines" : "lines+markers", marker: { size: 4 },
          line: { color: runColour(run, this.allRuns), dash: DASHES[position % DASHES.length], width: 1.5 } });
      });
    }
    const log = wantsLog(traces);
    plot(node.querySelector(".chart"), traces, {
      title: { text: `${panel.title}${log ? " (log scale)" : ""}`, font: { size: 13 } },
      height: 340, margin: { l: 55, r: 10, t: 30, b: 40 },
      legend: { orientation: "h", y: -0.25, font: { size: 10 } },
      xaxis: { title: { text: panel.axis || "step", font: { size: 11 } } }, yaxis: { type: log ? "log" : "linear" },
    });
    node.dataset.log = log ? "1" : "0";
    node.dataset.traces = String(traces.length);
  }
}
