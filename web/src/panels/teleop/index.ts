// Mode switch and teleop: WASD / arrows held send commands at 10 Hz, release sends stop;
// an on-screen pad for touch; a gamepad's left stick when one is connected.
import { el, type Panel } from "../../core/panel";

const SPEED_MPS = 0.4;
const TURN_RADPS = 0.8;
const PERIOD_MS = 100;

const KEYS: Record<string, [number, number]> = {
  w: [1, 0],
  arrowup: [1, 0],
  s: [-1, 0],
  arrowdown: [-1, 0],
  a: [0, 1],
  arrowleft: [0, 1],
  d: [0, -1],
  arrowright: [0, -1],
};

export const teleopPanel: Panel = (ctx) => {
  const h = el("h2", {}, "Mode");
  const modes = el("div", { class: "toolbar" });
  for (const m of ["stop", "auto", "teleop"]) {
    const b = el("button", { id: `mode-${m}`, "data-mode": m }, m);
    b.onclick = () => ctx.api.send("PUT", "/api/mode", { mode: m });
    modes.append(b);
  }
  const pad = el("div", { class: "pad" });
  const held = new Set<string>();
  const padKeys: [string, string][] = [
    ["w", "▲"],
    ["a", "◀"],
    ["s", "▼"],
    ["d", "▶"],
  ];
  for (const [k, label] of padKeys) {
    const b = el("button", { "data-key": k }, label);
    b.onpointerdown = () => press(k);
    b.onpointerup = () => release(k);
    b.onpointerleave = () => release(k);
    pad.append(b);
  }
  const readout = el("div", { class: "readout", id: "teleop-readout" });
  ctx.root.append(h, modes, pad, readout);

  let timer: number | undefined;
  const command = (): [number, number] => {
    let v = 0;
    let w = 0;
    for (const k of held) {
      const d = KEYS[k];
      if (d) {
        v += d[0];
        w += d[1];
      }
    }
    return [Math.sign(v) * SPEED_MPS, Math.sign(w) * TURN_RADPS];
  };
  const sendNow = (): void => {
    const [v, w] = command();
    ctx.api.send("POST", "/api/teleop", { speed_mps: v, turn_rate_radps: w });
  };
  const press = (k: string): void => {
    if (ctx.store.value.state?.mode !== "teleop" || held.has(k)) return;
    held.add(k);
    sendNow();
    if (timer === undefined) timer = window.setInterval(sendNow, PERIOD_MS);
  };
  const teleopMode = (): boolean => ctx.store.value.state?.mode === "teleop";
  const release = (k: string): void => {
    if (!held.delete(k)) return;
    if (held.size === 0) {
      window.clearInterval(timer);
      timer = undefined;
      if (teleopMode()) ctx.api.send("POST", "/api/teleop", { speed_mps: 0, turn_rate_radps: 0 });
    } else if (teleopMode()) {
      sendNow();
    }
  };
  // The session left teleop (stop, e-stop, a lost link): held keys no longer drive. The
  // server already stopped the robot; choosing teleop again needs the keys pressed anew.
  const abandon = (): void => {
    held.clear();
    window.clearInterval(timer);
    timer = undefined;
  };
  const typing = (ev: KeyboardEvent): boolean => ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement;
  const down = (ev: KeyboardEvent): void => {
    const k = ev.key.toLowerCase();
    if (!(k in KEYS) || typing(ev)) return;
    ev.preventDefault();
    press(k);
  };
  const up = (ev: KeyboardEvent): void => release(ev.key.toLowerCase());
  const blur = (): void => {
    for (const k of [...held]) release(k);
  };
  window.addEventListener("keydown", down);
  window.addEventListener("keyup", up);
  window.addEventListener("blur", blur);

  let padTimer = window.setInterval(() => {
    const gp = navigator.getGamepads?.().find((g) => g !== null);
    if (!gp || ctx.store.value.state?.mode !== "teleop") return;
    const x = gp.axes[0] ?? 0;
    const y = gp.axes[1] ?? 0;
    if (Math.abs(x) > 0.15 || Math.abs(y) > 0.15) {
      ctx.api.send("POST", "/api/teleop", { speed_mps: -y * SPEED_MPS, turn_rate_radps: -x * TURN_RADPS });
    }
  }, PERIOD_MS);

  const unsub = ctx.store.subscribe((s) => {
    const st = s.state;
    if (!st) return;
    for (const b of modes.querySelectorAll("button")) b.classList.toggle("active", b.dataset["mode"] === st.mode);
    if (st.mode !== "teleop" && held.size > 0) abandon();
    readout.textContent = `mode ${st.mode} · cmd v ${st.command.speed_mps.toFixed(2)} m/s, ω ${st.command.turn_rate_radps.toFixed(2)} rad/s · v ${st.speed_mps.toFixed(2)} m/s`;
  });
  return () => {
    unsub();
    window.clearInterval(timer);
    window.clearInterval(padTimer);
    padTimer = 0;
    window.removeEventListener("keydown", down);
    window.removeEventListener("keyup", up);
    window.removeEventListener("blur", blur);
    ctx.root.replaceChildren();
  };
};
