// End-to-end: the tuning panel (playwright-core, Debian's Chromium). Starts `nfnav serve`
// with a data folder and a run under way, opens the panel on goal seeking, drags the CE
// term's centre on its plot, sees the draft checked by the server and applied as a new
// version, the server's live networks (GET /api/params/membership) give the new centre and
// the panel's degree at the input the navigator was fed matches it; a bad width typed in is
// refused before anything is sent; Defaults and Undo; the localiser's noises likewise; the
// set saved to the data folder. Fails on any console error of the page.
import { spawn } from "node:child_process";
import { existsSync, mkdtempSync, readFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, passed, requireBrowser,
  restClient, serverUp, step, waitFor, watchErrors,
} from "./lib.mjs";

const SCREENSHOT = process.env.NFNAV_TUNING_SCREENSHOT ?? "/tmp/nfnav-console-tuning.png";
const NET = "goal_seeking";
const INPUT = "heading_error_deg";
const CHART = `#tun-charts .tun-chart[data-net=${NET}][data-input=${INPUT}]`;

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const maps = mkdtempSync(join(tmpdir(), "nfnav-e2e-maps-"));
  const data = mkdtempSync(join(tmpdir(), "nfnav-e2e-data-"));
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-profile-"));
  const server = spawn(
    join(ROOT, ".venv", "bin", "nfnav"),
    ["serve", "--port", String(port), "--token", TOKEN, "--speed", "1", "--maps-dir", maps, "--data-dir", data, "--no-3d"],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  const api = restClient(base);
  const ce = async () => (await api("GET", "/api/params/membership")).body.terms[NET][INPUT].CE.params;
  const version = async (page) => Number(await page.locator("#tun-version").getAttribute("data-version"));
  let context;
  const errors = [];
  try {
    await serverUp(base, 60000);
    const defaults = (await api("GET", "/api/params/membership/defaults")).body.terms[NET][INPUT].CE.params;
    check(JSON.stringify(await ce()) === JSON.stringify(defaults), "the live CE is not the package's at the start");

    context = await launchBrowser(profile, 1000);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);

    await step("open the page, run, and the tuning panel on goal seeking", async () => {
      await op.goto(`${base}/?token=${TOKEN}`);
      await op.locator("#status-conn", { hasText: "connected" }).waitFor();
      const r = await api("POST", "/api/run/start");
      check(r.status === 200, `run/start answered ${r.status}: ${JSON.stringify(r.body)}`);
      await op.selectOption("#tun-net", NET);
      await op.locator(`${CHART} canvas`).waitFor();
      await op.locator("#panel-tuning").scrollIntoViewIfNeeded();
      await op.locator(`${CHART} .tun-handle[data-term=CE][data-which=centre]`).waitFor();
      await op.locator("#tun-version", { hasText: "defaults" }).waitFor();
    });

    let centre = 0;
    let before = 0;
    await step("drag CE's centre: the draft is checked by the server, nothing applied yet", async () => {
      before = await version(op);
      const handle = op.locator(`${CHART} .tun-handle[data-term=CE][data-which=centre]`);
      const box = await handle.boundingBox();
      check(box !== null, "the CE centre handle has no box");
      const x = box.x + box.width / 2;
      const y = box.y + box.height / 2;
      await op.mouse.move(x, y);
      await op.mouse.down();
      await op.mouse.move(x + 20, y, { steps: 4 });
      await op.mouse.move(x + 45, y, { steps: 4 });
      await op.mouse.up();
      await op.locator("#tun-status[data-ok=true]", { hasText: "valid (checked by the server)" }).waitFor();
      centre = Number(await op.locator("#tun-param-0").inputValue());
      check(centre > defaults[0] + 1, `the dragged centre ${centre} did not move right of ${defaults[0]}`);
      check(JSON.stringify(await ce()) === JSON.stringify(defaults), "a draft reached the navigator before Apply");
      check((await version(op)) === before, "the version changed before Apply");
    });

    await step("apply: a new version, the server's networks have the new centre", async () => {
      await op.click("#tun-apply");
      await waitFor("the next version in the panel", async () => (await version(op)) === before + 1);
      const live = await ce();
      check(Math.abs(live[0] - centre) < 1e-9 && live[1] === defaults[1], `the server's CE is ${live}, not [${centre}, ${defaults[1]}]`);
      check((await api("GET", "/api/params")).body.version === before + 1, "/api/params has another version");
      await op.locator("#tun-status", { hasText: `version ${before + 1}` }).waitFor();
    });

    await step("the input the navigator is fed: a line on the plot and CE's degree there", async () => {
      const chart = op.locator(CHART);
      await waitFor("an input value on the plot", async () => ((await chart.getAttribute("data-input-value")) ?? "") !== "");
      const x = Number(await chart.getAttribute("data-input-value"));
      const shown = Number(await chart.locator(".tun-term[data-term=CE]").getAttribute("data-degree"));
      const want = Math.exp(-(((x - centre) / defaults[1]) ** 2));
      check(Math.abs(shown - want) < 0.01, `CE's degree at ${x} is ${shown}, the applied term gives ${want.toFixed(3)}`);
    });

    await step("a bad width typed in is refused before anything is sent", async () => {
      await op.fill("#tun-param-1", "-3");
      await op.locator("#tun-status[data-ok=false]", { hasText: "width a must be > 0" }).waitFor();
      check(await op.locator("#tun-apply").isDisabled(), "Apply is enabled on a bad draft");
      await op.click("#tun-discard");
      await waitFor("the draft discarded", async () => (await op.locator("#tun-status").getAttribute("data-ok")) === "true");
      check((await op.locator("#tun-param-1").inputValue()) === String(defaults[1]), "Discard left the typed width");
    });

    await step("defaults, undo, defaults: the server follows", async () => {
      await op.click("#tun-defaults");
      await waitFor("the defaults applied", async () => JSON.stringify(await ce()) === JSON.stringify(defaults));
      await waitFor("the version after Defaults", async () => (await version(op)) === before + 2);
      await op.click("#tun-undo");
      await waitFor("the dragged centre back", async () => Math.abs((await ce())[0] - centre) < 1e-9);
      await op.click("#tun-defaults");
      await waitFor("the defaults again", async () => JSON.stringify(await ce()) === JSON.stringify(defaults));
      await op.locator("#tun-version", { hasText: "defaults" }).waitFor();
    });

    await step("the localiser's noises: checked, applied, back to the defaults", async () => {
      const key = "position.r_rssi_db2";
      const noise = async () => (await api("GET", "/api/params/localiser")).body.noises[key];
      const dflt = (await api("GET", "/api/params/localiser/defaults")).body.noises[key];
      const box = op.locator(`#tun-noises input[data-key="${key}"]`);
      await box.fill("-1");
      await op.locator("#tun-noise-status[data-ok=false]", { hasText: ">= 0" }).waitFor();
      check(await op.locator("#tun-noise-apply").isDisabled(), "Apply is enabled on a negative noise");
      await box.fill("25");
      await op.locator("#tun-noise-status[data-ok=true]", { hasText: "valid (checked by the server)" }).waitFor();
      await op.click("#tun-noise-apply");
      await waitFor("the noise applied", async () => (await noise()) === 25);
      await op.click("#tun-noise-defaults");
      await waitFor("the default noise back", async () => (await noise()) === dflt);
    });

    await step("save the set to the data folder", async () => {
      await op.fill("#tun-save-name", "e2e-set");
      await op.click("#tun-save");
      await op.locator("#tun-saved[data-path]").waitFor();
      const path = await op.locator("#tun-saved").getAttribute("data-path");
      check(path === join(data, "params", "e2e-set.json"), `saved to ${path}`);
      check(existsSync(path), `${path} is not there`);
      const doc = JSON.parse(readFileSync(path, "utf-8"));
      check(doc.format === "nfnav-params" && doc.controllers.bbfh.membership[NET][INPUT].CE.params[0] === defaults[0], "the saved set is not the current one");
      await op.locator("#tun-download", { hasText: "e2e-set.json" }).waitFor();
      await op.locator("#panel-tuning").screenshot({ path: SCREENSHOT });
    });

    console.log(`screenshot: ${SCREENSHOT}`);
    passed("tuning", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], remove: [maps, data, profile] });
  }
}

main();
