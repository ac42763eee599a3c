// The console: one store, one websocket, one REST client, and a panel per folder.
import "./style.css";
import { Api } from "./core/api";
import { connect } from "./core/connection";
import type { PanelContext, Panel, Tool } from "./core/panel";
import { Store } from "./core/store";
import { editorPanel } from "./panels/editor";
import { explainPanel } from "./panels/explain";
import { mapPanel } from "./panels/map";
import { plotsPanel } from "./panels/plots";
import { runPanel } from "./panels/run";
import { statusPanel } from "./panels/status";
import { teleopPanel } from "./panels/teleop";
import { view3dPanel } from "./panels/view3d";

const store = new Store();
const api = new Api();
const tool = { current: "pan" as Tool, listeners: new Set<(t: Tool) => void>() };
const mapPointer: PanelContext["mapPointer"] = { handler: null, preview: [] };
const shared = { message: (_text: string) => undefined as void };
api.onError = (text) => shared.message(text);

function mount(id: string, panel: Panel): void {
  const root = document.getElementById(id);
  if (!root) return;
  const ctx: PanelContext = {
    root,
    store,
    api,
    tool,
    mapPointer,
    get message() {
      return shared.message;
    },
    set message(f: (text: string) => void) {
      shared.message = f;
    },
  };
  panel(ctx);
}

mount("panel-status", statusPanel);
mount("panel-map", mapPanel);
mount("panel-editor", editorPanel);
mount("panel-run", runPanel);
mount("panel-teleop", teleopPanel);
mount("panel-explain", explainPanel);
mount("panel-plots", plotsPanel);
mount("panel-3d", view3dPanel);

const stop = document.getElementById("big-stop");
if (stop) stop.onclick = () => api.send("POST", "/api/run/stop");
window.addEventListener("keydown", (ev) => {
  if (ev.key === " " && !(ev.target instanceof HTMLInputElement)) {
    ev.preventDefault();
    api.send("POST", "/api/run/stop"); // space bar: stop, from anywhere on the page
  }
});
connect(store);
