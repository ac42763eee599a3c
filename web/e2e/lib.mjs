// Shared pieces of the end-to-end scripts: the browser, waiting, steps and checks.
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import { chromium } from "playwright-core";

export const ROOT = resolve(import.meta.dirname, "..", "..");

// `nfnav serve` keeps its data (run history, parameters) in the user's data folder unless
// told otherwise: every server a script spawns (they inherit this environment) writes into a
// temporary one instead, removed when the script ends. A script may still pass --data-dir.
export const DATA_DIR = mkdtempSync(join(tmpdir(), "nfnav-e2e-data-"));
process.env.NFNAV_DATA_DIR = DATA_DIR;
process.on("exit", () => rmSync(DATA_DIR, { recursive: true, force: true }));
export const CHROMIUM = process.env.NFNAV_CHROMIUM ?? "/usr/bin/chromium";
export const TOKEN = "e2e-token";
export const FLAGS = [
  "--headless",
  "--no-sandbox",
  "--disable-gpu",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
];

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export function freePort() {
  return new Promise((ok) => {
    const s = createServer();
    s.listen(0, "127.0.0.1", () => {
      const { port } = s.address();
      s.close(() => ok(port));
    });
  });
}

export async function waitFor(what, pred, timeoutMs = 15000) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await pred();
    if (last) return last;
    await sleep(100);
  }
  throw new Error(`timed out waiting for ${what}`);
}

export const failures = { count: 0 };
export async function step(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    console.log(`ok   ${name} (${Date.now() - t0} ms)`);
  } catch (err) {
    failures.count++;
    console.log(`FAIL ${name}: ${err.message}`);
    throw err;
  }
}

export function check(cond, message) {
  if (!cond) throw new Error(message);
}


// Resolve with the rest of the first stdout line of `child` that starts with `prefix`.
export function lineStartingWith(child, prefix, timeoutMs = 15000) {
  return new Promise((ok, fail) => {
    let buffer = "";
    const timer = setTimeout(() => fail(new Error(`no "${prefix}" line within ${timeoutMs} ms`)), timeoutMs);
    child.stdout.on("data", (chunk) => {
      buffer += chunk.toString();
      for (const line of buffer.split("\n")) {
        if (line.startsWith(prefix)) {
          clearTimeout(timer);
          ok(line.slice(prefix.length).trim());
        }
      }
    });
    child.on("exit", (code) => fail(new Error(`exited with ${code} before "${prefix}"`)));
  });
}

// Record the console errors of `page` (as `who`) into `errors`.
export function watchErrors(page, who, errors) {
  page.on("console", (m) => {
    if (m.type() === "error") errors.push(`${who}: ${m.text()}`);
  });
  page.on("pageerror", (e) => errors.push(`${who}: ${e.message}`));
}

// Debian's Chromium, or a clear failure saying how to install it (exit status 1).
export function requireBrowser() {
  if (!existsSync(CHROMIUM)) {
    console.log(`FAIL no browser at ${CHROMIUM}: run 'make browser' (apt-get install chromium)`);
    process.exit(1);
  }
}

// The browser with a profile of its own, headless, 1400 px wide and `height` tall.
export function launchBrowser(profile, height = 860) {
  return chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: FLAGS,
    viewport: { width: 1400, height },
  });
}

// REST as a script calls it (the token, a client id): `call(method, path, body)` answers
// `{ status, body }`, the body parsed from JSON.
export function restClient(base) {
  return async (method, path, body) => {
    const r = await fetch(base + path, {
      method,
      headers: { Authorization: `Bearer ${TOKEN}`, "Content-Type": "application/json", "X-Nfnav-Client": "e2e-script" },
      body: body === undefined ? undefined : JSON.stringify(body),
    });
    return { status: r.status, body: await r.json() };
  };
}

// The end of a script's steps: no console errors, then its verdict line.
export function passed(name, errors) {
  check(errors.length === 0, `console errors:\n${errors.join("\n")}`);
  console.log(`e2e${name ? ` ${name}` : ""}: all steps passed`);
}

// A step that threw: counted once, its message shown unless a check already said why.
export function failedWith(err) {
  if (failures.count === 0) console.log(`FAIL ${err.message}`);
  failures.count++;
}

// Until the console at `base` answers (GET /api/session).
export function serverUp(base, timeoutMs = 15000) {
  return waitFor(
    "the server",
    async () => {
      try {
        return (await fetch(`${base}/api/session`)).ok;
      } catch {
        return false;
      }
    },
    timeoutMs,
  );
}

// The end of every script: close the browser, stop the console(s) it started (SIGTERM: they
// shut down cleanly), end the emulators (SIGKILL), remove its temporary folders, and exit
// with the steps' verdict.
export async function finish({ context, stop = [], kill = [], remove = [] }) {
  await context?.close();
  for (const child of stop) child?.kill("SIGTERM");
  for (const child of kill) child?.kill("SIGKILL");
  for (const folder of remove) if (folder) rmSync(folder, { recursive: true, force: true });
  process.exit(failures.count === 0 ? 0 : 1);
}
