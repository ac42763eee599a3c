// End-to-end on a robot: `nfnav emulate p3at` speaks ARCOS over TCP, `nfnav serve --backend
// p3at` drives it, the page shows the link; pulling the link shows why the robot stopped.
import { spawn } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, lineStartingWith, passed,
  requireBrowser, sleep, step, waitFor, watchErrors,
} from "./lib.mjs";

const NFNAV = join(ROOT, ".venv", "bin", "nfnav");
const SCREENSHOT = process.env.NFNAV_ROBOT_SCREENSHOT ?? "/tmp/nfnav-console-robot.png";

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-robot-profile-"));
  const emulator = spawn(NFNAV, ["emulate", "p3at", "--tcp", "0", "--map", "cluttered"], {
    cwd: ROOT,
    stdio: ["ignore", "pipe", "inherit"],
  });
  let server;
  let context;
  const errors = [];
  const state = async () => (await fetch(`${base}/api/state`)).json();
  try {
    const robotUrl = await lineStartingWith(emulator, "p3at:");
    server = spawn(
      NFNAV,
      [
        "serve", "--backend", "p3at", "--port", robotUrl, "--http-port", String(port),
        "--token", TOKEN, "--map", "cluttered", "--no-3d",
      ],
      { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
    );
    await lineStartingWith(server, "nfnav console:");
    context = await launchBrowser(profile);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);

    await step("robot: the page shows the link and why the robot is stopped", async () => {
      await op.goto(`${base}/?token=${TOKEN}`);
      await op.locator("#status-link", { hasText: "robot connected" }).waitFor();
      await op.locator("#status-stop", { hasText: "stop is the default mode" }).waitFor();
      check(await op.locator("#run-step").isDisabled(), "single step is offered on a robot");
    });

    await step("robot: teleop drives the emulated P3-AT", async () => {
      await op.click("#mode-teleop");
      await waitFor("teleop mode", async () => (await state()).mode === "teleop");
      await op.locator("#mode-teleop.active").waitFor();
      await op.keyboard.down("w");
      await waitFor("motion", async () => (await state()).speed_mps > 0.1, 5000);
      await op.keyboard.up("w");
      await waitFor("stop after release", async () => Math.abs((await state()).speed_mps) < 0.02, 3000);
    });

    await step("robot: the on-screen pad turns the robot while pressed", async () => {
      const left = op.locator('.pad button[data-key="a"]');
      await left.hover();
      await op.mouse.down();
      await waitFor("turning", async () => (await state()).turn_rate_radps > 0.3, 5000);
      await op.mouse.up();
      await waitFor("stop after release", async () => Math.abs((await state()).turn_rate_radps) < 0.02, 3000);
    });

    await step("robot: a pulled link stops the console and the page says why", async () => {
      await op.keyboard.down("w");
      await waitFor("motion", async () => (await state()).speed_mps > 0.1, 5000);
      const before = errors.length;
      emulator.kill("SIGKILL"); // the robot's end of the link is gone
      await op.locator("#status-stop", { hasText: /link lost|no SIP/ }).waitFor({ timeout: 3000 });
      // The key is still held, but the page has seen the session leave teleop: it stops
      // sending (one command may have been in flight when the state arrived).
      await sleep(150);
      let sent = 0;
      const count = (r) => {
        if (r.url().endsWith("/api/teleop")) sent++;
      };
      op.on("request", count);
      await sleep(600);
      op.off("request", count);
      check(sent === 0, `${sent} teleop commands sent after the session left teleop`);
      await op.keyboard.up("w");
      const s = await state();
      check(s.mode === "stop", `mode is ${s.mode} after the link was lost`);
      check(s.link.state !== "connected", `link is ${s.link.state}`);
      await op.locator("#status-link:not(.ok)").waitFor();
      await sleep(200);
      // A key-repeat command already in flight when the session left teleop is refused
      // (409: "switch to teleop first"); that refusal is the server doing its job.
      const late = errors.splice(before).filter((e) => !e.includes("status of 409"));
      errors.push(...late);
    });

    await op.screenshot({ path: SCREENSHOT });
    console.log(`screenshot: ${SCREENSHOT}`);
    passed("robot", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], kill: [emulator], remove: [profile] });
  }
}

main();
