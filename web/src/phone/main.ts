// The /phone page: a phone on the robot streams its motion sensors to the console
// (server/phone.py). iOS gives them only after DeviceMotionEvent.requestPermission() in a
// user gesture, hence the Start button; every browser only on a secure origin (docs/phone.md).
import "./phone.css";
import { headingOf, sampleOf, type Vec3 } from "./sample";

const PROTOCOL = "nfnav.phone.v1";

const $ = <T extends HTMLElement>(id: string): T => document.getElementById(id) as T;
const startButton = $<HTMLButtonElement>("phone-start");
const rateSelect = $<HTMLSelectElement>("phone-rate");
const linkOut = $("phone-link");
const sentOut = $("phone-sent-rate");
const accelOut = $("phone-accel");
const gyroOut = $("phone-gyro");
const compassOut = $("phone-compass");
const serverOut = $("phone-server");
const errorOut = $("phone-error");

let ws: WebSocket | null = null;
let started = false;
let mag: Vec3 | null = null;
let heading: number | null = null;
let lastSentMs = -Infinity;
const sentTimes: number[] = [];

function showError(text: string): void {
  errorOut.textContent = text;
  errorOut.hidden = false;
}

function setLink(text: string, ok: boolean): void {
  linkOut.textContent = text;
  linkOut.className = ok ? "ok" : "bad";
}

const f = (v: number): string => v.toFixed(2);

function connect(): void {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const socket = new WebSocket(`${scheme}://${location.host}/phone/ws`, PROTOCOL);
  ws = socket;
  setLink("connecting", false);
  socket.onopen = () => setLink("connected", true);
  socket.onclose = (ev) => {
    setLink(`closed${ev.reason ? `: ${ev.reason}` : ""}`, false);
    if (ws === socket) ws = null;
    if (started) setTimeout(connect, 1000);
  };
  socket.onmessage = (ev) => {
    if (typeof ev.data !== "string") return;
    const msg = JSON.parse(ev.data) as {
      type: string;
      detail?: string;
      samples?: number;
      state?: string;
      clock_offset_s?: number | null;
      delay_s?: number;
    };
    if (msg.type === "error") showError(msg.detail ?? "error");
    else if (msg.type === "status") {
      const offset = msg.clock_offset_s;
      const delay = msg.delay_s;
      serverOut.textContent =
        `${msg.state}, ${msg.samples} samples` +
        (typeof offset === "number" ? ", clock mapped" : "") +
        (typeof delay === "number" ? `, delay ${(1000 * delay).toFixed(0)} ms over the fastest` : "");
    }
  };
}

function onMotion(ev: DeviceMotionEvent): void {
  const periodMs = 1000 / Number(rateSelect.value);
  // Up to the chosen rate: a sample is sent when a period has passed (less 10 % jitter).
  if (ev.timeStamp - lastSentMs < 0.9 * periodMs) return;
  const sample = sampleOf(ev, performance.timeOrigin, mag, heading);
  if (sample === null) return;
  lastSentMs = ev.timeStamp;
  const [ax, ay, az] = sample.accel_mps2;
  const [alpha, beta, gamma] = sample.rotation_rate_dps;
  accelOut.textContent = `${f(ax)} ${f(ay)} ${f(az)}`;
  gyroOut.textContent = `${f(alpha)} ${f(beta)} ${f(gamma)}`;
  if (ws === null || ws.readyState !== WebSocket.OPEN) return;
  ws.send(JSON.stringify(sample));
  const now = performance.now();
  sentTimes.push(now);
  while (sentTimes.length > 0 && (sentTimes[0] ?? now) < now - 1000) sentTimes.shift();
}

function onOrientation(ev: DeviceOrientationEvent): void {
  const webkit = (ev as DeviceOrientationEvent & { webkitCompassHeading?: number })
    .webkitCompassHeading;
  const h = headingOf(ev.alpha, ev.absolute, webkit);
  if (h === null) return;
  heading = h;
  if (mag === null) compassOut.textContent = `${h.toFixed(1)}° (orientation)`;
}

interface SensorLike extends EventTarget {
  x?: number;
  y?: number;
  z?: number;
  start(): void;
}

function startMagnetometer(): void {
  const ctor = (window as unknown as { Magnetometer?: new (o: object) => SensorLike })
    .Magnetometer;
  if (ctor === undefined) return;
  try {
    const sensor = new ctor({ frequency: 50 });
    sensor.addEventListener("reading", () => {
      const { x, y, z } = sensor;
      if (typeof x === "number" && typeof y === "number" && typeof z === "number") {
        mag = [x, y, z];
        compassOut.textContent = `${f(x)} ${f(y)} ${f(z)} µT (magnetometer)`;
      }
    });
    sensor.addEventListener("error", () => (mag = null));
    sensor.start();
  } catch {
    mag = null; // not allowed or not there: the compass heading stands in
  }
}

type Permission = { requestPermission?: () => Promise<string> };

async function start(): Promise<void> {
  if (started) return;
  if (!window.isSecureContext) {
    showError(
      "motion sensors need a secure page: open http://localhost:PORT/phone through " +
        "`adb reverse`, or HTTPS (docs/phone.md)",
    );
  }
  for (const api of [DeviceMotionEvent, DeviceOrientationEvent] as unknown as Permission[]) {
    if (typeof api.requestPermission === "function") {
      const answer = await api.requestPermission();
      if (answer !== "granted") {
        showError(`motion sensors: permission ${answer}`);
        return;
      }
    }
  }
  started = true;
  startButton.disabled = true;
  startButton.textContent = "Streaming";
  window.addEventListener("devicemotion", onMotion);
  window.addEventListener("deviceorientationabsolute", onOrientation as EventListener);
  window.addEventListener("deviceorientation", onOrientation);
  startMagnetometer();
  // Browsers stop motion events when the screen goes off: keep it on where they allow it.
  const wakeLock = (navigator as Navigator & { wakeLock?: { request(t: string): Promise<unknown> } })
    .wakeLock;
  wakeLock?.request("screen").catch(() => undefined);
  connect();
  setInterval(() => {
    const now = performance.now();
    const recent = sentTimes.filter((t) => t >= now - 1000).length;
    sentOut.textContent = `${recent} Hz`;
  }, 500);
}

startButton.addEventListener("click", () => {
  start().catch((err: unknown) => showError(String(err)));
});
