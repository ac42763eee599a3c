// End-to-end: a phone as the robot's IMU. `nfnav emulate p3at` is the robot, `nfnav serve
// --backend p3at --hub phone` the console; /phone opens in Chromium, synthetic devicemotion
// and deviceorientationabsolute events say the phone turns about its vertical axis, and the
// console's estimate (GET /api/state) turns the same way.
import { spawn } from "node:child_process";
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, lineStartingWith, passed,
  requireBrowser, step, waitFor, watchErrors,
} from "./lib.mjs";

const NFNAV = join(ROOT, ".venv", "bin", "nfnav");
const SCREENSHOT = process.env.NFNAV_PHONE_SCREENSHOT ?? "/tmp/nfnav-phone.png";

// In the page: dispatch motion events at 50 Hz turning at `rateDps` (CCW seen from above:
// rotationRate.alpha > 0, the absolute alpha grows) for `seconds`; resolves when done.
function turn([rateDps, seconds]) {
  return new Promise((done) => {
    const w = window;
    w.e2eAlpha ??= 0;
    const t0 = performance.now();
    const timer = setInterval(() => {
      w.e2eAlpha = (((w.e2eAlpha + rateDps * 0.02) % 360) + 360) % 360;
      window.dispatchEvent(
        new DeviceOrientationEvent("deviceorientationabsolute", {
          alpha: w.e2eAlpha, beta: 0, gamma: 0, absolute: true,
        }),
      );
      window.dispatchEvent(
        new DeviceMotionEvent("devicemotion", {
          accelerationIncludingGravity: { x: 0, y: 0, z: 9.81 },
          rotationRate: { alpha: rateDps, beta: 0, gamma: 0 },
          interval: 20,
        }),
      );
      if (performance.now() - t0 > seconds * 1000) {
        clearInterval(timer);
        done();
      }
    }, 20);
  });
}

const wrapDeg = (rad) => ((((rad * 180) / Math.PI + 180) % 360) + 360) % 360 - 180;

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-phone-profile-"));
  const emulator = spawn(NFNAV, ["emulate", "p3at", "--tcp", "0", "--map", "cluttered"], {
    cwd: ROOT,
    stdio: ["ignore", "pipe", "inherit"],
  });
  let server;
  let context;
  const errors = [];
  const state = async () => (await fetch(`${base}/api/state`)).json();
  const heading = async () => (await state()).pose_est.heading_rad;
  try {
    const robotUrl = await lineStartingWith(emulator, "p3at:");
    server = spawn(
      NFNAV,
      [
        "serve", "--backend", "p3at", "--port", robotUrl, "--http-port", String(port),
        "--token", TOKEN, "--map", "cluttered", "--no-3d", "--hub", "phone",
      ],
      { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
    );
    await lineStartingWith(server, "nfnav console:");
    context = await launchBrowser(profile, 700);
    const phone = await context.newPage();
    watchErrors(phone, "phone", errors);

    await step("phone: the page signs in, Start opens the link", async () => {
      await phone.goto(`${base}/phone?token=${TOKEN}`);
      check(new URL(phone.url()).search === "", `the token stayed in ${phone.url()}`);
      const hub = (await state()).link.hub;
      check(hub.url === "phone" && hub.state === "disconnected", `hub ${JSON.stringify(hub)}`);
      await phone.click("#phone-start");
      await phone.locator("#phone-link", { hasText: "connected" }).waitFor({ timeout: 15000 });
    });

    let before;
    await step("phone: still samples connect the hub", async () => {
      await phone.evaluate(turn, [0, 1.0]);
      const s = await waitFor("hub connected", async () => {
        const st = await state();
        return st.link.hub.state === "connected" && st;
      }, 3000);
      check(s.mode === "stop", `mode ${s.mode}`);
      before = await heading();
      const rate = await phone.locator("#phone-sent-rate").textContent();
      check(Number.parseInt(rate) >= 20, `page says it sends ${rate}`);
    });

    await step("phone: turning left turns the estimate left", async () => {
      await phone.evaluate(turn, [60, 1.5]);
      await new Promise((r) => setTimeout(r, 300));
      const turned = wrapDeg((await heading()) - before);
      check(turned > 45 && turned < 135, `estimate turned ${turned.toFixed(1)}° for a 90° left turn`);
      console.log(`     left turn of 90°: the estimate turned ${turned.toFixed(1)}°`);
      before = await heading();
    });

    await step("phone: turning right turns it back", async () => {
      await phone.evaluate(turn, [-60, 1.5]);
      await new Promise((r) => setTimeout(r, 300));
      const turned = wrapDeg((await heading()) - before);
      check(turned < -45 && turned > -135, `estimate turned ${turned.toFixed(1)}° for a 90° right turn`);
      console.log(`     right turn of 90°: the estimate turned ${turned.toFixed(1)}°`);
      await phone.locator("#phone-server", { hasText: "clock mapped" }).waitFor({ timeout: 15000 });
    });

    await phone.screenshot({ path: SCREENSHOT });
    console.log(`screenshot: ${SCREENSHOT}`);

    await step("phone: a silent phone makes the hub's link lost", async () => {
      const s = await waitFor("hub lost", async () => {
        const st = await state();
        return st.link.hub.state === "lost" && st;
      }, 4000);
      check(s.link.hub.reason.includes("silent"), `reason ${s.link.hub.reason}`);
      check(s.mode === "stop", `mode ${s.mode}`);
    });
    passed("phone", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], kill: [emulator], remove: [profile] });
  }
}

main();
