// The console: one store, one websocket, one REST client, and a panel per folder.
import "./style.css";
import { Api } from "./core/api";
import { connect } from "./core/connection";
import { el, type PanelContext, type Panel, type Tool } from "./core/panel";
import { Store } from "./core/store";
import { behavioursPanel } from "./panels/behaviours";
import { calibrationPanel } from "./panels/calibration";
import { editorPanel } from "./panels/editor";
import { explainPanel } from "./panels/explain";
import { historyPanel } from "./panels/history";
import { runSummaryPanel } from "./panels/history/summary";
import { mapPanel } from "./panels/map";
import { plotsPanel } from "./panels/plots";
import { replayPanel } from "./panels/replay";
import { runPanel } from "./panels/run";
import { statusPanel } from "./panels/status";
import { surveyPanel } from "./panels/survey";
import { teleopPanel } from "./panels/teleop";
import { tuningPanel } from "./panels/tuning";
import { view3dPanel } from "./panels/view3d";

const store = new Store();
const api = new Api();
const tool = { current: "pan" as Tool, listeners: new Set<(t: Tool) => void>() };
const mapPointer: PanelContext["mapPointer"] = { handler: null, preview: [] };
const shared = { message: (_text: string) => undefined as void };
api.onError = (text) => shared.message(text);

const disposers = new Map<string, () => void>();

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
  disposers.set(id, panel(ctx));
}

mount("panel-status", statusPanel);
mount("panel-map", mapPanel);
mount("panel-editor", editorPanel);
mount("panel-run", runPanel);
mount("panel-teleop", teleopPanel);
mount("panel-explain", explainPanel);
mount("panel-behaviours", behavioursPanel);
mount("panel-tuning", tuningPanel);
mount("panel-plots", plotsPanel);
mount("panel-calibration", calibrationPanel);
mount("panel-survey", surveyPanel);
mount("panel-summary", runSummaryPanel);
mount("panel-history", historyPanel);
mount("panel-3d", view3dPanel);

const stop = document.getElementById("big-stop");
if (stop) stop.onclick = () => api.send("POST", "/api/run/stop");

// A console that replays a recording (`nfnav replay`; the state's `replay` is not null):
// the timeline panel appears, and the panels that act on a robot (run, mode and teleop, the
// editor) go, each leaving a note saying why; so does the STOP button (nothing moves).
const ROBOT_PANELS = ["panel-run", "panel-teleop", "panel-editor", "panel-calibration"];
let replaying = false;
store.subscribe((s) => {
  const replay = s.state?.replay;
  if (!replay || replaying) return;
  replaying = true;
  const note = `replaying ${replay.files.join(" and ")}: a recording plays back here, no robot runs (nfnav serve drives one)`;
  for (const id of ROBOT_PANELS) {
    disposers.get(id)?.();
    disposers.delete(id);
    document.getElementById(id)?.replaceChildren(el("div", { class: "readout replay-note" }, note));
  }
  if (stop) stop.hidden = true;
  const timeline = document.getElementById("panel-replay");
  if (timeline) timeline.hidden = false;
  mount("panel-replay", replayPanel);
});
window.addEventListener("keydown", (ev) => {
  if (replaying) return; // the timeline's keys: space plays or pauses
  if (ev.key === " " && !(ev.target instanceof HTMLInputElement)) {
    ev.preventDefault();
    api.send("POST", "/api/run/stop"); // space bar: stop, from anywhere on the page
  }
});
connect(store);
