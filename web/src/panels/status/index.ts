// Status: connection, backend, lease holder, token prompt, messages from the server.
import type { SessionOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";

export const statusPanel: Panel = (ctx) => {
  const conn = el("span", { id: "status-conn", class: "badge" }, "connecting");
  const info = el("span", { id: "status-info" });
  const lease = el("span", { id: "status-lease" });
  const token = el("input", { id: "token", type: "password", placeholder: "token", size: "14" });
  token.value = ctx.api.token;
  token.onchange = () => ctx.api.setToken(token.value.trim());
  const take = el("button", { id: "take-control" }, "Take control");
  take.onclick = () => ctx.api.send("POST", "/api/lease/takeover", { name: ctx.api.clientId });
  const msg = el("span", { id: "status-message", class: "message" });
  ctx.root.append(conn, info, lease, token, take, msg);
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
    const l = s.state?.lease;
    if (l) lease.textContent = l.holder ? `control: ${l.holder_name}` : "control: free";
  });
  return () => {
    unsub();
    window.clearInterval(timer);
    ctx.root.replaceChildren();
  };
};
