// Status: connection, backend, the robot's link, why the robot is stopped, lease holder,
// token prompt, messages from the server.
import type { LinkOut, SessionOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";

export const statusPanel: Panel = (ctx) => {
  const conn = el("span", { id: "status-conn", class: "badge" }, "connecting");
  const info = el("span", { id: "status-info" });
  const link = el("span", { id: "status-link", class: "badge" });
  link.hidden = true;
  const stopped = el("span", { id: "status-stop", class: "message" });
  const lease = el("span", { id: "status-lease" });
  const token = el("input", { id: "token", type: "password", placeholder: "token", size: "14" });
  token.onchange = () => ctx.api.signIn(token.value.trim());
  const take = el("button", { id: "take-control" }, "Take control");
  take.onclick = () => ctx.api.send("POST", "/api/lease/takeover", { name: ctx.api.clientId });
  const msg = el("span", { id: "status-message", class: "message" });
  ctx.root.append(conn, info, link, stopped, lease, token, take, msg);
  let session: SessionOut | null = null;
  ctx.api
    .call<SessionOut>("GET", "/api/session")
    .then((s) => {
      session = s;
    })
    .catch(() => undefined);
  let lastMessage = 0;
  ctx.message = (text: string) => {
    msg.textContent = text;
    lastMessage = performance.now();
  };
  const timer = window.setInterval(() => {
    if (performance.now() - lastMessage > 6000) msg.textContent = "";
  }, 1000);
  const unsub = ctx.store.subscribe((s) => {
    conn.textContent = s.connected ? "connected" : "disconnected";
    conn.classList.toggle("ok", s.connected);
    if (session) {
      const map = s.world?.name ?? session.map;
      info.textContent = `${session.backend} · ${session.robot} · ${map} · protocol ${session.protocol}`;
    }
    const st = s.state;
    const robot = st?.link ?? null;
    link.hidden = robot === null;
    if (robot) {
      link.textContent = linkText(robot);
      link.title = `${robot.url} · ${robot.sip_count} SIPs · ${robot.bad_frames} bad frames` +
        (robot.last_error ? ` · last error: ${robot.last_error}` : "");
      link.classList.toggle("ok", robot.state === "connected");
    }
    stopped.textContent = st && st.stop_reason ? `stopped: ${st.stop_reason}` : "";
    const l = s.state?.lease;
    if (l) lease.textContent = l.holder ? `control: ${l.holder_name}` : "control: free";
  });
  return () => {
    unsub();
    window.clearInterval(timer);
    ctx.root.replaceChildren();
  };
};

function linkText(link: LinkOut): string {
  const parts = [`robot ${link.state}`];
  if (link.robot_name) parts.push(link.robot_name);
  if (link.battery_v !== null) parts.push(`${link.battery_v.toFixed(1)} V`);
  if (link.stalled) parts.push("stalled");
  if (link.reconnects > 0) parts.push(`${link.reconnects} reconnects`);
  if (link.hub) parts.push(`hub ${link.hub.state}`);
  return parts.join(" · ");
}
