// End-to-end: the WiFi survey in the simulator. `nfnav serve --map autolab16` (four access
// points with planted models); in the browser the survey panel starts a survey, a run drives
// the robot to the goal, the survey stops; every access point's fitted model is the planted
// one within its noise (4 standard errors, the server's own); the bound heat map is drawn
// over the map; the suggested access point lowers the mean bound (the server's number, and
// the heat map with that candidate gives the same); dragging the candidate changes it.
import { spawn } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, passed, requireBrowser,
  restClient, serverUp, step, waitFor, watchErrors,
} from "./lib.mjs";

const SCREENSHOT = process.env.NFNAV_SURVEY_SCREENSHOT ?? "/tmp/nfnav-console-survey.png";

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const call = restClient(base);
  const api = async (method, path) => (await call(method, path)).body;
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-survey-profile-"));
  const server = spawn(
    join(ROOT, ".venv", "bin", "nfnav"),
    ["serve", "--port", String(port), "--token", TOKEN, "--speed", "8", "--map", "autolab16", "--no-3d"],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  let context;
  const errors = [];
  try {
    await serverUp(base, 40000);
    context = await launchBrowser(profile, 1600);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);
    await op.goto(`${base}/?token=${TOKEN}`);
    const canvas = op.locator("#map-canvas");
    await op.locator("#survey-state", { hasText: "no survey" }).waitFor();

    await step("survey: the heat map of the map's access points is drawn before any survey", async () => {
      await op.locator("#survey-mean", { hasText: "mean bound" }).waitFor();
      await waitFor("heat cells on the map", async () => Number(await canvas.getAttribute("data-heat-cells")) === 32 * 32);
    });

    let survey;
    await step("survey: recorded while a run drives the robot to the goal", async () => {
      await op.click("#survey-start");
      await op.locator("#survey-state", { hasText: "recording" }).waitFor();
      check((await call("POST", "/api/run/start")).status === 200, "the run did not start");
      await waitFor("the run to finish", async () => (await api("GET", "/api/state")).run_state === "finished", 60000);
      await op.click("#survey-stop");
      await op.locator("#survey-state", { hasText: "stopped" }).waitFor();
      survey = await api("GET", "/api/survey");
      check(!survey.active && survey.n_samples > 1000, `${survey.n_samples} samples, active ${survey.active}`);
      const shown = Number(await op.locator("#survey-state").getAttribute("data-samples"));
      check(shown === survey.n_samples, `the panel shows ${shown} samples, the server has ${survey.n_samples}`);
    });

    await step("survey: every access point's model is the planted one within its noise", async () => {
      const truth = new Map(survey.truth.aps.map((a) => [a.name, a]));
      check(survey.fits.length === truth.size, `${survey.fits.length} fits for ${truth.size} access points`);
      for (const f of survey.fits) {
        const t = truth.get(f.name);
        const dp = Math.abs(f.p0_dbm - t.p0_dbm);
        const dg = Math.abs(f.gamma - t.gamma);
        check(dp <= 4 * f.p0_se_db, `${f.name}: P0 ${f.p0_dbm.toFixed(2)} vs ${t.p0_dbm} (se ${f.p0_se_db.toFixed(2)})`);
        check(dg <= 4 * f.gamma_se, `${f.name}: γ ${f.gamma.toFixed(3)} vs ${t.gamma} (se ${f.gamma_se.toFixed(3)})`);
        check(Math.abs(f.sigma_db - t.sigma_db) <= 0.3, `${f.name}: σ ${f.sigma_db.toFixed(2)} vs ${t.sigma_db}`);
      }
      await waitFor("the fit table", async () => (await op.locator("#survey-fits tbody tr").count()) === truth.size);
      check(Number(await op.locator("#survey-plot").getAttribute("data-points")) > 100, "the RSSI plot has no points");
    });

    let suggestion;
    await step("survey: the suggested access point lowers the mean bound (the server's number)", async () => {
      const base0 = await api("GET", "/api/survey/heatmap");
      await op.click("#survey-suggest");
      await op.locator("#survey-suggested", { hasText: "suggested AP" }).waitFor({ timeout: 20000 });
      const shownMean = Number(await op.locator("#survey-suggested").getAttribute("data-mean"));
      const shownBase = Number(await op.locator("#survey-suggested").getAttribute("data-base"));
      suggestion = await api("GET", "/api/survey/suggest");
      check(Math.abs(shownMean - suggestion.mean_bound_m) < 1e-9, `panel ${shownMean}, server ${suggestion.mean_bound_m}`);
      check(Math.abs(shownBase - base0.mean_bound_m) < 1e-9, `base ${shownBase}, heat map ${base0.mean_bound_m}`);
      check(suggestion.mean_bound_m < base0.mean_bound_m, `mean bound ${base0.mean_bound_m} -> ${suggestion.mean_bound_m}`);
      const q = `candidate_x_m=${suggestion.x_m}&candidate_y_m=${suggestion.y_m}`;
      const withIt = await api("GET", `/api/survey/heatmap?${q}`);
      check(Math.abs(withIt.mean_bound_m - suggestion.mean_bound_m) < 1e-9, `heat map with it ${withIt.mean_bound_m}`);
    });

    await step("survey: dragging the candidate access point changes the map and the mean bound", async () => {
      await op.click("#survey-candidate"); // placed on the suggestion
      await op.locator("#survey-candidate-mean", { hasText: "with the candidate" }).waitFor();
      const atSuggestion = Number(await op.locator("#survey-candidate-mean").getAttribute("data-mean"));
      check(Math.abs(atSuggestion - suggestion.mean_bound_m) < 1e-6, `candidate on the suggestion: ${atSuggestion}`);
      const [px, py] = (await waitFor("the candidate drawn", () => canvas.getAttribute("data-candidate-px"))).split(",").map(Number);
      const box = await canvas.boundingBox();
      await op.mouse.move(box.x + px, box.y + py);
      await op.mouse.down();
      for (let i = 1; i <= 8; i++) await op.mouse.move(box.x + px - 20 * i, box.y + py + 12 * i);
      await op.mouse.up();
      const moved = await waitFor("a new mean bound", async () => {
        const m = Number(await op.locator("#survey-candidate-mean").getAttribute("data-mean"));
        return Math.abs(m - atSuggestion) > 1e-6 ? m : null;
      });
      check(moved >= suggestion.mean_bound_m - 1e-9, `a dragged candidate beat the suggestion: ${moved}`);
      const pose = await canvas.getAttribute("data-candidate-px");
      check(pose !== `${px.toFixed(1)},${py.toFixed(1)}`, "the candidate did not move on the map");
      await op.screenshot({ path: SCREENSHOT, fullPage: true });
    });

    await step("survey: the export is the survey", async () => {
      const r = await fetch(`${base}/api/survey/export?format=csv`);
      const lines = (await r.text()).trim().split("\n");
      check(lines.length === survey.n_samples + 1, `${lines.length - 1} CSV rows for ${survey.n_samples} samples`);
    });
    passed("survey", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server] });
  }
}

main();
