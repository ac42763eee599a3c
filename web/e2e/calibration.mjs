// End-to-end: the magnetometer calibration wizard on the emulated hub. `nfnav emulate p3at`
// carries a sensor hub whose magnetometer has a planted hard and soft iron; `nfnav serve
// --backend p3at --hub URL` drives it; in the browser the wizard turns the robot once, draws
// the readings with the fitted ellipse, and the fit it shows is the planted one within the
// sensor's noise (hard iron within 0.5 µT, soft iron within 2 %); accepting shows the flags.
import { spawn } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, lineStartingWith, passed,
  requireBrowser, restClient, step, waitFor, watchErrors,
} from "./lib.mjs";

const NFNAV = join(ROOT, ".venv", "bin", "nfnav");
const SCREENSHOT = process.env.NFNAV_CALIBRATION_SCREENSHOT ?? "/tmp/nfnav-console-calibration.png";
const HARD_UT = [7.0, -5.0, 1.2];
const SOFT = [1.09, 0.05, 0.05, 0.93]; // the horizontal distortion S, row major

// S / sqrt(det S): what the fit's W undoes (its scale is not observable).
function normalisedInverse(w) {
  const [a, b, c, d] = w;
  const det = a * d - b * c;
  const inv = [d / det, -b / det, -c / det, a / det];
  const k = Math.sqrt(inv[0] * inv[3] - inv[1] * inv[2]);
  return inv.map((x) => x / k);
}

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const call = restClient(base);
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-calibration-profile-"));
  const planted = ["--mag-hard-iron", HARD_UT.join(","), "--mag-soft-iron", SOFT.join(",")];
  const emulator = spawn(
    NFNAV,
    ["emulate", "p3at", "--tcp", "0", "--hub-tcp", "0", "--map", "cluttered", ...planted],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  let server;
  let context;
  const errors = [];
  try {
    // Both listeners from the start: the two lines may come in one chunk.
    const [robotUrl, hubUrl] = await Promise.all([
      lineStartingWith(emulator, "p3at:", 30000),
      lineStartingWith(emulator, "hub:", 30000),
    ]);
    server = spawn(
      NFNAV,
      [
        "serve", "--backend", "p3at", "--port", robotUrl, "--hub", hubUrl, "--http-port", String(port),
        "--token", TOKEN, "--map", "cluttered", "--no-3d",
      ],
      { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
    );
    await lineStartingWith(server, "nfnav console:", 40000); // a busy machine starts slowly
    context = await launchBrowser(profile, 1400);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);
    await op.goto(`${base}/?token=${TOKEN}`);
    await op.locator("#status-link", { hasText: "robot connected" }).waitFor();

    await step("calibration: turning by hand, cancelled, says so and nothing moved", async () => {
      await op.click("#cal-start-hand");
      await op.locator("#cal-state", { hasText: "collecting (turn the robot)" }).waitFor();
      await op.click("#cal-cancel");
      await op.locator("#cal-state", { hasText: "cancelled" }).waitFor();
      check((await op.locator("#cal-accept").isDisabled()), "accept is offered without a fit");
    });

    await step("calibration: the wizard turns the robot once and fits the planted iron", async () => {
      await op.fill("#cal-rate", "40");
      await op.click("#cal-start-drive");
      await op.locator("#cal-state", { hasText: "(the robot turns)" }).waitFor();
      await waitFor("the robot turning", async () => (await (await fetch(`${base}/api/state`)).json()).turn_rate_radps > 0.3, 8000);
      await op.locator("#cal-state", { hasText: /^fitted/ }).waitFor({ timeout: 30000 });
      const s = await (await fetch(`${base}/api/state`)).json();
      check(s.mode === "stop", `mode ${s.mode} after the turn (stop is the default)`);
      const cal = (await call("GET", "/api/calibration")).body;
      const fit = cal.fit;
      check(fit.kind === "planar" && fit.passed, `fit ${fit.kind}, passed ${fit.passed}`);
      const dv = Math.hypot(fit.hard_iron_ut[0] - HARD_UT[0], fit.hard_iron_ut[1] - HARD_UT[1]);
      check(dv < 0.5, `hard iron ${fit.hard_iron_ut} is ${dv.toFixed(3)} µT from the planted ${HARD_UT}`);
      const w = [fit.soft_iron[0][0], fit.soft_iron[0][1], fit.soft_iron[1][0], fit.soft_iron[1][1]];
      const got = normalisedInverse(w);
      const det = SOFT[0] * SOFT[3] - SOFT[1] * SOFT[2];
      const want = SOFT.map((x) => x / Math.sqrt(det));
      const worst = Math.max(...got.map((x, i) => Math.abs(x - want[i])));
      check(worst < 0.02, `soft iron ${got.map((x) => x.toFixed(4))} vs planted ${want.map((x) => x.toFixed(4))}`);
      console.log(`     hard iron error ${dv.toFixed(3)} µT, soft iron error ${worst.toFixed(4)}, ${fit.n_samples} readings`);
      const text = await op.locator("#cal-fit").textContent();
      check(text.includes("2D ellipse") && text.includes("hard iron"), `fit numbers: ${text}`);
      check((await op.locator("#cal-progress").evaluate((e) => e.value)) === 1, "progress is not full");
      const inked = await op.locator("#cal-plot").evaluate((c) => {
        const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
        let n = 0;
        for (let i = 0; i < d.length; i += 4) if (d[i] < 200) n++;
        return n;
      });
      check(inked > 500, `the scatter drew only ${inked} dark pixels`);
    });

    await step("calibration: accepting applies it and shows the CLI flags", async () => {
      await op.click("#cal-accept");
      // Before the accept the panel already offers the flags ("accept to use: ..."): wait
      // for the accepted wording, not for the flags.
      await op.locator("#cal-flags", { hasText: /^in use; .*--soft-iron/ }).waitFor();
      const cal = (await call("GET", "/api/calibration")).body;
      check(cal.state === "accepted", `state ${cal.state}`);
      check(Math.abs(cal.in_use_hard_iron_ut[0] - cal.fit.hard_iron_ut[0]) < 1e-9, "the localiser does not use the fit");
      check((await op.locator("#cal-flags").textContent()).includes("--hard-iron"), "no --hard-iron flag shown");
    });

    await op.locator("#panel-calibration").screenshot({ path: SCREENSHOT });
    console.log(`screenshot: ${SCREENSHOT}`);
    passed("calibration", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], kill: [emulator], remove: [profile] });
  }
}

main();
