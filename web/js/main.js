// Entry point of the dashboard: sign-in, page routing, the shared event stream.

import {
  ApiError,
  clearToken,
  closeSession,
  followEvents,
  get,
  getToken,
  NetworkError,
  operatorOf,
  setToken,
} from "./api.js";
import { GoalsPage } from "./goals.js";
import { ExplorePage } from "./explore.js";
import { LabelPage } from "./label.js";
import { RunPage } from "./run.js";
import { RunsPage } from "./runs.js";
import { loadCatalog, toast } from "./ui.js";

/** The lab answered that the token is no good: 401 (none it knows) or 403 (not a valid one). */
const refused = (error) => error instanceof ApiError && (error.status === 401 || error.status === 403);

/** Why a token did not sign in, in words an operator can act on. */
export function signInProblem(error, saved) {
  if (error instanceof NetworkError) return "The lab did not answer (is alan serve running, and is this its address?). Try again.";
  if (refused(error)) {
    return saved
      ? `The token saved in this browser is no longer accepted (${error.status}), so it was removed. Paste a current one.`
      : `That token was refused (${error.status}: ${error.message}). Check it was copied whole, or ask for a new one (alan operator add NAME).`;
  }
  return `The lab could not check the token (${error.message}).`;
}

/** Resolves with the operator once a token works; the sign-in panel stays until then. A saved token
 * that is now refused is removed; one that could not be checked (no answer) is kept. */
async function signIn() {
  const panel = document.getElementById("signin");
  const form = document.getElementById("signin-form");
  const input = document.getElementById("signin-token");
  const error = document.getElementById("signin-error");
  const saved = getToken();
  if (saved) {
    try {
      return await operatorOf(saved);
    } catch (caught) {
      if (refused(caught)) clearToken();
      error.textContent = signInProblem(caught, true);
    }
  }
  panel.hidden = false;
  input.focus();
  return new Promise((resolve) => {
    form.addEventListener("submit", async (event) => {
      event.preventDefault();
      const button = document.getElementById("signin-submit");
      button.disabled = true;
      error.textContent = "";
      try {
        const operator = await operatorOf(input.value);
        setToken(input.value);
        input.value = "";
        panel.hidden = true;
        resolve(operator);
      } catch (caught) {
        error.textContent = signInProblem(caught, false);
        input.select();
      } finally {
        button.disabled = false;
      }
    });
  });
}

function route(pages) {
  const name = (location.hash || "#runs").slice(1).split("?")[0];
  for (const [key, page] of Object.entries(pages)) {
    const active = key === name;
    document.getElementById(`page-${key}`).classList.toggle("active", active);
    const link = document.querySelector(`nav a[data-page=${key}]`);
    if (link) link.classList.toggle("active", active || (key === "runs" && name === "run"));
    if (active) page.show();
  }
}

async function main() {
  const viserLink = document.getElementById("viser-link");
  get("/health")
    .then((health) => {
      const port = health.viser_port || 8080;
      viserLink.href = `${location.protocol}//${location.hostname}:${port}/`;
    })
    .catch(() => toast("The lab's API does not answer."));
  const signOut = document.getElementById("sign-out");
  signOut.addEventListener("click", () => {
    clearToken();
    closeSession().finally(() => location.reload());
  });
  // The catalogue is public: it is fetched while the operator signs in.
  const [operator] = await Promise.all([signIn(), loadCatalog()]);
  document.getElementById("operator").textContent = `operator: ${operator.name}`;
  signOut.hidden = false;
  document.getElementById("nav").hidden = false;
  document.getElementById("app").hidden = false;

  const pages = {
    runs: new RunsPage(),
    run: new RunPage(),
    label: new LabelPage(),
    explore: new ExplorePage(),
    goals: new GoalsPage(),
  };
  followEvents((event) => {
    for (const page of Object.values(pages)) page.onEvent(event);
  });
  window.addEventListener("hashchange", () => route(pages));
  route(pages);
}

main().catch((error) => toast(`Error: ${error.message}`));
