// The editor: drawing tools on the map, and map files (load, save, import, new).
import { el, type Panel, type Tool } from "../../core/panel";
import { obstacleAt, rectangle } from "./tools";

const TOOLS: [Tool, string][] = [
  ["pan", "Pan"],
  ["rect", "Rectangle"],
  ["polygon", "Polygon"],
  ["wall", "Wall"],
  ["move", "Move"],
  ["delete", "Delete"],
  ["start", "Start"],
  ["goal", "Goal"],
  ["ap", "Access point"],
];

export const editorPanel: Panel = (ctx) => {
  const bar = el("div", { class: "toolbar" });
  const buttons = new Map<Tool, HTMLButtonElement>();
  for (const [tool, label] of TOOLS) {
    const b = el("button", { "data-tool": tool }, label);
    b.onclick = () => setTool(tool);
    buttons.set(tool, b);
    bar.append(b);
  }
  const setTool = (t: Tool): void => {
    ctx.tool.current = t;
    for (const [k, b] of buttons) b.classList.toggle("active", k === t);
    for (const l of ctx.tool.listeners) l(t);
  };
  setTool("pan");

  const files = el("div", { class: "toolbar" });
  const select = el("select", { id: "map-select" });
  const load = el("button", {}, "Load");
  const name = el("input", { id: "map-name", placeholder: "save as…", size: "10" });
  const save = el("button", {}, "Save");
  const fresh = el("button", {}, "New");
  const importer = el("input", { type: "file", accept: ".json,.png,.pgm,.map", title: "Import a map file" });
  files.append(select, load, name, save, fresh, importer);
  ctx.root.append(bar, files);

  const refresh = async (): Promise<void> => {
    const list = await ctx.api.call<{ maps: { name: string }[]; current: string }>("GET", "/api/maps");
    select.replaceChildren(...list.maps.map((m) => el("option", { value: m.name }, m.name)));
    select.value = list.current;
  };
  refresh().catch(() => undefined);
  load.onclick = () => ctx.api.send("POST", `/api/maps/${encodeURIComponent(select.value)}/load`);
  save.onclick = () => {
    const target = name.value.trim();
    const q = target ? `?name=${encodeURIComponent(target)}` : "";
    ctx.api
      .call("POST", `/api/maps/current/save${q}`)
      .then(() => refresh())
      .catch(() => undefined);
  };
  fresh.onclick = async () => {
    const target = name.value.trim() || `map-${Date.now() % 100000}`;
    const doc = {
      format: "nfnav-map",
      version: 1,
      name: target,
      bounds: { xmin: 0, ymin: 0, xmax: 10, ymax: 10 },
      starts: [{ name: "start", x: 1, y: 1, heading_deg: 0 }],
      goals: [{ name: "goal", x: 9, y: 9 }],
    };
    try {
      await ctx.api.call("POST", `/api/maps/${encodeURIComponent(target)}`, doc);
      await ctx.api.call("POST", `/api/maps/${encodeURIComponent(target)}/load`);
      await refresh();
    } catch {
      // shown by the status line
    }
  };
  importer.onchange = async () => {
    const file = importer.files?.[0];
    if (!file) return;
    const dot = file.name.lastIndexOf(".");
    const suffix = dot >= 0 ? file.name.slice(dot) : ".json";
    const stem = (dot >= 0 ? file.name.slice(0, dot) : file.name).replace(/[^A-Za-z0-9_.-]/g, "_");
    const headers: Record<string, string> = {
      "Content-Type": "application/octet-stream",
      "X-Nfnav-Client": ctx.api.clientId,
    };
    const r = await fetch(`/api/maps/${stem}/import?format=${suffix}&resolution_m=0.05`, {
      method: "POST",
      headers,
      body: await file.arrayBuffer(),
    });
    const j = (await r.json()) as { detail?: string; message?: string };
    ctx.message(j.detail ?? j.message ?? "");
    await refresh();
  };

  let anchor: [number, number] | null = null;
  let apCount = 0;
  let moving: string | null = null;
  // Polygon: each click adds a vertex; a click near the first vertex closes it.
  let vertices: [number, number][] = [];
  ctx.tool.listeners.add(() => {
    vertices = [];
    ctx.mapPointer.preview = [];
  });
  ctx.mapPointer.handler = (e) => {
    const t = ctx.tool.current;
    const p: [number, number] = [e.x, e.y];
    if (t === "polygon") {
      if (e.kind !== "down") return false;
      const first = vertices[0];
      if (first && vertices.length >= 3 && Math.hypot(p[0] - first[0], p[1] - first[1]) < 0.25) {
        ctx.api.send("POST", "/api/world/obstacles", { kind: "polygon", points: vertices });
        vertices = [];
        ctx.mapPointer.preview = [];
      } else {
        vertices.push(p);
        ctx.mapPointer.preview = [...vertices];
      }
      return true;
    }
    if (t === "move") {
      if (e.kind === "down") {
        moving = obstacleAt(ctx.store.value.world?.obstacles ?? [], e.x, e.y)?.id ?? null;
        anchor = moving ? p : null;
        return false;
      }
      if (e.kind === "move" && anchor) {
        ctx.mapPointer.preview = [anchor, p];
        return true;
      }
      if (e.kind === "up" && anchor && moving) {
        ctx.api.send("POST", `/api/world/obstacles/${encodeURIComponent(moving)}/move`, {
          dx_m: p[0] - anchor[0],
          dy_m: p[1] - anchor[1],
        });
      }
      anchor = null;
      moving = null;
      ctx.mapPointer.preview = [];
      return true;
    }
    if (e.kind === "down") {
      if (t === "goal") {
        ctx.api.send("PUT", "/api/world/goal", { x_m: e.x, y_m: e.y });
      } else if (t === "ap") {
        apCount += 1;
        ctx.api.send("POST", "/api/world/access_points", { name: `ap${Date.now() % 10000}-${apCount}`, x_m: e.x, y_m: e.y });
      } else if (t === "delete") {
        const o = obstacleAt(ctx.store.value.world?.obstacles ?? [], e.x, e.y);
        if (o?.id) ctx.api.send("DELETE", `/api/world/obstacles/${encodeURIComponent(o.id)}`);
      } else {
        anchor = p;
      }
      return false;
    }
    if (anchor === null) return false;
    if (e.kind === "move") {
      ctx.mapPointer.preview = t === "rect" ? [...rectangle(anchor, p), rectangle(anchor, p)[0] ?? p] : [anchor, p];
      return true;
    }
    const a = anchor;
    anchor = null;
    ctx.mapPointer.preview = [];
    const far = Math.hypot(p[0] - a[0], p[1] - a[1]) > 0.05;
    if (t === "rect" && far) {
      ctx.api.send("POST", "/api/world/obstacles", { kind: "polygon", points: rectangle(a, p) });
    } else if (t === "wall" && far) {
      ctx.api.send("POST", "/api/world/obstacles", { kind: "polyline", points: [a, p], thickness_m: 0.1 });
    } else if (t === "start") {
      const heading = far ? Math.atan2(p[1] - a[1], p[0] - a[0]) : 0;
      ctx.api.send("PUT", "/api/world/start", { x_m: a[0], y_m: a[1], heading_rad: heading });
    }
    return true;
  };
  return () => {
    ctx.mapPointer.handler = null;
    bar.remove();
    files.remove();
  };
};
