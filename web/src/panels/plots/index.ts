// Time series with uPlot: roll/pitch/yaw (estimated vs true), steering and speed, step time.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { el, type Panel } from "../../core/panel";

const POINTS = 600;

interface Series {
  title: string;
  id: string;
  labels: string[];
  colors: string[];
}

const PLOTS: Series[] = [
  { title: "attitude (deg)", id: "plot-euler", labels: ["roll", "pitch", "yaw", "yaw est"], colors: ["#e63946", "#2a9d8f", "#1d3557", "#f4a261"] },
  { title: "steering (deg), speed (m/s)", id: "plot-drive", labels: ["steering", "speed"], colors: ["#6a4c93", "#2a9d8f"] },
  { title: "navigator step (µs)", id: "plot-step", labels: ["step"], colors: ["#555"] },
];

const deg = (r: number | null | undefined): number | null => (r === null || r === undefined ? null : (r * 180) / Math.PI);

export const plotsPanel: Panel = (ctx) => {
  ctx.root.append(el("h2", {}, "Plots"));
  const data: (number | null)[][][] = PLOTS.map((p) => [[], ...p.labels.map(() => [])]);
  const plots = PLOTS.map((p, i) => {
    const box = el("div", { id: p.id, class: "plot", "data-points": "0" });
    ctx.root.append(box);
    const opts: uPlot.Options = {
      title: p.title,
      width: 380,
      height: 130,
      scales: { x: { time: false } },
      legend: { show: true },
      series: [{ label: "t (s)" }, ...p.labels.map((label, k) => ({ label, stroke: p.colors[k] ?? "#000" }))],
    };
    return { box, plot: new uPlot(opts, data[i] as uPlot.AlignedData, box) };
  });
  let lastT = -1;
  let lastDraw = 0;
  const unsub = ctx.store.subscribe((s) => {
    const st = s.state;
    if (!st || st.time_s === lastT) return;
    if (st.time_s < lastT) for (const d of data) for (const col of d) col.length = 0;
    lastT = st.time_s;
    const est = st.attitude_est;
    const rows: (number | null)[][] = [
      [deg(st.attitude_true.roll_rad), deg(st.attitude_true.pitch_rad), deg(st.attitude_true.yaw_rad), deg(est?.yaw_rad)],
      [deg(st.command.steering_rad ?? st.command.turn_rate_radps), st.speed_mps],
      [st.loop.step_time_us],
    ];
    rows.forEach((values, i) => {
      const d = data[i];
      if (!d) return;
      d[0]?.push(st.time_s);
      values.forEach((v, k) => d[k + 1]?.push(v));
      if ((d[0]?.length ?? 0) > POINTS) for (const col of d) col.shift();
    });
    const now = performance.now();
    if (now - lastDraw < 100) return; // redraw at most 10 times a second
    lastDraw = now;
    plots.forEach((p, i) => {
      p.plot.setData(data[i] as uPlot.AlignedData);
      p.box.dataset["points"] = String(data[i]?.[0]?.length ?? 0);
    });
  });
  return () => {
    unsub();
    for (const p of plots) p.plot.destroy();
    ctx.root.replaceChildren();
  };
};
