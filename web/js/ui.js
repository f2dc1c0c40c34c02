// Small shared pieces of the dashboard: the lab's catalogue, the confirmation toast, form helpers.

import { get } from "./api.js";

/** The lab's catalogue as GET /api/catalog serves it: kitchens with their targets, methods, presets. */
export const catalog = { kitchens: [], methods: [], presets: [] };

/** Fetches the catalogue; the pages are built once it has arrived. */
export async function loadCatalog() {
  Object.assign(catalog, await get("/catalog"));
}

/** The method names in the catalogue's order. */
export function methodNames() {
  return catalog.methods.map((method) => method.name);
}

/** An <option> per catalogue entry, its description as the tooltip. */
export function entryOptions(entries) {
  return entries.map((entry) => {
    const option = new Option(entry.name, entry.name);
    option.title = entry.description;
    return option;
  });
}

let toastTimer = null;

/** Shows a short confirmation (or error) in the corner of the screen. */
export function toast(message) {
  const element = document.getElementById("toast");
  element.textContent = message;
  element.classList.add("show");
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => element.classList.remove("show"), 2500);
}

/** Fills a kitchen <select> and keeps its target <select> in step with it. */
export function bindKitchenTarget(kitchenSelect, targetSelect) {
  kitchenSelect.replaceChildren(...catalog.kitchens.map((kitchen) => new Option(kitchen.name, kitchen.name)));
  const fillTargets = () => {
    const kitchen = catalog.kitchens.find((entry) => entry.name === kitchenSelect.value);
    targetSelect.replaceChildren(...kitchen.targets.map((t) => new Option(t, t)));
  };
  kitchenSelect.addEventListener("change", fillTargets);
  fillTargets();
}

/** Runs as the queue, the charts and the goal page show them: "#3 alan kitchen1/cabinet seed 0". Blind,
 * a run is named only by ``alias`` (its id and method would tell which method made a trajectory). */
export function runLabel(run, blind = false, alias = "run ?") {
  if (blind) return `${alias} ${run.kitchen}/${run.target}`;
  return `#${run.id} ${run.method} ${run.kitchen}/${run.target} seed ${run.seed}`;
}

/** Blind names for runs ("run A", "run B", ...) in an order that does not follow their ids. */
export function blindAliases(runs) {
  const scramble = (id) => Math.imul(id ^ 0x5bd1e995, 0x27d4eb2d) >>> 0;
  const order = [...runs].sort((a, b) => scramble(a.id) - scramble(b.id));
  const letters = (n) => (n < 26 ? String.fromCharCode(65 + n) : letters(Math.floor(n / 26) - 1) + letters(n % 26));
  return new Map(order.map((run, position) => [run.id, `run ${letters(position)}`]));
}

/** Creates an element with attributes and children in one call. */
export function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "class") node.className = value;
    else if (key.startsWith("on")) node.addEventListener(key.slice(2), value);
    else node.setAttribute(key, value);
  }
  node.append(...children);
  return node;
}

const ICON_PATHS = {
  play: "M8 5v14l11-7z",
  pause: "M6 5h4v14H6zM14 5h4v14h-4z",
  check: "M9 16.2 4.8 12l-1.4 1.4L9 19 21 7l-1.4-1.4z",
  cross: "M19 6.4 17.6 5 12 10.6 6.4 5 5 6.4 10.6 12 5 17.6 6.4 19 12 13.4 17.6 19 19 17.6 13.4 12z",
};

/** An inline SVG icon (no icon font: Debian's Chromium lacks glyphs such as ⏸). */
export function icon(name, label = name) {
  const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
  svg.setAttribute("viewBox", "0 0 24 24");
  svg.setAttribute("class", `icon icon-${name}`);
  svg.setAttribute("role", "img");
  svg.setAttribute("aria-label", label);
  const path = document.createElementNS("http://www.w3.org/2000/svg", "path");
  path.setAttribute("d", ICON_PATHS[name]);
  path.setAttribute("fill", "currentColor");
  svg.append(path);
  return svg;
}

/** Seconds as "1 h 02 min", "3 min 05 s" or "12 s"; "–" for nothing to show. */
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "–";
  const s = Math.max(0, Math.round(seconds));
  if (s >= 3600) return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
  if (s >= 60) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
  return `${s} s`;
}

/** A run's elapsed seconds (to its end, or to now while it runs) and, while it runs, the ETA that its
 * progress so far extrapolates to (null before any progress). */
export function runTimes(run, now = Date.now()) {
  if (!run.started_at) return { elapsed: null, eta: null };
  const end = run.status === "running" ? now : run.finished_at ? Date.parse(run.finished_at) : null;
  if (end === null) return { elapsed: null, eta: null };
  const elapsed = (end - Date.parse(run.started_at)) / 1000;
  const fraction = Number(run.progress) || 0;
  const eta = run.status === "running" && fraction > 0 && fraction < 1 ? (elapsed * (1 - fraction)) / fraction : null;
  return { elapsed, eta };
}
