// 3D: the viser scene the server runs beside the console, embedded as an iframe.
// Its address comes from GET /api/session (viser_url, a path on the console's own address;
// null when the server runs --no-3d). Browsers on other machines are let in by the token's
// cookie, which the iframe's requests carry (same origin).
import type { SessionOut } from "../../generated/api";
import { el, type Panel } from "../../core/panel";

export const view3dPanel: Panel = (ctx) => {
  const note = el("span", { id: "view3d-note", class: "readout" }, "3D view: waiting for the server");
  const link = el("a", { id: "view3d-open", target: "_blank", rel: "noopener" }, "open in a tab");
  link.hidden = true;
  ctx.root.append(el("h2", {}, "3D"), note, link);
  let frame: HTMLIFrameElement | null = null;
  ctx.api
    .call<SessionOut>("GET", "/api/session")
    .then((s) => {
      if (!s.viser_url) {
        note.textContent = "3D view off (server started with --no-3d)";
        return;
      }
      note.textContent = "";
      const src = s.viser_url;
      link.href = src;
      link.hidden = false;
      frame = el("iframe", { id: "view3d-frame", class: "view3d", src, title: "3D view" });
      ctx.root.append(frame);
    })
    .catch(() => {
      note.textContent = "3D view: session unavailable";
    });
  return () => {
    frame?.remove();
    ctx.root.replaceChildren();
  };
};
