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

/** Runs as the queue, the charts and the goal page show them: "#3 alan kitchen1/cabinet seed 0". */
export function runLabel(run, blind = false) {
  const method = blind ? "" : ` ${run.method}`;
  return `#${run.id}${method} ${run.kitchen}/${run.target} seed ${run.seed}`;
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
