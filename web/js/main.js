// Entry point of the dashboard: the operator token, page routing, the shared event stream.

import { ApiError, followEvents, get, getToken, openSession, setToken, signOut } from "./api.js";
import { GoalsPage } from "./goals.js";
import { ExplorePage } from "./explore.js";
import { LabelPage } from "./label.js";
import { RunsPage } from "./runs.js";
import { loadCatalog, toast } from "./ui.js";

async function checkToken() {
  const dialog = document.getElementById("token-dialog");
  const error = document.getElementById("token-error");
  const token = getToken();
  if (token) {
    try {
      const me = await openSession();
      document.getElementById("operator").textContent = `operator: ${me.name}`;
      return;
    } catch (caught) {
      if (!(caught instanceof ApiError && (caught.status === 401 || caught.status === 403))) throw caught;
      error.textContent = "The saved token was refused.";
    }
  }
  dialog.showModal();
  await new Promise((resolve) => {
    document.getElementById("token-form").addEventListener(
      "submit",
      () => {
        setToken(document.getElementById("token-input").value);
        resolve();
      },
      { once: true },
    );
  });
  return checkToken();
}

function route(pages) {
  const name = (location.hash || "#runs").slice(1).split("?")[0];
  for (const [key, page] of Object.entries(pages)) {
    const active = key === name;
    document.getElementById(`page-${key}`).classList.toggle("active", active);
    document.querySelector(`nav a[data-page=${key}]`).classList.toggle("active", active);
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
  document.getElementById("token-change").addEventListener("click", () => {
    signOut().finally(() => location.reload());
  });
  // The catalogue is public: it is fetched while the operator's token is checked.
  await Promise.all([checkToken(), loadCatalog()]);

  const pages = {
    runs: new RunsPage(),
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
