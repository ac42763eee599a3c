// End-to-end: learned behaviour networks in the console (playwright-core, Debian's Chromium).
// Starts `nfnav serve`, loads a learned wall-following network through the API (the
// hand-tuned file with its numbers changed, as nfnav train would write one, fit report and
// all), opens the Behaviours panel, sees the hand-tuned curves dashed and the learned ones
// solid, switches to the learned set and back, and loads a second file through the page's
// file input. Fails on any console error of the page.
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, passed, requireBrowser,
  restClient, serverUp, step, waitFor, watchErrors,
} from "./lib.mjs";

const BEHAVIOUR = "wall_following_left";
const LEARNED = "wf_e2e.json";
const SCREENSHOT = process.env.NFNAV_LEARNED_SCREENSHOT ?? "/tmp/nfnav-console-learned.png";

// The hand-tuned network with every membership parameter 15 % larger (a positive scale
// keeps each shape valid) and every consequent 30 % smaller: other curves, same structure.
function learnedNetwork() {
  const file = join(ROOT, "core", "nav", "params", `${BEHAVIOUR}.json`);
  const net = JSON.parse(readFileSync(file, "utf-8"));
  for (const input of net.inputs) for (const term of input.terms) term.params = term.params.map((p) => p * 1.15);
  for (const rule of net.rules) {
    for (const [out, value] of Object.entries(rule.then)) {
      rule.then[out] = typeof value === "number" ? 0.7 * value : Object.fromEntries(Object.entries(value).map(([k, v]) => [k, 0.7 * v]));
    }
  }
  net.version += 1;
  net.comment = "e2e: the hand-tuned network with its numbers changed";
  net.fit = {
    method: "hybrid",
    outputs: net.outputs,
    rmse: { train: { before: [4.1], after: [2.3] }, held_out: { before: [4.4], after: [2.9] } },
    pairs: 590,
  };
  return net;
}

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const maps = mkdtempSync(join(tmpdir(), "nfnav-e2e-maps-"));
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-profile-"));
  const server = spawn(
    join(ROOT, ".venv", "bin", "nfnav"),
    ["serve", "--port", String(port), "--token", TOKEN, "--speed", "4", "--maps-dir", maps, "--no-3d"],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  const api = restClient(base);
  const behaviour = async () => (await api("GET", `/api/behaviours/${BEHAVIOUR}`)).body;
  let context;
  const errors = [];
  try {
    await serverUp(base, 60000);

    await step("load a learned network through the API", async () => {
      const r = await api("POST", `/api/behaviours/${BEHAVIOUR}/sets?file=${LEARNED}`, learnedNetwork());
      check(r.status === 201, `POST answered ${r.status}: ${JSON.stringify(r.body)}`);
      check(r.body.active === "hand-tuned", `active is ${r.body.active} right after loading`);
      check(r.body.sets.map((s) => s.name).join() === `hand-tuned,${LEARNED}`, "the sets are not hand-tuned and the file");
    });

    context = await launchBrowser(profile, 1000);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);

    await step("open the page and the behaviour's panel", async () => {
      await op.goto(`${base}/?token=${TOKEN}`);
      await op.locator("#status-conn", { hasText: "connected" }).waitFor();
      await op.selectOption("#beh-name", BEHAVIOUR);
      await op.locator("#beh-active", { hasText: "drives on: hand-tuned" }).waitFor();
    });

    await step("both curves: hand-tuned dashed, learned solid, one chart per input", async () => {
      for (const input of ["side_force", "front_force"]) {
        const chart = op.locator(`#beh-charts .beh-chart[data-input=${input}]`);
        await chart.waitFor();
        check((await chart.getAttribute("data-hand-curves")) === "5", `${input}: not 5 hand-tuned curves`);
        check((await chart.getAttribute("data-learned-curves")) === "5", `${input}: not 5 learned curves`);
        check((await chart.getAttribute("data-learned-set")) === LEARNED, `${input}: another learned set drawn`);
        await chart.locator("canvas").waitFor();
        await chart.locator(".beh-key", { hasText: `dashed: hand-tuned, solid: ${LEARNED}` }).waitFor();
      }
      await op.locator("#beh-fit", { hasText: "held-out RMSE turn_deg 4.40 → 2.90" }).waitFor();
      await op.locator("#panel-behaviours").screenshot({ path: SCREENSHOT });
    });

    await step("switch to the learned network: the panel and the server say so", async () => {
      await op.click(`#beh-sets button[data-set="${LEARNED}"]`);
      await op.locator("#beh-active", { hasText: `drives on: ${LEARNED} (learned` }).waitFor();
      await op.locator(`#beh-sets button.active[data-set="${LEARNED}"]`).waitFor();
      check((await behaviour()).active === LEARNED, "the server does not drive on the learned network");
    });

    await step("and back to the hand-tuned one", async () => {
      await op.click('#beh-sets button[data-set="hand-tuned"]');
      await op.locator("#beh-active", { hasText: "drives on: hand-tuned" }).waitFor();
      await op.locator('#beh-sets button.active[data-set="hand-tuned"]').waitFor();
      check((await behaviour()).active === "hand-tuned", "the server still drives on the learned network");
    });

    await step("load a second file through the page", async () => {
      const net = learnedNetwork();
      net.version += 1;
      await op.setInputFiles("#beh-upload", {
        name: "wf_page.json",
        mimeType: "application/json",
        buffer: Buffer.from(JSON.stringify(net)),
      });
      await op.locator('#beh-sets button[data-set="wf_page.json"]').waitFor();
      await op.locator(".beh-chart[data-input=side_force][data-learned-set='wf_page.json']").waitFor();
      const sets = (await behaviour()).sets;
      const loaded = sets.find((s) => s.name === "wf_page.json");
      check(loaded?.origin === "upload" && loaded.loaded_by !== null, "the page's file is not an upload");
      check(!loaded.active, "loading a file switched to it");
    });

    await step("a switch made elsewhere shows in the page", async () => {
      const r = await api("PUT", `/api/behaviours/${BEHAVIOUR}`, { use: LEARNED });
      check(r.status === 200, `PUT answered ${r.status}`);
      await op.locator("#beh-active", { hasText: `drives on: ${LEARNED}` }).waitFor({ timeout: 15000 });
      await api("PUT", `/api/behaviours/${BEHAVIOUR}`, { use: "hand-tuned" });
      await op.locator("#beh-active", { hasText: "drives on: hand-tuned" }).waitFor({ timeout: 15000 });
    });

    console.log(`screenshot: ${SCREENSHOT}`);
    passed("learned", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], remove: [maps, profile] });
  }
}

main();
