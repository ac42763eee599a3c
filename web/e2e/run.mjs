// End-to-end: the console in Debian's Chromium, driven as a user would (playwright-core).
// Starts `nfnav serve` on a free port; fails on any console error of either page.
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, passed, requireBrowser,
  restClient, serverUp, sleep, step, waitFor, watchErrors,
} from "./lib.mjs";

const SCREENSHOT = process.env.NFNAV_SCREENSHOT ?? "/tmp/nfnav-console.png";
const PLAN_SCREENSHOT = process.env.NFNAV_PLAN_SCREENSHOT ?? "/tmp/nfnav-console-plan.png";

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const maps = mkdtempSync(join(tmpdir(), "nfnav-e2e-maps-"));
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-profile-"));
  const recordings = mkdtempSync(join(tmpdir(), "nfnav-e2e-recordings-"));
  const server = spawn(
    join(ROOT, ".venv", "bin", "nfnav"),
    [
      "serve", "--port", String(port), "--token", TOKEN, "--speed", "4", "--maps-dir", maps,
      "--record-dir", recordings,
      "--viser-port", "0", // the 3D view on any free loopback port
    ],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  const rest = restClient(base);
  const api = async (method, path, body) => (await rest(method, path, body)).body;
  const state = () => api("GET", "/api/state");
  let context;
  const errors = [];
  try {
    await serverUp(base);
    context = await launchBrowser(profile);
    const watch = (page, who) => watchErrors(page, who, errors);
    const op = await context.newPage();
    watch(op, "operator");
    const tokenUrls = []; // every request the page makes after the sign-in redirect
    op.on("request", (r) => {
      if (r.url().includes(TOKEN) && !r.isNavigationRequest()) tokenUrls.push(r.url());
    });
    const canvas = op.locator("#map-canvas");
    const toScreen = async (x, y) => {
      const world = (await api("GET", "/api/world")).map;
      const box = await canvas.boundingBox();
      const b = world.bounds;
      const scale = 0.95 * Math.min(box.width / (b.xmax - b.xmin), box.height / (b.ymax - b.ymin));
      const cx = (b.xmin + b.xmax) / 2;
      const cy = (b.ymin + b.ymax) / 2;
      return [box.x + (x - cx) * scale + box.width / 2, box.y + box.height / 2 - (y - cy) * scale];
    };
    const drag = async (a, b) => {
      const [ax, ay] = await toScreen(...a);
      const [bx, by] = await toScreen(...b);
      await op.mouse.move(ax, ay);
      await op.mouse.down();
      await op.mouse.move((ax + bx) / 2, (ay + by) / 2, { steps: 3 });
      await op.mouse.move(bx, by, { steps: 3 });
      await op.mouse.up();
    };

    await step("open the page", async () => {
      await op.goto(`${base}/?token=${TOKEN}`);
      await op.locator("#status-conn", { hasText: "connected" }).waitFor();
      check((await op.locator("#run-state").textContent()).includes("idle"), "run state is not idle");
      // The token became an HttpOnly cookie: gone from the address bar, unreadable by scripts.
      check(!op.url().includes(TOKEN), `the token is still in the address bar: ${op.url()}`);
      check(!(await op.evaluate(() => document.cookie)).includes(TOKEN), "a script can read the token");
      const stored = await op.evaluate(() => JSON.stringify(window.localStorage));
      check(!stored.includes(TOKEN), "the token is in localStorage");
    });

    await step("the 3D panel embeds the reachable viser scene", async () => {
      const url = (await api("GET", "/api/session")).viser_url;
      check(url === "/view3d/", `viser_url is ${url}`);
      const frame = op.locator("#view3d-frame");
      await frame.waitFor();
      const src = await frame.getAttribute("src");
      check(src?.startsWith(url), `the iframe points at ${src}, not at viser_url`);
      const r = await fetch(base + url);
      const kind = r.headers.get("content-type") ?? "";
      await r.body?.cancel(); // the page itself is loaded by the iframe below
      check(r.ok && kind.startsWith("text/html"), `viser answered ${r.status} ${kind}`);
      await op.frameLocator("#view3d-frame").locator("#root").waitFor({ state: "attached" });
    });

    await step("new empty map", async () => {
      await op.fill("#map-name", "e2e-room");
      await op.click("text=New");
      await waitFor("the new map", async () => (await api("GET", "/api/session")).map === "e2e-room");
      await sleep(300); // let the canvas fit the new bounds
    });

    await step("draw an obstacle", async () => {
      const before = (await api("GET", "/api/world")).map.obstacles.length;
      await op.click("button[data-tool=rect]");
      await drag([4.5, 6.5], [5.5, 7.5]);
      await waitFor("the obstacle", async () => (await api("GET", "/api/world")).map.obstacles.length === before + 1);
    });

    await step("move the obstacle", async () => {
      await op.click("button[data-tool=move]");
      await drag([5, 7], [6, 7]);
      await waitFor("the move", async () => {
        const obs = (await api("GET", "/api/world")).map.obstacles;
        const last = obs[obs.length - 1];
        return last && Math.abs(last.points[0][0] - 5.5) < 0.1;
      });
    });

    await step("set start (drag for heading) and goal", async () => {
      await op.click("button[data-tool=start]");
      await drag([2, 4], [3, 4]);
      await waitFor("the start", async () => {
        const p = (await state()).pose_true;
        return Math.abs(p.x_m - 2) < 0.15 && Math.abs(p.y_m - 4) < 0.15 && Math.abs(p.heading_rad) < 0.2;
      });
      await op.click("button[data-tool=goal]");
      const [gx, gy] = await toScreen(6.5, 4);
      await op.mouse.click(gx, gy);
      await waitFor("the goal", async () => {
        const g = (await state()).goal_xy_m;
        return g && Math.abs(g[0] - 6.5) < 0.15 && Math.abs(g[1] - 4) < 0.15;
      });
      await op.click("button[data-tool=pan]");
    });

    const viewer = await context.newPage();
    watch(viewer, "viewer");
    await step("a viewer page opens without a token", async () => {
      await viewer.goto(base + "/");
      await viewer.locator("#status-conn", { hasText: "connected" }).waitFor();
    });

    await step("start: the robot reaches the goal", async () => {
      await op.click("#run-start");
      await waitFor("the goal", async () => (await state()).run_state === "finished", 30000);
      await op.locator("#run-state", { hasText: "goal reached" }).waitFor();
    });

    await step("plots and grid updated", async () => {
      const points = Number(await op.locator("#plot-euler").getAttribute("data-points"));
      check(points > 10, `euler plot has ${points} points`);
      const occupied = Number(await canvas.getAttribute("data-grid-occupied"));
      check(occupied > 0, "the grid heat map has no occupied cell");
    });

    await step("the viewer follows without control", async () => {
      await viewer.locator("#run-state", { hasText: "finished" }).waitFor({ timeout: 5000 });
      const t = Number(await viewer.locator("#map-canvas").getAttribute("data-time"));
      check(t > 1, `viewer map time ${t}`);
      const r = await fetch(`${base}/api/run/start`, { method: "POST" });
      check(r.status === 401, `control without token answered ${r.status}`);
    });

    await step("teleop: held key drives, release stops", async () => {
      await op.click("#mode-teleop");
      await waitFor("teleop mode", async () => (await state()).mode === "teleop");
      await op.locator("#mode-teleop.active").waitFor(); // the page has seen the mode too
      const x0 = (await state()).pose_true.x_m;
      await op.keyboard.down("s");
      await waitFor("motion", async () => (await state()).speed_mps < -0.1, 5000);
      await sleep(600); // held longer than the deadman: commands keep coming at 10 Hz
      check((await state()).command.speed_mps < 0, "teleop stopped while the key was held");
      await op.keyboard.up("s");
      await waitFor("stop after release", async () => {
        const s = await state();
        return s.command.speed_mps === 0 && Math.abs(s.speed_mps) < 0.02;
      }, 3000);
      check((await state()).pose_true.x_m < x0 - 0.05, "the robot did not back up");
    });

    await step("STOP during a run", async () => {
      await api("PUT", "/api/world/goal", { x_m: 8.5, y_m: 8.5 });
      await op.click("#mode-auto");
      await op.click("#run-start");
      await waitFor("driving", async () => (await state()).speed_mps > 0.1, 10000);
      await op.click("#big-stop");
      await waitFor("stopped", async () => {
        const s = await state();
        return s.mode === "stop" && Math.abs(s.speed_mps) < 0.02;
      }, 3000);
    });

    await step("the plan is drawn after Start", async () => {
      // The map panel's canvas says what its plan and laser layers drew (data-plan-points,
      // data-laser-echoes), as it does for the grid and the trails.
      const drawnPlan = async () => Number(await canvas.getAttribute("data-plan-points"));
      await waitFor("the planner selector", async () => (await op.inputValue("#run-planner")) === "map");
      await op.click("#run-reset"); // a fresh run: the navigator forgets its path
      await waitFor("no plan before Start", async () => {
        const s = await state();
        return s.run_state === "idle" && s.plan !== null && s.plan_path_m !== null && s.plan_path_m.length === 0;
      });
      await waitFor("nothing drawn before Start", async () => (await drawnPlan()) === 0);
      await op.click("#run-start");
      await waitFor("a plan in the state", async () => {
        const s = await state();
        return s.plan !== null && s.plan.planner === "map" && (s.plan_path_m ?? []).length >= 2;
      }, 30000);
      await waitFor("the plan on the map", async () => (await drawnPlan()) >= 2);
      await op.locator("#explain-plan[data-status=following]", { hasText: "planner: map · following" }).waitFor();
      await op.screenshot({ path: PLAN_SCREENSHOT });
      const s = await state();
      const echoes = Number(await canvas.getAttribute("data-laser-echoes"));
      check(s.laser !== null || echoes === 0, `${echoes} laser echoes drawn without a laser`);

      await op.selectOption("#run-planner", "none");
      // Switching builds a new navigator on the server: allow a loaded machine its time.
      await waitFor("no plan under the planner none", async () => (await state()).plan === null, 30000);
      await waitFor("the plan gone from the map", async () => (await drawnPlan()) === 0);
      await op.locator("#explain-plan[data-status=none]", { hasText: "planner: none" }).waitFor();
      check((await api("GET", "/api/planner")).planner === "none", "GET /api/planner does not say none");

      await op.selectOption("#run-planner", "map"); // back to the server's default
      await waitFor("the planner map again", async () => (await state()).plan?.planner === "map", 30000);
    });

    await step("record: the button records, a demo is marked and driven, stop, the file to download", async () => {
      await api("POST", "/api/run/reset");
      await op.click("#run-record");
      await op.locator("#run-record-state", { hasText: "REC" }).waitFor();
      await op.locator("#run-record.active", { hasText: "Stop recording" }).waitFor();
      await op.click("#run-start");
      // The size is measured about once a second: wait until some of the run is on disk.
      await waitFor("bytes on disk", async () => (await state()).record.bytes > 0, 15000);
      await op.locator("#run-record-state", { hasText: /REC \d+:\d\d · \d+/ }).waitFor();

      // A demonstration while recording: choose the behaviour (the select gives the keys
      // back), start it, drive by keyboard, end it.
      await op.click("#mode-teleop");
      await op.focus("#run-demo-for");
      await op.selectOption("#run-demo-for", "wall_following_left");
      check(await op.evaluate(() => document.activeElement?.id !== "run-demo-for"), "the select kept the focus");
      await op.click("#run-demo-toggle");
      await op.locator("#run-record-state", { hasText: "demo: wall following left" }).waitFor();
      await op.locator("#run-demo-toggle.active", { hasText: "End demo" }).waitFor();
      check((await api("GET", "/api/record")).demo_for === "wall_following_left", "GET /api/record has no demo_for");
      await op.keyboard.down("w");
      await waitFor("driving by hand", async () => (await state()).command.speed_mps > 0.1, 5000);
      await sleep(300);
      await op.keyboard.up("w");
      await op.click("#run-demo-toggle");
      await op.locator("#run-demo-toggle", { hasText: "Start demo" }).waitFor();
      await waitFor("the demo ended", async () => (await api("GET", "/api/record")).demo_for === null);
      check(!(await op.textContent("#run-record-state")).includes("demo:"), "the readout still shows the demo");

      await op.click("#run-record");
      await op.locator("#run-record-state", { hasText: "not recording" }).waitFor();
      const name = (await api("GET", "/api/record")).last_file;
      check(typeof name === "string" && name.endsWith(".mcap"), `last_file is ${name}`);
      const link = op.locator("#run-record-link");
      await link.waitFor();
      const href = await link.getAttribute("href");
      check(href === `/api/recordings/${encodeURIComponent(name)}`, `the link points at ${href}`);
      const [download] = await Promise.all([op.waitForEvent("download"), link.click()]);
      check(download.suggestedFilename() === name, `the download is named ${download.suggestedFilename()}`);
      const bytes = readFileSync(await download.path());
      const magic = Buffer.from([0x89, 0x4d, 0x43, 0x41, 0x50, 0x30, 0x0d, 0x0a]);
      check(bytes.subarray(0, 8).equals(magic), "the download is not an MCAP file");
      check(bytes.equals(readFileSync(join(recordings, name))), "the download differs from the file");
    });

    await op.screenshot({ path: SCREENSHOT });
    console.log(`screenshot: ${SCREENSHOT}`);
    check(tokenUrls.length === 0, `requests with the token in their URL:\n${tokenUrls.join("\n")}`);
    passed("", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], remove: [maps, profile, recordings] });
  }
}

main();
