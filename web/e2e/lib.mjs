// Shared pieces of the end-to-end scripts: the browser, waiting, steps and checks.
import { createServer } from "node:net";
import { resolve } from "node:path";

export const ROOT = resolve(import.meta.dirname, "..", "..");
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
