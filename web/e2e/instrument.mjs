// End-to-end: the map as an instrument on a large real map (Stage's hospital section,
// 40 m × 18 m): scale bar and metric grid that follow the zoom, the coordinates under the
// cursor, follow-the-robot, fit-to-map, the minimap, plot legends with values, the run
// summary when the run reaches its goal, the history, run again, and the history after a SIGKILL
// mid-run and a new `nfnav serve` on the same data folder. Fails on any console error.
import { spawn } from "node:child_process";
import { mkdtempSync, readFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import {
  ROOT, TOKEN, check, failedWith, finish, freePort, launchBrowser, passed, requireBrowser,
  restClient, serverUp, step, waitFor, watchErrors,
} from "./lib.mjs";

const SCREENSHOT = process.env.NFNAV_INSTRUMENT_SCREENSHOT ?? "/tmp/nfnav-console-instrument.png";
const HOSPITAL = join(ROOT, "data", "worlds", "hospital_section.png");
const START = { x_m: -18.2, y_m: 3.66, heading_rad: 0 }; // the north corridor's west end
const GOAL = { x_m: -9.0, y_m: 3.66 }; // 9 m east along it

const near = (a, b, tol) => Math.abs(a - b) <= tol;

async function main() {
  requireBrowser();
  const port = await freePort();
  const base = `http://127.0.0.1:${port}`;
  const maps = mkdtempSync(join(tmpdir(), "nfnav-e2e-maps-"));
  const profile = mkdtempSync(join(tmpdir(), "nfnav-e2e-profile-"));
  const data = mkdtempSync(join(tmpdir(), "nfnav-e2e-data-")); // the run history, this script's own
  const serve = () => spawn(
    join(ROOT, ".venv", "bin", "nfnav"),
    ["serve", "--port", String(port), "--token", TOKEN, "--speed", "4", "--maps-dir", maps, "--data-dir", data, "--no-3d"],
    { cwd: ROOT, stdio: ["ignore", "pipe", "inherit"] },
  );
  let server = serve();
  const rest = restClient(base);
  const api = async (method, path, body) => (await rest(method, path, body)).body;
  const state = () => api("GET", "/api/state");
  let context;
  const errors = [];
  // The picture for the README: the robot in the middle, the summary card at the top.
  const picture = async (op, canvas, box) => {
    await op.locator("#panel-summary").scrollIntoViewIfNeeded();
    if ((await canvas.getAttribute("data-follow")) !== "true") await op.click("#map-follow");
    const mb = await box();
    await op.mouse.move(mb.x + mb.width * 0.62, mb.y + mb.height * 0.4);
    await waitFor("the cursor readout", async () => /^x -?\d/.test(await op.locator("#map-cursor").textContent()), 3000);
    await op.screenshot({ path: SCREENSHOT });
    console.log(`screenshot: ${SCREENSHOT}`);
  };

  try {
    await serverUp(base, 30000); // a busy machine: the server imports a lot
    await step("import the hospital map (40 m × 18 m) and load it", async () => {
      const r = await fetch(`${base}/api/maps/hospital/import?format=.png&size_m=40x18`, {
        method: "POST",
        headers: { Authorization: `Bearer ${TOKEN}`, "Content-Type": "application/octet-stream", "X-Nfnav-Client": "e2e-script" },
        body: readFileSync(HOSPITAL),
      });
      check(r.status === 201, `import answered ${r.status}: ${await r.text()}`);
      const load = await rest("POST", "/api/maps/hospital/load");
      check(load.status === 200, `load answered ${load.status}: ${JSON.stringify(load.body)}`);
      check((await rest("PUT", "/api/world/start", START)).status === 200, "the start was refused");
      check((await rest("PUT", "/api/world/goal", GOAL)).status === 200, "the goal was refused");
      // One cycle: the navigator anchors its certainty grid (a 40 m square) around the start.
      check((await rest("POST", "/api/run/step")).status === 200, "the step was refused");
    });

    context = await launchBrowser(profile);
    const op = await context.newPage();
    watchErrors(op, "operator", errors);
    const canvas = op.locator("#map-canvas");
    const view = async () => {
      const [cx, cy, scale] = (await canvas.getAttribute("data-view")).split(",").map(Number);
      return { cx, cy, scale };
    };
    const box = () => canvas.boundingBox();
    const fitScale = (b) => 0.95 * Math.min(b.width / 40, b.height / 18);
    const scaleText = () => op.locator("#map-scale-text").textContent();
    const zoom = async (deltaY) => {
      const b = await box();
      const before = (await view()).scale;
      await op.mouse.move(b.x + b.width / 2, b.y + b.height / 2);
      await op.mouse.wheel(0, deltaY);
      await waitFor("the zoom", async () => (await view()).scale !== before, 5000);
    };

    await step("open the console on the hospital map, fitted", async () => {
      await op.goto(`${base}/?token=${TOKEN}`);
      await op.locator("#status-conn", { hasText: "connected" }).waitFor();
      const b = await box();
      await waitFor("the fitted view", async () => near((await view()).scale, fitScale(b), 0.01));
      check(await op.locator("#map-minimap").isHidden(), "the minimap shows with the whole map in view");
    });

    await step("the coordinates under the cursor match the view transform", async () => {
      const b = await box();
      // The certainty grid is a 40 m square around where the robot was last reset: a point
      // near its middle, and one just off it when that is on the screen.
      const frame = await waitFor("the grid", async () => canvas.getAttribute("data-grid-frame"));
      const [ox, oy, cellM, rows, cols] = frame.split(",").map(Number);
      const v0 = await view();
      const pixel = (x, y) => [(x - v0.cx) * v0.scale + b.width / 2, b.height / 2 - (y - v0.cy) * v0.scale];
      const points = [[...pixel(ox + cols * cellM * 0.5 + 0.37, oy + rows * cellM * 0.5 - 0.21), true]];
      for (const edgeX of [ox - 0.5, ox + cols * cellM + 0.5]) {
        const [offX, offY] = pixel(edgeX, oy + rows * cellM * 0.5);
        if (offX > 5 && offX < b.width - 5 && offY > 5 && offY < b.height - 5) points.push([offX, offY, false]);
      }
      check(points[0][0] > 0 && points[0][0] < b.width && points[0][1] > 0 && points[0][1] < b.height, `the grid's middle is off the screen: grid ${frame}, view ${JSON.stringify(v0)}`);
      for (const [px0, py0, onGrid] of points) {
        const px = Math.round(px0);
        const py = Math.round(py0);
        await op.mouse.move(b.x + px, b.y + py);
        const v = await view();
        const x = (px - b.width / 2) / v.scale + v.cx;
        const y = (b.height / 2 - py) / v.scale + v.cy;
        const readout = op.locator("#map-cursor");
        await waitFor("the readout", async () => (await readout.textContent()).includes(`x ${x.toFixed(2)} m`) || null, 3000)
          .catch(async () => { throw new Error(`readout "${await readout.textContent()}", expected x ${x.toFixed(2)}`); });
        const text = await readout.textContent();
        const m = /x (-?\d+\.\d+) m · y (-?\d+\.\d+) m · (?:cell (\d+), (\d+)|off the grid)$/.exec(text);
        check(m, `readout "${text}"`);
        check(near(Number(m[1]), x, 0.011) && near(Number(m[2]), y, 0.011), `readout ${text}, expected (${x.toFixed(3)}, ${y.toFixed(3)})`);
        check((m[3] !== undefined) === onGrid, `"${text}" ${onGrid ? "without" : "with"} a grid cell`);
        if (onGrid) {
          const cell = [Math.floor((Number(m[2]) - oy) / cellM), Math.floor((Number(m[1]) - ox) / cellM)];
          const exact = [Math.floor((y - oy) / cellM), Math.floor((x - ox) / cellM)];
          check([cell, exact].some((c) => c[0] === Number(m[3]) && c[1] === Number(m[4])), `"${text}": expected cell ${exact}`);
        }
      }
      console.log(`     ${points.length} points checked`);
    });

    await step("scale bar and metric grid follow the zoom", async () => {
      const read = async () => ({
        text: await scaleText(),
        lengthM: Number(await op.locator("#map-scale").getAttribute("data-length-m")),
        barPx: (await op.locator("#map-scale .map-scale-bar").boundingBox()).width,
        grid: await canvas.getAttribute("data-grid-step"),
        scale: (await view()).scale,
      });
      const first = await read();
      const checkBar = (r) => {
        check(/^\d+(\.\d+)? k?m$/.test(r.text), `scale bar text ${r.text}`);
        check([1, 2, 5].some((m) => near(r.lengthM / 10 ** Math.floor(Math.log10(r.lengthM)), m, 1e-6)), `scale bar length ${r.lengthM} m is not 1, 2 or 5 × 10^k`);
        check(near(r.barPx, r.lengthM * r.scale, 2), `the bar is ${r.barPx} px for ${r.lengthM} m at ${r.scale} px/m`);
        check(r.grid && r.grid.split(",").length === 2, `grid step ${r.grid}`);
      };
      checkBar(first);
      await zoom(-700); // × e^0.7 ≈ 2
      await zoom(-700);
      const zoomed = await read();
      checkBar(zoomed);
      check(zoomed.text !== first.text, `the scale bar says ${first.text} at ${first.scale} and at ${zoomed.scale} px/m`);
      check(zoomed.grid !== first.grid, `the grid step stays ${first.grid}`);
      check(Number(zoomed.grid.split(",")[0]) < Number(first.grid.split(",")[0]), "the grid got coarser when zooming in");
      await op.click("#map-grid");
      await waitFor("the grid off", async () => (await canvas.getAttribute("data-grid-step")) === "", 3000);
      await op.click("#map-grid");
      await waitFor("the grid on", async () => (await canvas.getAttribute("data-grid-step")) === zoomed.grid, 3000);
      console.log(`     scale bar ${first.text} → ${zoomed.text}; grid (minor,major m) ${first.grid} → ${zoomed.grid}`);
      // The wheel zooms about the cursor: the point under it stays under it.
      const b = await box();
      await op.mouse.move(Math.round(b.x + b.width * 0.3), Math.round(b.y + b.height * 0.7)); // whole pixels, as the wheel event has them
      const before = await op.locator("#map-cursor").getAttribute("data-x");
      const beforeY = await op.locator("#map-cursor").getAttribute("data-y");
      const s0 = (await view()).scale;
      await op.mouse.wheel(0, 300);
      await waitFor("the zoom out", async () => (await view()).scale < s0, 5000);
      const after = await op.locator("#map-cursor").getAttribute("data-x");
      const afterY = await op.locator("#map-cursor").getAttribute("data-y");
      check(near(Number(after), Number(before), 0.002) && near(Number(afterY), Number(beforeY), 0.002), `under the cursor (${before}, ${beforeY}) became (${after}, ${afterY})`);
      await zoom(-300);
    });

    await step("the minimap shows when zoomed in, and a click or a drag on it moves the view", async () => {
      const mini = op.locator("#map-minimap");
      await mini.waitFor({ state: "visible", timeout: 3000 });
      const mb = await mini.boundingBox();
      const [mcx, mcy, ms] = (await mini.getAttribute("data-mini")).split(",").map(Number);
      const at = (x, y) => [mb.x + mb.width / 2 + (x - mcx) * ms, mb.y + mb.height / 2 - (y - mcy) * ms];
      const [ax, ay] = at(12, -5);
      await op.mouse.click(ax, ay);
      const tol = 1.5 / ms; // a pixel and a half of the minimap
      await waitFor("the view at (12, -5)", async () => {
        const v = await view();
        return near(v.cx, 12, tol) && near(v.cy, -5, tol);
      }, 3000);
      const [bx, by] = at(-14, 4);
      await op.mouse.move(ax, ay);
      await op.mouse.down();
      await op.mouse.move((ax + bx) / 2, (ay + by) / 2, { steps: 3 });
      await op.mouse.move(bx, by, { steps: 3 });
      await op.mouse.up();
      await waitFor("the view dragged to (-14, 4)", async () => {
        const v = await view();
        return near(v.cx, -14, tol) && near(v.cy, 4, tol);
      }, 3000);
    });

    await step("fit-to-map shows the whole map again", async () => {
      await op.click("#map-fit");
      const b = await box();
      await waitFor("the fitted view", async () => {
        const v = await view();
        return near(v.scale, fitScale(b), 0.01) && near(v.cx, 0, 0.01) && near(v.cy, 0, 0.01);
      }, 3000);
      await op.locator("#map-minimap").waitFor({ state: "hidden", timeout: 3000 });
    });

    const lastId = (await state()).last_run?.id ?? null; // null: no run has ended yet
    await step("follow keeps the robot in the middle while it drives; a hand pan stops it", async () => {
      await zoom(-900);
      await op.click("#map-follow");
      await waitFor("follow on", async () => (await canvas.getAttribute("data-follow")) === "true", 3000);
      await op.click("#run-start");
      const seen = [];
      await waitFor("the robot driving 2 m", async () => {
        // One read of both: the canvas writes them in the same frame.
        const [view_, pose] = await canvas.evaluate((c) => [c.dataset.view, c.dataset.pose]);
        const [cx, cy] = view_.split(",").map(Number);
        const v = { cx, cy };
        const [x, y] = pose.split(",").map(Number);
        check(near(v.cx, x, 0.006) && near(v.cy, y, 0.006), `view centre (${v.cx}, ${v.cy}), robot at (${x}, ${y})`);
        seen.push(x);
        return x - seen[0] > 2;
      }, 30000);
      check(seen.length >= 3, `only ${seen.length} samples while driving`);
      const b = await box();
      await op.mouse.move(b.x + b.width * 0.5, b.y + b.height * 0.5);
      await op.mouse.down();
      await op.mouse.move(b.x + b.width * 0.3, b.y + b.height * 0.4, { steps: 4 });
      await op.mouse.up();
      await waitFor("follow off", async () => (await canvas.getAttribute("data-follow")) === "false", 3000);
      console.log(`     ${seen.length} frames checked, robot x ${seen[0].toFixed(2)} → ${seen.at(-1).toFixed(2)} m`);
    });

    await step("the plots' legends show the newest values with units", async () => {
      const speed = op.locator("#plot-drive .u-legend .u-series").nth(2).locator(".u-value");
      await waitFor("a speed in the legend", async () => /^-?\d+\.\d\d m\/s$/.test(await speed.textContent()), 5000)
        .catch(async () => { throw new Error(`the speed legend says "${await speed.textContent()}"`); });
      const yaw = op.locator("#plot-euler .u-legend .u-series").nth(3).locator(".u-value");
      check(/^-?\d+\.\d\d°$/.test(await yaw.textContent()), `the yaw legend says "${await yaw.textContent()}"`);
      const t = op.locator("#plot-drive .u-legend .u-series").nth(0).locator(".u-value");
      const latest = await t.textContent();
      check(/^\d+\.\d s$/.test(latest), `the time legend says "${latest}"`);
      // Hovering: the values at the cursor, a quarter of the way along, well before now.
      await op.locator("#plot-drive").scrollIntoViewIfNeeded(); // the right column scrolls
      const over = await op.locator("#plot-drive .u-over").boundingBox();
      await op.mouse.move(over.x + over.width * 0.25, over.y + over.height / 2);
      await waitFor("the hovered time", async () => parseFloat(await t.textContent()) < (await state()).time_s / 2 || null, 3000)
        .catch(async () => { throw new Error(`hovering, the time legend says "${await t.textContent()}" at ${(await state()).time_s} s`); });
      check(/^-?\d+\.\d\d m\/s$/.test(await speed.textContent()), `hovering, the speed legend says "${await speed.textContent()}"`);
      await op.mouse.move(over.x + over.width / 2, over.y - 60); // off the plot: the newest again
      await waitFor("the newest time again", async () => parseFloat(await t.textContent()) >= (await state()).time_s - 1 || null, 3000);
      console.log(`     legend: t ${await t.textContent()}, speed ${await speed.textContent()}`);
    });

    let finished; // the run that reached its goal
    await step("the run summary says reached, with a path length; the history lists the run", async () => {
      await waitFor("the goal", async () => (await state()).run_state === "finished", 40000);
      const run = await waitFor("last_run", async () => {
        const r = (await state()).last_run;
        return r && r.id !== lastId ? r : null;
      }, 5000);
      finished = run;
      const card = op.locator("#panel-summary");
      await card.waitFor({ state: "visible", timeout: 5000 });
      check((await card.getAttribute("data-id")) === String(run.id), "the card shows another run");
      check((await op.locator("#summary-result").textContent()) === "reached", `the card says ${await op.locator("#summary-result").textContent()}`);
      const facts = await op.locator("#summary-facts").textContent();
      const m = /path (\d+\.\d\d) m/.exec(facts);
      check(m && Number(m[1]) > 5, `the card's facts: ${facts}`);
      check(near(Number(m[1]), run.path_length_m, 0.006), `card ${m[1]} m, server ${run.path_length_m} m`);
      check(Number(await op.locator("#summary-speed").getAttribute("data-points")) > 2, "no speed plot");
      const rowOf = op.locator(`#history-list tr[data-id="${run.id}"]`);
      await rowOf.waitFor({ timeout: 5000 });
      check((await rowOf.textContent()).includes("reached"), `history row: ${await rowOf.textContent()}`);
      await op.selectOption("#history-result", "collision");
      await rowOf.waitFor({ state: "detached", timeout: 5000 });
      await op.selectOption("#history-result", "reached");
      await rowOf.waitFor({ timeout: 5000 });
      console.log(`     ${facts}`);
      await picture(op, canvas, box);
    });

    await step("run again from the card: the same start and goal, driving", async () => {
      await op.click("#summary-again");
      await waitFor("the run again", async () => {
        const s = await state();
        return s.run_state === "running" && s.goal_xy_m && near(s.goal_xy_m[0], GOAL.x_m, 0.01) && s.pose_true.x_m < START.x_m + 1.5;
      }, 10000);
    });

    await step("SIGKILL mid-run, serve again on the same data folder: the history keeps the finished run only", async () => {
      check((await state()).run_state === "running", "the second run is not driving");
      const before = await rest("GET", "/api/runs");
      check(before.status === 200 && before.body.runs.some((r) => r.id === finished.id), `GET /api/runs before: ${JSON.stringify(before.body)}`);
      const quiet = errors.length; // the page loses its server now: only those errors are expected
      const gone = new Promise((ok) => server.once("exit", (_code, signal) => ok(signal)));
      server.kill("SIGKILL");
      check((await gone) === "SIGKILL", "the server did not die of SIGKILL");
      server = serve();
      await serverUp(base, 30000);
      const after = await rest("GET", "/api/runs");
      check(after.status === 200, `GET /api/runs answered ${after.status}`);
      // Runs are written (and given their ids) when they end: the killed one never ended.
      check(after.body.total === before.body.total, `${after.body.total} runs after the restart, ${before.body.total} before`);
      check(JSON.stringify(after.body.runs) === JSON.stringify(before.body.runs), "the stored runs changed across the restart");
      await op.reload();
      await op.locator("#status-conn", { hasText: "connected" }).waitFor();
      const rowOf = op.locator(`#history-list tr[data-id="${finished.id}"]`);
      await rowOf.waitFor({ timeout: 10000 });
      const cells = await rowOf.locator("td").allTextContents();
      check(cells[3] === "reached", `history row after the restart: ${cells.join(" | ")}`);
      check(cells[5] === `${finished.path_length_m.toFixed(2)} m`, `path ${cells[5]} after the restart, ${finished.path_length_m} m before`);
      const rows = await op.locator("#history-list tr[data-id]").evaluateAll((trs) => trs.map((tr) => tr.dataset.id));
      check(rows.length === before.body.runs.length, `${rows.length} history rows after the restart: ${rows}`);
      check(!rows.some((id) => Number(id) > finished.id), `a run after ${finished.id} is listed: ${rows}`);
      check((await state()).run_state !== "running", "the restarted server drives a run");
      const down = errors.splice(quiet);
      errors.push(...down.filter((e) => !/ERR_CONNECTION_REFUSED|ERR_CONNECTION_RESET|ERR_EMPTY_RESPONSE|WebSocket connection to .* failed/.test(e)));
      console.log(`     history after the restart: ${await op.locator("#history-total").textContent()}; run ${finished.id} path ${cells[5]}; ${down.length} connection errors while the server was down`);
    });

    passed("instrument", errors);
  } catch (err) {
    failedWith(err);
  } finally {
    await finish({ context, stop: [server], remove: [maps, profile, data] });
  }
}

main();
