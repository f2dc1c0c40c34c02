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

// Sign-in: a token is checked with POST /api/session before it is kept. That answers with the operator and
// sets the session cookie (HttpOnly, SameSite=Strict, Path=/api, at most 12 h) which <img> sources and
// the event stream then carry, so that no token goes into a URL; changes still send the token itself.

/** The lab did not answer at all (not running, or the network is down). */
export class NetworkError extends Error {}

export function clearToken() {
  localStorage.removeItem(TOKEN_KEY);
}

/** Signing out: the server clears the session cookie (a refused token's cookie is refused anyway). */
export const closeSession = () => fetch("/api/session", { method: "DELETE" }).catch(() => {});

/** The operator ``token`` belongs to, without keeping it (its session cookie is set): ApiError (401 or 403 for a
 * refused token) or NetworkError. */
export async function operatorOf(token) {
  let response;
  try {
    response = await fetch("/api/session", { method: "POST", headers: { Authorization: `Bearer ${token.trim()}` } });
  } catch (error) {
    throw new NetworkError(error.message);
  }
  if (!response.ok) throw new ApiError(response.status, await errorMessage(response));
  return response.json();
}

function headers(extra = {}) {
  const token = getToken();
  return token ? { Authorization: `Bearer ${token}`, ...extra } : extra;
}

async function errorMessage(response) {
  try {
    const body = await response.json();
    if (typeof body.detail === "string") return body.detail;
    if (Array.isArray(body.detail)) return body.detail.map(humanise).join(" ");
    return JSON.stringify(body);
  } catch {
    return response.statusText;
  }
}

const LIMITS = {
  less_than_equal: (ctx) => `must be at most ${ctx.le}`,
  greater_than_equal: (ctx) => `must be at least ${ctx.ge}`,
  less_than: (ctx) => `must be less than ${ctx.lt}`,
  greater_than: (ctx) => `must be more than ${ctx.gt}`,
  too_short: (ctx) => `needs at least ${ctx.min_length} ${ctx.min_length === 1 ? "entry" : "entries"}`,
  too_long: (ctx) => `takes at most ${ctx.max_length} entries`,
  string_too_short: (ctx) => `needs at least ${ctx.min_length} characters`,
  string_too_long: (ctx) => `must be at most ${ctx.max_length} characters`,
  missing: () => "is required",
  int_parsing: () => "must be a whole number",
  int_type: () => "must be a whole number",
  int_from_float: () => "must be a whole number",
  literal_error: (ctx) => `must be one of ${ctx.expected}`,
  enum: (ctx) => `must be one of ${ctx.expected}`,
};

/** One FastAPI validation error as a sentence: "Trajectories must be at most 10000." */
export function humanise(error) {
  const place = (error.loc || []).filter((part) => !["body", "query", "path", "form"].includes(part));
  const field = place.filter((part) => typeof part === "string").pop() || "The request";
  const item = place.find((part) => typeof part === "number");
  const name = field.replaceAll("_", " ").replace(/^./, (c) => c.toUpperCase()) + (item === undefined ? "" : ` (entry ${item + 1})`);
  const phrase = LIMITS[error.type];
  const text = phrase ? phrase(error.ctx || {}) : null;
  return text ? `${name} ${text}.` : `${name}: ${String(error.msg || "is not valid").replace(/^Value error, /, "")}.`;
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

/** Image URLs: <img> cannot send headers; the session cookie that operatorOf set authenticates them. */
export const frameUrl = (trajectoryId, t) => `/api/trajectories/${trajectoryId}/frames/${t}.png`;
export const overlayUrl = (trajectoryId, t) => `/api/trajectories/${trajectoryId}/change/${t}/overlay.png`;
export const goalImageUrl = (goalId) => `/api/goals/${goalId}/image.png`;
/** Step t re-rendered for people at ``size`` pixels, and the change heat map over it. */
export const renderUrl = (trajectoryId, t, size = 384) => `/api/trajectories/${trajectoryId}/render/${t}.png?size=${size}`;
export const heatUrl = (trajectoryId, t, size = 384) => `/api/trajectories/${trajectoryId}/change/${t}/heat.png?size=${size}`;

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
