// Small shared pieces of the dashboard: the lab's catalogue, the confirmation toast, form helpers.

/** The fixed catalogue of the lab (shared/DESIGN.md, "Fixed contracts"). */
export const KITCHENS = {
  kitchen1: ["cabinet", "knife", "pan"],
  kitchen2: ["shelf", "pot", "fridge"],
};
export const METHODS = ["alan", "ec", "awr", "lexa", "random"];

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
  kitchenSelect.replaceChildren(...Object.keys(KITCHENS).map((k) => new Option(k, k)));
  const fillTargets = () => {
    targetSelect.replaceChildren(...KITCHENS[kitchenSelect.value].map((t) => new Option(t, t)));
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
