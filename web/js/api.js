// The lab's HTTP API as the dashboard uses it: the operator token, JSON requests, the event stream.

const TOKEN_KEY = "alan.operatorToken";

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

export function getToken() {
  return localStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(token) {
  localStorage.setItem(TOKEN_KEY, token.trim());
}

/**
 * Checks the token and trades it for the session cookie (HttpOnly, SameSite=Strict, Path=/api, at most
 * 12 h) that <img> sources and the event stream then carry, so that no token goes into a URL.
 * Resolves to the operator; rejects with ApiError 401/403 when the token is refused.
 */
export const openSession = () => request("POST", "/session");

/** Signs out: the server clears the session cookie, and the token is forgotten. */
export async function signOut() {
  try {
    await fetch("/api/session", { method: "DELETE" });
  } finally {
    localStorage.removeItem(TOKEN_KEY);
  }
}

function headers(extra = {}) {
  const token = getToken();
  return token ? { Authorization: `Bearer ${token}`, ...extra } : extra;
}

async function errorMessage(response) {
  try {
    const body = await response.json();
    if (typeof body.detail === "string") return body.detail;
    if (Array.isArray(body.detail)) return body.detail.map((d) => `${(d.loc || []).join(".")}: ${d.msg}`).join("; ");
    return JSON.stringify(body);
  } catch {
    return response.statusText;
  }
}

export async function request(method, path, body) {
  const init = { method, headers: headers() };
  if (body instanceof FormData) {
    init.body = body;
  } else if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers["Content-Type"] = "application/json";
  }
  const response = await fetch(`/api${path}`, init);
  if (!response.ok) throw new ApiError(response.status, await errorMessage(response));
  if (response.status === 204) return null;
  const type = response.headers.get("Content-Type") || "";
  return type.includes("json") ? response.json() : response.text();
}

/** A file behind the token (an <a href> cannot send it): the body as a Blob and the name the server gives it. */
export async function download(path) {
  const response = await fetch(`/api${path}`, { headers: headers() });
  if (!response.ok) throw new ApiError(response.status, await errorMessage(response));
  const disposition = response.headers.get("Content-Disposition") || "";
  const match = disposition.match(/filename="?([^";]+)"?/);
  return { blob: await response.blob(), filename: match ? match[1] : "download" };
}

export const get = (path) => request("GET", path);
export const post = (path, body) => request("POST", path, body ?? {});
export const put = (path, body) => request("PUT", path, body);

export function query(params) {
  const search = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value === undefined || value === null || value === "") continue;
    if (Array.isArray(value)) value.forEach((v) => search.append(key, v));
    else search.append(key, value);
  }
  const text = search.toString();
  return text ? `?${text}` : "";
}

/** Image URLs: <img> cannot send headers; the session cookie (openSession) authenticates them. */
export const frameUrl = (trajectoryId, t) => `/api/trajectories/${trajectoryId}/frames/${t}.png`;
export const overlayUrl = (trajectoryId, t) => `/api/trajectories/${trajectoryId}/change/${t}/overlay.png`;
export const goalImageUrl = (goalId) => `/api/goals/${goalId}/image.png`;

/**
 * Follows the job event stream (Server-Sent Events) with the token in a header, which EventSource
 * cannot send; reconnects after a pause when the stream ends. Returns a function that stops it.
 */
export function followEvents(onEvent, onState = () => {}) {
  let controller = null;
  let stopped = false;
  let lastId = null;
  async function connect() {
    while (!stopped) {
      controller = new AbortController();
      try {
        const extra = lastId === null ? {} : { "Last-Event-ID": lastId };
        const response = await fetch("/api/jobs/events", { headers: headers(extra), signal: controller.signal });
        if (!response.ok) throw new ApiError(response.status, await errorMessage(response));
        onState("open");
        const reader = response.body.pipeThrough(new TextDecoderStream()).getReader();
        let buffer = "";
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buffer += value.replaceAll("\r\n", "\n");
          let cut;
          while ((cut = buffer.indexOf("\n\n")) >= 0) {
            const block = buffer.slice(0, cut);
            buffer = buffer.slice(cut + 2);
            const event = parseEvent(block);
            if (event && event.id !== null) lastId = event.id;
            if (event) onEvent(event);
          }
        }
      } catch (error) {
        if (stopped) return;
        onState("error", error);
      }
      await new Promise((resolve) => setTimeout(resolve, 2000));
    }
  }
  connect();
  return () => {
    stopped = true;
    if (controller) controller.abort();
  };
}

function parseEvent(block) {
  let type = "message";
  let id = null;
  const data = [];
  for (const line of block.split("\n")) {
    if (line.startsWith(":")) continue;
    if (line.startsWith("event:")) type = line.slice(6).trim();
    else if (line.startsWith("id:")) id = line.slice(3).trim();
    else if (line.startsWith("data:")) data.push(line.slice(5).replace(/^ /, ""));
  }
  if (!data.length) return null;
  try {
    return { type, id, data: JSON.parse(data.join("\n")) };
  } catch {
    return { type, id, data: data.join("\n") };
  }
}
